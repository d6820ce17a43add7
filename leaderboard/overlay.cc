#include "leaderboard/overlay.h"

#include <algorithm>
#include <optional>
#include <set>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/raster.h"
#include "formats/dataset_layout.h"
#include "formats/prediction.h"

namespace paw4d::board {
namespace {

// A file-name-safe folder name for a method or sequence name.
std::string Slug(const std::string& name) {
  std::string s;
  for (char c : name) s += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  if (s.empty() || s == "." || s == "..") s = "_" + s;
  return s;
}

// GT frames as 8-bit BGR whatever the PNG holds (as paw4d-eval reads them).
cv::Mat To8UC3(cv::Mat image, const fs::path& file) {
  if (image.depth() == CV_16U) image.convertTo(image, CV_8U, 1.0 / 257.0);
  if (image.depth() != CV_8U) throw FormatError(file.string(), "expected an 8- or 16-bit image", "re-export as 8-bit RGB");
  cv::Mat out;
  if (image.channels() == 3) return image;
  if (image.channels() == 4) cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  else if (image.channels() == 1) cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  else throw FormatError(file.string(), fmt::format("{} channels", image.channels()), "expected RGB or RGBA");
  return out;
}

cv::Mat ScaleMask(const cv::Mat& mask, const cv::Size& size) {
  if (mask.size() == size) return mask;
  cv::Mat scaled;
  cv::resize(mask, scaled, size, 0, 0, cv::INTER_AREA);
  return scaled >= 128;  // 0/255
}

std::string Encode(const cv::Mat& image, OverlayFormat overlay_format) {
  const std::string format = OverlayFormatName(overlay_format);
  std::vector<uchar> bytes;
  std::vector<int> params;
  if (format == "jpg") params = {cv::IMWRITE_JPEG_QUALITY, 90};
  if (!cv::imencode("." + format, image, bytes, params))
    throw InternalError("", fmt::format("OpenCV could not encode a {} thumbnail", format));
  return std::string(bytes.begin(), bytes.end());
}

struct Inputs {
  fs::path dataset, prediction;
};

// The directories of one method's result, with overrides; throws IoError when one is unknown or
// is not a directory.
Inputs FindInputs(const MethodResult& r, const OverlayOptions& options) {
  Inputs in;
  in.dataset = !options.dataset.empty() ? fs::path(options.dataset) : fs::path(r.dataset_path);
  auto it = options.predictions.find(r.method);
  in.prediction = it != options.predictions.end() ? fs::path(it->second) : fs::path(r.prediction_path);
  if (in.dataset.empty())
    throw IoError(r.file, "the results file records no dataset path", "pass --dataset DIR");
  if (in.prediction.empty())
    throw IoError(r.file, "the results file records no prediction path",
                  fmt::format("pass --pred '{}=DIR'", r.method));
  if (!fs::is_directory(in.dataset))
    throw IoError(in.dataset.string(), "dataset directory not found (recorded in " + r.file + ")",
                  "pass --dataset DIR if the dataset moved, or --overlays 0");
  if (!fs::is_directory(in.prediction))
    throw IoError(in.prediction.string(), "prediction directory not found (recorded in " + r.file + ")",
                  fmt::format("pass --pred '{}=DIR' if it moved, or --overlays 0", r.method));
  return in;
}

}  // namespace

std::vector<int> OverlayFrames(int num_frames, int count) {
  std::vector<int> frames;
  if (num_frames <= 0 || count <= 0) return frames;
  count = std::min(count, num_frames);
  if (count == 1) return {(num_frames - 1) / 2};
  for (int i = 0; i < count; ++i)
    frames.push_back(static_cast<int>((static_cast<int64_t>(i) * (num_frames - 1) + (count - 1) / 2) / (count - 1)));
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  return frames;
}

cv::Mat PredictedSilhouette(const Camera& eval_camera, const Mesh& prediction) {
  return Rasterize(eval_camera, prediction.vertices, prediction.faces).Mask();
}

cv::Mat MaskBorder(const cv::Mat& mask) {
  PAW4D_CHECK(mask.type() == CV_8UC1, "MaskBorder needs CV_8UC1");
  cv::Mat border(mask.size(), CV_8UC1, cv::Scalar(0));
  for (int y = 0; y < mask.rows; ++y)
    for (int x = 0; x < mask.cols; ++x) {
      if (!mask.at<uchar>(y, x)) continue;
      const bool edge = (x > 0 && !mask.at<uchar>(y, x - 1)) || (x + 1 < mask.cols && !mask.at<uchar>(y, x + 1)) ||
                        (y > 0 && !mask.at<uchar>(y - 1, x)) || (y + 1 < mask.rows && !mask.at<uchar>(y + 1, x));
      if (edge) border.at<uchar>(y, x) = 255;
    }
  return border;
}

cv::Mat DrawOverlay(const cv::Mat& gt_rgb, const cv::Mat& gt_mask, const cv::Mat& pred_mask, int max_width) {
  PAW4D_CHECK(gt_rgb.type() == CV_8UC3 && gt_mask.size() == gt_rgb.size(), "DrawOverlay: RGB and mask mismatch");
  PAW4D_CHECK(pred_mask.empty() || pred_mask.size() == gt_rgb.size(), "DrawOverlay: predicted mask size");
  cv::Mat image;
  cv::Size size = gt_rgb.size();
  if (max_width > 0 && size.width > max_width) {
    size = cv::Size(max_width, std::max(1, static_cast<int>(std::lround(double(size.height) * max_width / size.width))));
    cv::resize(gt_rgb, image, size, 0, 0, cv::INTER_AREA);
  } else {
    image = gt_rgb.clone();
  }
  image.setTo(cv::Scalar(kGtContourColor), MaskBorder(ScaleMask(gt_mask, size)));
  if (!pred_mask.empty()) image.setTo(cv::Scalar(kPredContourColor), MaskBorder(ScaleMask(pred_mask, size)));
  return image;
}

OverlayFormat ParseOverlayFormat(const std::string& text) {
  if (text == "jpg") return OverlayFormat::kJpg;
  if (text == "png") return OverlayFormat::kPng;
  throw UsageError("--overlay-format", fmt::format("unknown value '{}'", text), "jpg | png");
}

const char* OverlayFormatName(OverlayFormat format) { return format == OverlayFormat::kPng ? "png" : "jpg"; }

void OverlayOptions::Check() const {
  if (frames < 0) throw UsageError("--overlays", "must be >= 0 (0 = none)", "");
  if (max_width < 16) throw UsageError("--overlay-width", "must be >= 16 pixels", "");
}

OverlayIndex WriteOverlays(const std::vector<MethodResult>& results, const OverlayOptions& options, const fs::path& out,
                           std::vector<std::string>* written) {
  OverlayIndex index;
  options.Check();
  if (options.frames <= 0) return index;
  for (const auto& [method, dir] : options.predictions)
    if (std::none_of(results.begin(), results.end(), [&name = method](const MethodResult& r) { return r.method == name; }))
      throw UsageError("", fmt::format("--pred {}={}: no results file has method '{}'", method, dir, method),
                       "use the method names of the results files");
  std::vector<std::string> problems;
  std::set<std::string> slugs;
  for (const MethodResult& r : results) {
    std::string slug = Slug(r.method);
    for (int k = 2; slugs.count(slug); ++k) slug = Slug(r.method) + "_" + std::to_string(k);
    slugs.insert(slug);
    try {
      const Inputs in = FindInputs(r, options);
      const formats::PredictionManifest pm = formats::ReadPredictionManifest(in.prediction);
      if (!r.prediction_id.empty() && pm.sha256 != r.prediction_id)
        LogWarning("overlays of '{}': {} is not the prediction that was evaluated (manifest SHA-256 differs from {})",
                   r.method, in.prediction.string(), r.file);
      const formats::DatasetManifest dataset = formats::ReadDatasetManifest(in.dataset);
      if (!r.dataset_id.empty() && dataset.sha256 != r.dataset_id)
        LogWarning("overlays of '{}': {} is not the dataset that was evaluated (manifest SHA-256 differs from {})",
                   r.method, in.dataset.string(), r.file);
      auto& per_sequence = index[r.method];
      for (const SequenceResult& s : r.sequences) {
        const formats::SequenceLayout gt = formats::SequenceAt(in.dataset, s.name);
        const CameraSequence gt_cameras = ReadCameras(gt.Cameras());
        std::optional<CameraSequence> own;
        if (auto p = formats::FindPredictionFile(in.prediction, s.name + "/" + formats::layout::kCamerasFile))
          own = ReadCameras(*p);
        const int num_frames = static_cast<int>(gt_cameras.frames.size());
        std::vector<OverlayImage>& images = per_sequence[s.name];
        for (int t : OverlayFrames(num_frames, options.frames)) {
          const cv::Mat rgb = To8UC3(ReadImage(gt.Rgb(t)), gt.RgbDir());
          const cv::Mat gt_mask = ReadMask(gt.Mask(t));
          if (gt_mask.size() != rgb.size())
            throw FormatError(gt.Mask(t).string(), "mask and RGB sizes differ",
                              "validate the dataset with paw4d-gen validate");
          cv::Mat pred_mask;
          const auto mesh_path = formats::FindPredictionMesh(in.prediction, s.name, t);
          if (mesh_path) {
            const Camera* own_camera =
                own && t < static_cast<int>(own->frames.size()) ? &own->frames[t] : nullptr;
            const Camera camera = EvaluationCamera(gt_cameras.frames[t], pm.mesh_frame, own_camera);
            if (camera.intrinsics.width != rgb.cols || camera.intrinsics.height != rgb.rows)
              throw FormatError(formats::SequenceAt(in.prediction, s.name).Cameras().string(),
                                fmt::format("camera image size {}x{} differs from the dataset's {}x{}",
                                            camera.intrinsics.width, camera.intrinsics.height, rgb.cols, rgb.rows),
                                "give intrinsics for the dataset's image size");
            pred_mask = PredictedSilhouette(camera, ReadMesh(*mesh_path));
          }
          const std::string file = "overlays/" + slug + "/" + Slug(s.name) + "/" + FrameFileName(t, std::string(".") + OverlayFormatName(options.format));
          WriteFileAtomic(out / file, Encode(DrawOverlay(rgb, gt_mask, pred_mask, options.max_width), options.format));
          if (written) written->push_back((out / file).string());
          images.push_back({t, file, mesh_path.has_value()});
        }
      }
    } catch (const Error& e) {
      if (options.required) throw;
      index.erase(r.method);
      problems.push_back(r.method + ": " + e.OneLine());
    }
  }
  if (!problems.empty())
    LogWarning("no overlay frames for {} of {} methods ({}{}); the page is written without them", problems.size(),
               results.size(), problems.front(),
               problems.size() > 1 ? fmt::format("; and {} more", problems.size() - 1) : "");
  return index;
}

}  // namespace paw4d::board
