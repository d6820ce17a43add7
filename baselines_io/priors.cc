#include "baselines_io/priors.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>
#include <utility>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "baselines_io/hunyuan.h"
#include "baselines_io/methods.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/limits.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/progress.h"
#include "model/model.h"

namespace paw4d::io {

namespace {

struct PriorContext {
  int num_frames = -1;
  int width = 0, height = 0;
};

// The enum-like options, parsed once (the command line) and named in the manifest's "options".
template <typename Enum, size_t N>
Enum ParseName(const std::string& text, const std::pair<Enum, const char*> (&names)[N], const char* option) {
  std::string list;
  for (const auto& [value, name] : names) {
    if (text == name) return value;
    list += (list.empty() ? "" : " | ") + std::string(name);
  }
  throw UsageError(option, fmt::format("unknown value '{}'", text), list);
}
template <typename Enum, size_t N>
const char* NameOf(Enum value, const std::pair<Enum, const char*> (&names)[N]) {
  for (const auto& [v, name] : names)
    if (v == value) return name;
  return "?";
}
constexpr std::pair<SamMaskFormat, const char*> kSamMaskFormats[] = {
    {SamMaskFormat::kAuto, "auto"}, {SamMaskFormat::kPng, "png"}, {SamMaskFormat::kLogits, "logits"}, {SamMaskFormat::kRle, "rle"}};
constexpr std::pair<SourceAxes, const char*> kSourceAxes[] = {
    {SourceAxes::kView, "view"}, {SourceAxes::kGltf, "gltf"}, {SourceAxes::kToolkit, "toolkit"}};
constexpr std::pair<FeatureLayout, const char*> kFeatureLayouts[] = {
    {FeatureLayout::kAuto, "auto"}, {FeatureLayout::kHwc, "hwc"}, {FeatureLayout::kChw, "chw"}};

PriorContext MakePriorContext(const PriorOptions& o) {
  o.Check();  // the kind's checks (virtual)
  CheckSequenceName(o.seq);
  PriorContext c;
  c.num_frames = o.frames.num_frames;
  if (!o.dataset.empty()) {
    SequenceInfo info = ReadSequenceInfo(o.dataset, o.seq);
    if (c.num_frames >= 0 && c.num_frames != info.num_frames)
      throw UsageError("", fmt::format("--num-frames {} but the dataset's {} has {} frames", c.num_frames, o.seq, info.num_frames));
    c.num_frames = info.num_frames;
    c.width = info.width;
    c.height = info.height;
  }
  if (o.width > 0 || o.height > 0) {
    if (o.width <= 0 || o.height <= 0) throw UsageError("", "give both --width and --height");
    if (c.width > 0 && (c.width != o.width || c.height != o.height))
      throw UsageError("", fmt::format("--width/--height {}x{} differ from the dataset's {}x{}", o.width, o.height, c.width, c.height));
    c.width = o.width;
    c.height = o.height;
  }
  return c;
}

Json PriorOptionsJson(const PriorOptions& o, const std::string& kind) {
  Json j;
  j["kind"] = kind;
  j["input"] = o.input.string();
  j["seq"] = o.seq;
  if (!o.dataset.empty()) j["dataset"] = o.dataset.string();
  if (o.width) j["width"] = o.width;
  if (o.height) j["height"] = o.height;
  if (!o.frames.pattern.empty()) j["pattern"] = o.frames.pattern;
  return j;
}

fs::path SeqDir(const PriorOptions& o) { return o.out / o.seq; }

void ReplaceDir(const fs::path& dir) {
  if (fs::exists(dir)) fs::remove_all(dir);
  fs::create_directories(dir);
}

const NpyArray& NpzMember(const NpzArchive& npz, const std::string& key, const fs::path& file) {
  auto it = npz.find(key);
  if (it == npz.end()) {
    std::string keys;
    for (const auto& [k, v] : npz) keys += (keys.empty() ? "" : ", ") + k;
    throw FormatError(file.string(), fmt::format("no member '{}' (members: {})", key, keys),
                      "expected MegaSaM's final npz (images, depths, intrinsic, cam_c2w)");
  }
  return it->second;
}

Mat3d Orthonormalise(const Mat3d& R) {
  Eigen::JacobiSVD<Mat3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3d Q = svd.matrixU() * svd.matrixV().transpose();
  return Q;
}

}  // namespace

// ---- MegaSaM -----------------------------------------------------------------------------

SamMaskFormat ParseSamMaskFormat(const std::string& text) { return ParseName(text, kSamMaskFormats, "--format"); }
const char* SamMaskFormatName(SamMaskFormat format) { return NameOf(format, kSamMaskFormats); }
SourceAxes ParseSourceAxes(const std::string& text) { return ParseName(text, kSourceAxes, "--axes"); }
const char* SourceAxesName(SourceAxes axes) { return NameOf(axes, kSourceAxes); }
FeatureLayout ParseFeatureLayout(const std::string& text) { return ParseName(text, kFeatureLayouts, "--layout"); }
const char* FeatureLayoutName(FeatureLayout layout) { return NameOf(layout, kFeatureLayouts); }

// ---- Option checks (UsageError naming the option) --------------------------------------------
void PriorOptions::Check() const { CheckSourceOptions(input, out, seq, width, height, frames); }

void SamOptions::Check() const {
  PriorOptions::Check();
  if (png_threshold < 0 || png_threshold > 254) throw UsageError("--png-threshold", "must be in [0, 254]", "");
  if (object_index < 0) throw UsageError("--object-index", "must be >= 0", "");
  if (!std::isfinite(logit_threshold)) throw UsageError("--logit-threshold", "must be finite", "");
}

void HunyuanOptions::Check() const {
  PriorOptions::Check();
  if (axes != SourceAxes::kView && axes != SourceAxes::kGltf && axes != SourceAxes::kToolkit)
    throw UsageError("--axes", "must be view, gltf or toolkit", "");
  if (!texture.empty() && !fs::is_regular_file(texture))
    throw UsageError(texture.string(), "--texture is not a file", "give the base-colour image, or drop --texture");
}

void PosePriorOptions::Check() const {
  PriorOptions::Check();
  if (!(crop_focal > 0) || !std::isfinite(crop_focal)) throw UsageError("--crop-focal", "must be a positive number", "");
  if (!(crop_size > 0) || !std::isfinite(crop_size)) throw UsageError("--crop-size", "must be a positive number", "");
}

void FeatureOptions::Check() const {
  PriorOptions::Check();
  if (!(stride >= 0) || !std::isfinite(stride)) throw UsageError("--stride", "must be >= 0 (0 = from the grid)", "");
}

void ImportMegasamPrior(const PriorOptions& o) {
  PriorContext c = MakePriorContext(o);
  NpzArchive npz = ReadNpz(o.input);
  const NpyArray& depths = NpzMember(npz, "depths", o.input);
  const NpyArray& K_arr = NpzMember(npz, "intrinsic", o.input);
  const NpyArray& c2w_arr = NpzMember(npz, "cam_c2w", o.input);
  if (depths.ndim() != 3) throw FormatError(o.input.string(), "depths must be (T, H, W)");
  CheckCeiling(Ceiling::kFrames, static_cast<uint64_t>(depths.shape[0]), o.input.string(), "depths frame count",
               "frames");
  CheckCeiling(Ceiling::kImagePixels, static_cast<uint64_t>(depths.shape[1]) * static_cast<uint64_t>(depths.shape[2]),
               o.input.string(), fmt::format("depth map of {}x{}", depths.shape[2], depths.shape[1]), "pixels");
  const int T = static_cast<int>(depths.shape[0]), h = static_cast<int>(depths.shape[1]), w = static_cast<int>(depths.shape[2]);
  if (K_arr.size() != 9) throw FormatError(o.input.string(), "intrinsic must be (3, 3)");
  if (c2w_arr.ndim() != 3 || c2w_arr.shape[0] != T || c2w_arr.shape[1] != 4 || c2w_arr.shape[2] != 4)
    throw FormatError(o.input.string(), fmt::format("cam_c2w must be ({}, 4, 4) like depths", T));
  if (npz.count("images")) {
    const NpyArray& im = npz.at("images");
    if (im.ndim() != 4 || im.shape[0] != T || im.shape[1] != h || im.shape[2] != w)
      throw FormatError(o.input.string(), "images must be (T, H, W, 3) with the depths' T, H, W");
  }
  if (c.num_frames >= 0 && c.num_frames != T)
    throw ValueError(o.input.string(), fmt::format("{} frames in the npz, the sequence has {}", T, c.num_frames),
                     "run MegaSaM on every frame of the sequence");
  const int W = c.width > 0 ? c.width : w, H = c.height > 0 ? c.height : h;
  auto kv = K_arr.ToDoubles();
  Mat3d K;
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) K(r, k) = kv[3 * r + k];
  // MegaSaM's K is used as is in pixel-index coordinates: cvd_opt.py unprojects depth pixel
  // (x, y) as depth·K⁻¹(x, y, 1) with x, y = arange(0, W), arange(0, H) — the toolkit's
  // pixel-centre convention, so no shift. (Its initial principal point (W/2, H/2) in
  // test_demo.py is only the start of an optimisation of the intrinsics.)
  Intrinsics stored{K(0, 0), K(1, 1), K(0, 2), K(1, 2), w, h};
  stored.Check(o.input.string() + " intrinsic");
  // MegaSaM's stored frames (camera_tracking_scripts/test_demo.py image_stream): the W×H video
  // frame resized to w1×h1 = int(W·r)×int(H·r), r = √(384·512 / (W·H)) (cv2 INTER_AREA), then
  // cropped at the top left to multiples of 8, with K scaled by w1/W, h1/H. So the full-frame
  // intrinsics are K resized from w1×h1 (not from the cropped w×h) to W×H.
  const double r = std::sqrt((384.0 * 512.0) / (static_cast<double>(W) * H));
  const int w1 = static_cast<int>(W * r), h1 = static_cast<int>(H * r);
  const bool megasam_resize = w1 - w1 % 8 == w && h1 - h1 % 8 == h;
  if (!megasam_resize && (W != w || H != h))
    LogWarning("{}: depth maps are {}x{}, not MegaSaM's resize of {}x{} frames ({}x{} cropped to {}x{}); treating "
               "them as the whole frame scaled",
               o.input.string(), w, h, W, H, w1, h1, w1 - w1 % 8, h1 - h1 % 8);
  Intrinsics uncropped = stored;
  if (megasam_resize) {
    uncropped.width = w1;
    uncropped.height = h1;
  }
  Intrinsics image_k = uncropped.Resized(W, H);
  auto c2w = c2w_arr.ToDoubles();
  CameraSequence cams;
  for (int t = 0; t < T; ++t) {
    Mat4d m;
    for (int row = 0; row < 4; ++row)
      for (int k = 0; k < 4; ++k) m(row, k) = c2w[t * 16 + 4 * row + k];
    if (!m.allFinite()) throw ValueError(o.input.string(), fmt::format("cam_c2w[{}] is not finite", t));
    Mat3d R = m.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Mat3d::Identity()).norm() > 1e-2 || R.determinant() < 0)
      throw ValueError(o.input.string(), fmt::format("cam_c2w[{}] is not a rigid transform", t));
    Camera cam;
    cam.intrinsics = image_k;
    cam.world_from_camera.linear() = Orthonormalise(R);
    cam.world_from_camera.translation() = m.topRightCorner<3, 1>();
    cams.frames.push_back(cam);
  }
  CheckPriorsCompatible(o.out, o.seq, T, W, H, "megasam");
  fs::path dir = SeqDir(o);
  WriteCameras(dir / "cameras.json", cams);
  ReplaceDir(dir / "depth");
  // Depth frames (float16 widened by NpyArray::ToDoubles).
  std::vector<double> d = depths.ToDoubles();
  double lo = 1e300, hi = -1e300;
  Progress progress("import MegaSaM depth", T, "frame");
  for (int t = 0; t < T; ++t) {
    cv::Mat z(h, w, CV_32FC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        double v = d[(static_cast<size_t>(t) * h + y) * w + x];
        if (!std::isfinite(v) || v <= 0)
          throw ValueError(o.input.string(), fmt::format("depths[{}] has a non-positive or non-finite value at ({}, {})", t, x, y));
        lo = std::min(lo, v);
        hi = std::max(hi, v);
        z.at<float>(y, x) = static_cast<float>(v);
      }
    WriteExrDepth(dir / "depth" / FrameFileName(t, ".exr"), z);
    progress.Advance();
  }
  Json files = SourceFilesJson({o.input});
  Json opts = PriorOptionsJson(o, "megasam");
  Json cam_entry = {{"source", "megasam"},
                    {"file", "cameras.json"},
                    {"scale", "arbitrary"},
                    {"world_frame", "source"},
                    {"source_width", w},
                    {"source_height", h},
                    {"source_resize", megasam_resize ? fmt::format("megasam: {}x{} resized to {}x{}, cropped to {}x{}", W, H,
                                                                   w1, h1, w, h)
                                                     : std::string("whole frame scaled")},
                    {"notes", fmt::format("MegaSaM cam_c2w (OpenCV camera-to-world) stored as is; K (pixel-index "
                                          "coordinates, as MegaSaM uses it) rescaled from {}x{} to {}x{}; translations share "
                                          "one unknown per-video scale with the depth",
                                          uncropped.width, uncropped.height, W, H)},
                    {"source_files", files}};
  MergePriorsManifest(o.out, o.seq, T, W, H, "cameras", cam_entry, opts);
  Intrinsics dk = stored;
  Json depth_entry = {{"source", "megasam"},
                      {"directory", "depth"},
                      {"depth_scale", "arbitrary"},
                      {"scale_shared_with", "cameras"},
                      {"width", w},
                      {"height", h},
                      {"intrinsics", {{"fx", dk.fx}, {"fy", dk.fy}, {"cx", dk.cx}, {"cy", dk.cy}}},
                      {"value_range", {lo, hi}},
                      {"background", "none"},
                      {"source_dtype", DTypeDescr(depths.dtype)},
                      {"notes", "MegaSaM depth is not metric: calibrate it before using it as metres"},
                      {"source_files", files}};
  MergePriorsManifest(o.out, o.seq, T, W, H, "depth", depth_entry, opts);
  LogInfo("MegaSaM: {} frames, depth {}x{}, cameras at {}x{}, scale arbitrary", T, w, h, W, H);
}

// ---- SAM -----------------------------------------------------------------------------------

cv::Mat DecodeCocoRle(const Json& rle, const std::string& context) {
  if (!rle.is_object() || !rle.contains("size") || !rle.contains("counts"))
    throw FormatError(context, "an RLE needs 'size' [h, w] and 'counts'", "expected COCO RLE (pycocotools mask.encode)");
  const Json& size = rle["size"];
  if (!size.is_array() || size.size() != 2 || !size[0].is_number() || !size[1].is_number() ||
      !JsonIntegerFits<int>(size[0]) || !JsonIntegerFits<int>(size[1]) || size[0].get<int>() <= 0 ||
      size[1].get<int>() <= 0)
    throw FormatError(context, fmt::format("RLE 'size' must be [h, w] with integers > 0, found {}", size.dump()));
  const int h = size[0].get<int>(), w = size[1].get<int>();
  CheckCeiling(Ceiling::kImagePixels, static_cast<uint64_t>(h) * static_cast<uint64_t>(w), context,
               fmt::format("RLE mask of {}x{}", w, h), "pixels");
  std::vector<int64_t> counts;
  const Json& cj = rle["counts"];
  if (cj.is_array()) {
    for (const auto& v : cj) {
      if (!v.is_number() || !JsonIntegerFits<int64_t>(v))
        throw FormatError(context, fmt::format("RLE 'counts' holds {}, not an integer run length", v.dump()));
      counts.push_back(v.get<int64_t>());
    }
  } else if (cj.is_string()) {
    // pycocotools' compressed form: 5 bits per char (offset 48), bit 0x20 = continuation,
    // bit 0x10 of the last char = sign; from the third count on, deltas to the count two back.
    // Bits are assembled unsigned (a count has at most 12 groups of 5 bits: 60 bits).
    const std::string s = cj.get<std::string>();
    size_t p = 0;
    while (p < s.size()) {
      uint64_t bits = 0;
      int k = 0;
      bool more = true;
      while (more) {
        if (p >= s.size()) throw FormatError(context, "truncated compressed RLE counts");
        if (k == 12) throw FormatError(context, "a compressed RLE count is longer than 60 bits", "the RLE is corrupt");
        const int ch = static_cast<unsigned char>(s[p]) - 48;
        if (ch < 0 || ch > 63) throw FormatError(context, fmt::format("invalid character '{}' in RLE counts", s[p]));
        bits |= static_cast<uint64_t>(ch & 0x1f) << (5 * k);
        more = ch & 0x20;
        ++p;
        ++k;
        if (!more && (ch & 0x10)) bits |= ~uint64_t{0} << (5 * k);  // sign-extend
      }
      int64_t x = static_cast<int64_t>(bits);
      if (counts.size() > 2 && __builtin_add_overflow(x, counts[counts.size() - 2], &x))
        throw FormatError(context, "a compressed RLE count overflows", "the RLE is corrupt");
      counts.push_back(x);
    }
  } else {
    throw FormatError(context, "RLE 'counts' must be a string or a list");
  }
  cv::Mat mask(h, w, CV_8UC1, cv::Scalar(0));
  int64_t pos = 0, total = static_cast<int64_t>(h) * w;
  for (size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] < 0) throw FormatError(context, "negative RLE run");
    if (counts[i] > total - pos) throw FormatError(context, fmt::format("RLE runs cover more than {}x{} pixels", h, w));
    if (i % 2 == 1)
      for (int64_t q = pos; q < pos + counts[i]; ++q) mask.at<uint8_t>(static_cast<int>(q % h), static_cast<int>(q / h)) = 255;
    pos += counts[i];
  }
  if (pos != total) throw FormatError(context, fmt::format("RLE runs cover {} pixels, the mask has {}", pos, total));
  return mask;
}

namespace {
cv::Mat MaskFromPng(const fs::path& file, const SamOptions& o) {
  cv::Mat im = ReadImage(file);
  if (im.depth() == CV_16U) im.convertTo(im, CV_8U, 1.0 / 257.0);
  cv::Mat gray;
  if (im.channels() == 1) gray = im;
  else if (im.channels() == 4) {
    std::vector<cv::Mat> ch;
    cv::split(im, ch);
    cv::max(ch[0], ch[1], gray);
    cv::max(gray, ch[2], gray);
  } else {
    std::vector<cv::Mat> ch;
    cv::split(im, ch);
    cv::max(ch[0], ch[1], gray);
    cv::max(gray, ch[2], gray);
  }
  cv::Mat mask;
  if (o.object_id >= 0) mask = (gray == o.object_id);
  else mask = (gray > o.png_threshold);
  return mask;
}

cv::Mat MaskFromLogits(const fs::path& file, const SamOptions& o) {
  NpyArray a = ReadNpy(file);
  int n = 1, h = 0, w = 0;
  if (a.ndim() == 2) {
    h = static_cast<int>(a.shape[0]);
    w = static_cast<int>(a.shape[1]);
  } else if (a.ndim() == 3) {
    n = static_cast<int>(a.shape[0]);
    h = static_cast<int>(a.shape[1]);
    w = static_cast<int>(a.shape[2]);
  } else if (a.ndim() == 4 && a.shape[1] == 1) {  // SAM2 video (N, 1, H, W)
    n = static_cast<int>(a.shape[0]);
    h = static_cast<int>(a.shape[2]);
    w = static_cast<int>(a.shape[3]);
  } else {
    throw FormatError(file.string(), "logits must be (H, W), (N, H, W) or (N, 1, H, W)");
  }
  if (o.object_index < 0 || o.object_index >= n)
    throw ValueError(file.string(), fmt::format("--object-index {} but the file has {} masks", o.object_index, n));
  auto v = a.ToDoubles();
  cv::Mat mask(h, w, CV_8UC1);
  size_t base = static_cast<size_t>(o.object_index) * h * w;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      double l = v[base + static_cast<size_t>(y) * w + x];
      if (std::isnan(l)) throw ValueError(file.string(), "logits contain NaN");
      mask.at<uint8_t>(y, x) = l > o.logit_threshold ? 255 : 0;
    }
  return mask;
}

cv::Mat MaskFromRleJson(const fs::path& file, const SamOptions& o) {
  Json j = ReadJson(file);
  auto one = [&](const Json& item) -> cv::Mat {
    if (item.is_object() && item.contains("segmentation")) return DecodeCocoRle(item["segmentation"], file.string());
    return DecodeCocoRle(item, file.string());
  };
  if (j.is_array()) {
    if (o.object_index < 0 || o.object_index >= static_cast<int>(j.size()))
      throw ValueError(file.string(), fmt::format("--object-index {} but the file has {} masks", o.object_index, j.size()));
    return one(j[o.object_index]);
  }
  return one(j);
}
}  // namespace

void ImportSamPrior(const SamOptions& o) {
  PriorContext c = MakePriorContext(o);
  SamMaskFormat format = o.format;
  FrameMatchOptions fm = o.frames;
  fm.num_frames = c.num_frames;
  std::string regex;
  if (format == SamMaskFormat::kAuto) {
    auto has = [&](const std::string& ext) { return !ListFiles(o.input, {ext}).empty(); };
    RequireDirectory(o.input, "SAM mask directory");
    int kinds = has(".png") + has(".npy") + has(".json");
    if (kinds != 1)
      throw UsageError("", fmt::format("{}: cannot tell the mask format ({} kinds of .png/.npy/.json files)", o.input.string(), kinds),
                       "pass --format png|logits|rle");
    format = has(".png") ? SamMaskFormat::kPng : has(".npy") ? SamMaskFormat::kLogits : SamMaskFormat::kRle;
  }
  if (format == SamMaskFormat::kPng) regex = ".*\\.png";
  else if (format == SamMaskFormat::kLogits) regex = ".*\\.npy";
  else regex = ".*\\.json";
  auto files = MatchFrameFiles(o.input, regex, fm, "SAM mask");
  auto decode = [&](const fs::path& file) {
    return format == SamMaskFormat::kPng      ? MaskFromPng(file, o)
           : format == SamMaskFormat::kLogits ? MaskFromLogits(file, o)
                                              : MaskFromRleJson(file, o);
  };
  int W = c.width, H = c.height;
  if (W <= 0) {
    cv::Mat first = decode(files[0]);
    W = first.cols;
    H = first.rows;
  }
  CheckPriorsCompatible(o.out, o.seq, static_cast<int>(files.size()), W, H, "sam");
  fs::path dir = SeqDir(o) / "masks";
  ReplaceDir(dir);
  Progress progress("import SAM masks", files.size(), "frame");
  for (size_t f = 0; f < files.size(); ++f) {
    cv::Mat mask = decode(files[f]);
    if (W <= 0) {
      W = mask.cols;
      H = mask.rows;
    }
    if (mask.cols != W || mask.rows != H) {
      cv::Mat resized;
      cv::resize(mask, resized, cv::Size(W, H), 0, 0, cv::INTER_NEAREST);
      mask = resized;
    }
    WritePng(dir / FrameFileName(static_cast<int>(f), ".png"), mask);
    progress.Advance();
  }
  Json entry = {{"source", "sam"},
                {"directory", "masks"},
                {"width", W},
                {"height", H},
                {"source_kind", SamMaskFormatName(format)},
                {"source_files", SourceFilesJson(files)}};
  if (format == SamMaskFormat::kLogits) entry["threshold"] = o.logit_threshold;
  if (format == SamMaskFormat::kPng) entry["threshold"] = o.object_id >= 0 ? o.object_id : o.png_threshold;
  Json opts = PriorOptionsJson(o, "sam");
  opts["format"] = SamMaskFormatName(format);
  opts["object_id"] = o.object_id;
  opts["object_index"] = o.object_index;
  MergePriorsManifest(o.out, o.seq, static_cast<int>(files.size()), W, H, "masks", entry, opts);
}

// ---- Hunyuan3D -----------------------------------------------------------------------------

Mat3d ToolkitFromGltfAxes() { return ZUpFromViewAxes(); }

namespace {
uint32_t ReadU32(const std::string& b, size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

// The base-colour texture of the first textured material of a GLB / glTF, or empty.
cv::Mat TextureFromGltf(const fs::path& path) {
  std::string bytes = ReadFileBytes(path);
  Json gltf;
  std::string bin;
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  if (ext == ".glb") {
    if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) throw FormatError(path.string(), "not a binary glTF (GLB) file");
    size_t at = 12;
    while (at + 8 <= bytes.size()) {
      uint32_t len = ReadU32(bytes, at), type = ReadU32(bytes, at + 4);
      if (at + 8 + len > bytes.size()) throw FormatError(path.string(), "truncated GLB chunk");
      if (type == 0x4E4F534A) gltf = Json::parse(bytes.substr(at + 8, len), nullptr, false);
      else if (type == 0x004E4942) bin = bytes.substr(at + 8, len);
      at += 8 + len;
    }
  } else {
    gltf = Json::parse(bytes, nullptr, false);
  }
  if (gltf.is_discarded() || !gltf.is_object()) throw FormatError(path.string(), "glTF JSON is not readable");
  if (!gltf.contains("materials")) return {};
  for (const auto& mat : gltf["materials"]) {
    if (!mat.contains("pbrMetallicRoughness") || !mat["pbrMetallicRoughness"].contains("baseColorTexture")) continue;
    int ti = mat["pbrMetallicRoughness"]["baseColorTexture"].value("index", -1);
    if (ti < 0 || !gltf.contains("textures") || ti >= static_cast<int>(gltf["textures"].size())) continue;
    int si = gltf["textures"][ti].value("source", -1);
    if (si < 0 || !gltf.contains("images") || si >= static_cast<int>(gltf["images"].size())) continue;
    const Json& image = gltf["images"][si];
    std::string data;
    if (image.contains("bufferView")) {
      const Json& bv = gltf["bufferViews"].at(image["bufferView"].get<int>());
      size_t off = bv.value("byteOffset", 0), len = bv.at("byteLength").get<size_t>();
      if (bv.value("buffer", 0) != 0 || off + len > bin.size()) throw FormatError(path.string(), "texture bufferView outside the GLB buffer");
      data = bin.substr(off, len);
    } else if (image.contains("uri")) {
      std::string uri = image["uri"].get<std::string>();
      if (uri.rfind("data:", 0) == 0) throw FormatError(path.string(), "data-URI textures are not supported", "pass --texture FILE");
      data = ReadFileBytes(ResolveInside(path.parent_path(), uri));
    } else {
      continue;
    }
    cv::Mat buf(1, static_cast<int>(data.size()), CV_8UC1, data.data());
    cv::Mat tex = cv::imdecode(buf, cv::IMREAD_COLOR);
    if (tex.empty()) throw FormatError(path.string(), "the embedded texture image cannot be decoded");
    return tex;
  }
  return {};
}

// map_Kd of the first material in the OBJ's mtllib, or empty.
fs::path TextureFromObj(const fs::path& obj) {
  std::istringstream in(ReadFileBytes(obj));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("mtllib", 0) == 0) {
      std::string name = line.substr(6);
      name.erase(0, name.find_first_not_of(" \t"));
      name.erase(name.find_last_not_of(" \t\r") + 1);
      fs::path mtl = ResolveInside(obj.parent_path(), name);
      if (!fs::exists(mtl)) return {};
      std::istringstream m(ReadFileBytes(mtl));
      std::string l;
      while (std::getline(m, l)) {
        l.erase(0, l.find_first_not_of(" \t"));
        if (l.rfind("map_Kd", 0) == 0) {
          std::string t = l.substr(6);
          t.erase(0, t.find_first_not_of(" \t"));
          t.erase(t.find_last_not_of(" \t\r") + 1);
          return ResolveInside(mtl.parent_path(), t);
        }
      }
      return {};
    }
  }
  return {};
}

// Bilinear sample of a BGR texture at OBJ-convention UV (v = 0 at the bottom, the convention
// core ReadMesh returns for every format), RGB in [0, 1].
Vec3d SampleTexture(const cv::Mat& tex, double u, double v) {
  u = u - std::floor(u);  // wrap (REPEAT)
  v = v - std::floor(v);
  double x = u * tex.cols - 0.5, y = (1.0 - v) * tex.rows - 0.5;
  int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  double ax = x - x0, ay = y - y0;
  Vec3d acc = Vec3d::Zero();
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      int xi = std::clamp(x0 + dx, 0, tex.cols - 1), yi = std::clamp(y0 + dy, 0, tex.rows - 1);
      double wgt = (dx ? ax : 1 - ax) * (dy ? ay : 1 - ay);
      const cv::Vec3b& p = tex.at<cv::Vec3b>(yi, xi);
      acc += wgt * Vec3d(p[2], p[1], p[0]);
    }
  return acc / 255.0;
}
}  // namespace

// Hunyuan3D's axes are the input view's (hunyuan.h): with --axes view the z-up frame of the view
// is turned about z so that the animal's estimated head direction is toolkit +x.
Json HeadingJson(const HeadingEstimate& h) {
  const double deg = 180.0 / M_PI;
  return {{"method", "principal axes of the surface in the horizontal plane; head = the end reaching higher"},
          {"yaw_in_view_deg", h.yaw * deg},
          {"alternative_yaw_in_view_deg", std::remainder(h.yaw + M_PI, 2 * M_PI) * deg},
          {"elongation", h.elongation},
          {"axis_ambiguous", h.axis_ambiguous},
          {"head_end_margin", h.head_end_margin},
          {"head_end_uncertain", h.head_end_uncertain}};
}

void ImportHunyuanPrior(const HunyuanOptions& o) {
  PriorContext c = MakePriorContext(o);
  Mesh mesh = ReadMesh(o.input);
  Mat3d R = Mat3d::Identity();
  Json heading;
  if (o.axes == SourceAxes::kGltf) R = ToolkitFromGltfAxes();
  if (o.axes == SourceAxes::kView) {
    Mesh zup = mesh;
    for (int i = 0; i < zup.num_vertices(); ++i)
      zup.vertices.row(i) = (ZUpFromViewAxes() * Vec3d(mesh.vertices.row(i).transpose())).transpose();
    const HeadingEstimate h = EstimateHeading(zup);
    R = h.rotation * ZUpFromViewAxes();
    heading = HeadingJson(h);
    if (h.axis_ambiguous || h.head_end_uncertain)
      LogWarning("{}: the animal's heading is uncertain (elongation {:.2f}, head-end margin {:.2f}); the shape stage's "
              "multi-start alignment chooses it",
              o.input.string(), h.elongation, h.head_end_margin);
  }
  std::string ext = o.input.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  cv::Mat tex;
  fs::path tex_source;
  if (!o.texture.empty()) {
    tex_source = o.texture;
    tex = ReadImage(o.texture);
  } else if (ext == ".glb" || ext == ".gltf") {
    tex = TextureFromGltf(o.input);
    if (!tex.empty()) tex_source = o.input;
  } else if (ext == ".obj") {
    fs::path t = TextureFromObj(o.input);
    if (!t.empty() && fs::exists(t)) {
      tex = ReadImage(t);
      tex_source = t;
    }
  }
  if (!tex.empty()) {
    if (tex.depth() == CV_16U) tex.convertTo(tex, CV_8U, 1.0 / 257.0);
    if (tex.channels() == 4) cv::cvtColor(tex, tex, cv::COLOR_BGRA2BGR);
    else if (tex.channels() == 1) cv::cvtColor(tex, tex, cv::COLOR_GRAY2BGR);
  }
  for (int i = 0; i < mesh.num_vertices(); ++i) mesh.vertices.row(i) = (R * Vec3d(mesh.vertices.row(i).transpose())).transpose();
  if (mesh.normals.rows() == mesh.vertices.rows())
    for (int i = 0; i < mesh.num_vertices(); ++i) mesh.normals.row(i) = (R * Vec3d(mesh.normals.row(i).transpose())).transpose();
  std::string texture_kind = mesh.colors.rows() == mesh.vertices.rows() ? "vertex_colors" : "none";
  CheckPriorsCompatible(o.out, o.seq, c.num_frames, c.width, c.height, "hunyuan3d");
  fs::path dir = SeqDir(o);
  fs::create_directories(dir);
  for (const char* stale : {"reference_texture.png", "reference_mesh_uv.obj", "reference_mesh_uv.mtl"})
    if (fs::exists(dir / stale)) fs::remove(dir / stale);
  Json entry = {{"source", "hunyuan3d"}, {"file", "reference_mesh.ply"}, {"axes", "toolkit"}, {"source_axes", SourceAxesName(o.axes)}};
  if (o.axes == SourceAxes::kView) {
    entry["source_axes_meaning"] = "input view: glTF +Y up, +Z towards the input camera, +X image right";
    entry["heading"] = heading;
  }
  Json rj = Json::array();
  for (int r = 0; r < 3; ++r) rj.push_back({R(r, 0), R(r, 1), R(r, 2)});
  entry["toolkit_from_source"] = rj;
  entry["units"] = "unitless";
  std::vector<fs::path> sources{o.input};
  if (!tex.empty()) {
    if (mesh.uvs.rows() != mesh.vertices.rows())
      throw FormatError(o.input.string(), "the mesh has a texture but no per-vertex UVs", "re-export with UVs or drop --texture");
    mesh.colors.resize(mesh.num_vertices(), 3);
    for (int i = 0; i < mesh.num_vertices(); ++i) mesh.colors.row(i) = SampleTexture(tex, mesh.uvs(i, 0), mesh.uvs(i, 1)).transpose();
    texture_kind = "vertex_colors";
    WritePng(dir / "reference_texture.png", tex);
    // UV OBJ: one vt per vertex (v = 0 at the bottom), faces v/vt.
    std::string obj = "# paw4d-import prior hunyuan3d: toolkit axes (x forward, y left, z up)\nmtllib reference_mesh_uv.mtl\nusemtl reference\n";
    for (int i = 0; i < mesh.num_vertices(); ++i)
      obj += fmt::format("v {:.9g} {:.9g} {:.9g}\n", mesh.vertices(i, 0), mesh.vertices(i, 1), mesh.vertices(i, 2));
    for (int i = 0; i < mesh.num_vertices(); ++i) obj += fmt::format("vt {:.9g} {:.9g}\n", mesh.uvs(i, 0), mesh.uvs(i, 1));
    for (int f = 0; f < mesh.num_faces(); ++f) {
      int a = mesh.faces(f, 0) + 1, b = mesh.faces(f, 1) + 1, d = mesh.faces(f, 2) + 1;
      obj += fmt::format("f {}/{} {}/{} {}/{}\n", a, a, b, b, d, d);
    }
    WriteFileAtomic(dir / "reference_mesh_uv.obj", obj);
    WriteFileAtomic(dir / "reference_mesh_uv.mtl", "newmtl reference\nKd 1 1 1\nmap_Kd reference_texture.png\n");
    entry["texture_file"] = "reference_texture.png";
    entry["uv_mesh_file"] = "reference_mesh_uv.obj";
    if (tex_source != o.input) sources.push_back(tex_source);
  }
  entry["texture"] = texture_kind;
  entry["num_vertices"] = mesh.num_vertices();
  entry["num_faces"] = mesh.num_faces();
  entry["source_files"] = SourceFilesJson(sources);
  WritePly(dir / "reference_mesh.ply", mesh);
  Json opts = PriorOptionsJson(o, "hunyuan3d");
  opts["axes"] = SourceAxesName(o.axes);
  if (!o.texture.empty()) opts["texture"] = o.texture.string();
  MergePriorsManifest(o.out, o.seq, c.num_frames, c.width, c.height, "reference_mesh", entry, opts);
}

// ---- AniMer+ pose initialisation -----------------------------------------------------------

void ImportAnimerPosePrior(const PosePriorOptions& o) {
  PriorContext c = MakePriorContext(o);
  FrameMatchOptions fm = o.frames;
  fm.num_frames = c.num_frames;
  if (o.allow_missing && fm.pattern.empty())
    throw UsageError("", "--allow-missing needs --pattern (frame numbers come from the file names)");
  fm.allow_missing = o.allow_missing;
  auto files = MatchFrameFiles(o.input, ".*\\.npz", fm, "AniMer+ parameter dump");
  const int T = static_cast<int>(files.size());
  const int J = model::kSmalNumJoints;
  std::vector<double> pose(T * J * 3, 0.0), global(T * 3, 0.0), transl(T * 3, 0.0), Ks(T * 9, 0.0), cam(T * 3, 0.0),
      crop(T * 3, 0.0);
  std::vector<int64_t> valid(T, 0);
  std::vector<Eigen::VectorXd> betas;
  std::vector<fs::path> used;
  int W = c.width, H = c.height;
  for (int t = 0; t < T; ++t) {
    if (files[t].empty()) continue;
    used.push_back(files[t]);
    AnimerFrame fr = ReadAnimerFrame(files[t]);
    int w = W, h = H;
    if (fr.img_width > 0) {
      if (w > 0 && (w != fr.img_width || h != fr.img_height))
        throw ValueError(files[t].string(), fmt::format("img_size {}x{} differs from the image size {}x{}", fr.img_width, fr.img_height, w, h));
      w = fr.img_width;
      h = fr.img_height;
    }
    if (w <= 0) throw UsageError("", "the dumps have no img_size", "pass --dataset or --width/--height");
    W = w;
    H = h;
    if (!betas.empty() && betas[0].size() != fr.betas.size())
      throw FormatError(files[t].string(), fmt::format("{} betas, the first dump has {}", fr.betas.size(), betas[0].size()));
    betas.push_back(fr.betas);
    valid[t] = 1;
    for (int k = 0; k < J; ++k) {
      Vec3d aa = model::MatrixToAxisAngle(fr.rotations[k]);
      for (int d = 0; d < 3; ++d) pose[(t * J + k) * 3 + d] = aa[d];
    }
    for (int d = 0; d < 3; ++d) global[t * 3 + d] = pose[(t * J) * 3 + d];
    Intrinsics K;
    Vec3d tr = AnimerFullCameraTranslation(fr, W, H, o.crop_focal, o.crop_size, &K);
    Mat3d Km = K.K();
    for (int d = 0; d < 3; ++d) {
      transl[t * 3 + d] = tr[d];
      cam[t * 3 + d] = fr.pred_cam[d];
    }
    for (int r = 0; r < 9; ++r) Ks[t * 9 + r] = Km(r / 3, r % 3);
    crop[t * 3] = fr.box_center.x();
    crop[t * 3 + 1] = fr.box_center.y();
    crop[t * 3 + 2] = fr.box_size;
  }
  if (betas.empty()) throw ValueError(o.input.string(), "no frame has a parameter dump");
  // Frames without a dump: the camera intrinsics of the others (same image), identity pose.
  {
    const double f = o.crop_focal / o.crop_size * std::max(W, H);
    Mat3d Km = Intrinsics{f, f, CornerToCentre(W / 2.0), CornerToCentre(H / 2.0), W, H}.K();
    for (int t = 0; t < T; ++t)
      if (!valid[t])
        for (int r = 0; r < 9; ++r) Ks[t * 9 + r] = Km(r / 3, r % 3);
  }
  const int num_valid = static_cast<int>(betas.size());
  const int B = static_cast<int>(betas[0].size());
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(B);
  for (const auto& b : betas) mean += b / num_valid;
  std::vector<double> per_frame;
  for (int t = 0, k = 0; t < T; ++t) {
    const Eigen::VectorXd& b = valid[t] ? betas[k++] : mean;  // frames without a dump: the mean
    for (int i = 0; i < B; ++i) per_frame.push_back(b[i]);
  }
  NpzArchive npz;
  npz["betas"] = NpyArray::FromDoubles(std::vector<double>(mean.data(), mean.data() + B), {B}, DType::kFloat32);
  npz["betas_per_frame"] = NpyArray::FromDoubles(per_frame, {T, B}, DType::kFloat32);
  npz["pose"] = NpyArray::FromDoubles(pose, {T, J, 3}, DType::kFloat32);
  npz["global_orient"] = NpyArray::FromDoubles(global, {T, 3}, DType::kFloat32);
  npz["transl"] = NpyArray::FromDoubles(transl, {T, 3}, DType::kFloat32);
  npz["K"] = NpyArray::FromDoubles(Ks, {T, 3, 3}, DType::kFloat64);
  npz["image_size"] = NpyArray::FromInt64({W, H}, {2}, DType::kInt32);
  npz["valid"] = NpyArray::FromInt64(valid, {T}, DType::kUInt8);
  npz["pred_cam"] = NpyArray::FromDoubles(cam, {T, 3}, DType::kFloat32);
  npz["crop"] = NpyArray::FromDoubles(crop, {T, 3}, DType::kFloat32);
  CheckPriorsCompatible(o.out, o.seq, T, W, H, "animer-plus");
  fs::path dir = SeqDir(o);
  WriteNpz(dir / "pose_init.npz", npz);
  Json entry = {{"source", o.source},
                {"file", "pose_init.npz"},
                {"model", "smal-35"},
                {"num_joints", J},
                {"num_betas", B},
                {"rotation", "axis-angle"},
                {"frame", "camera"},
                {"valid_frames", num_valid},
                {"focal_convention", fmt::format("f = {}/{} * max(W, H)", o.crop_focal, o.crop_size)},
                {"source_files", SourceFilesJson(used)}};
  Json opts = PriorOptionsJson(o, "animer-plus");
  opts["crop_focal"] = o.crop_focal;
  opts["crop_size"] = o.crop_size;
  opts["allow_missing"] = o.allow_missing;
  MergePriorsManifest(o.out, o.seq, T, W, H, "pose_init", entry, opts);
}

// ---- Features ------------------------------------------------------------------------------

void ImportFeaturePrior(const FeatureOptions& o) {
  PriorContext c = MakePriorContext(o);
  FrameMatchOptions fm = o.frames;
  fm.num_frames = c.num_frames;
  auto files = MatchFrameFiles(o.input, ".*\\.npy", fm, "feature map");
  CheckPriorsCompatible(o.out, o.seq, static_cast<int>(files.size()), c.width, c.height, "features");
  fs::path dir = SeqDir(o) / "features";
  ReplaceDir(dir);
  int gh = 0, gw = 0, C = 0;
  FeatureLayout layout = FeatureLayout::kAuto;  // of frame 0
  Progress progress("import features", files.size(), "frame");
  for (size_t f = 0; f < files.size(); ++f) {
    NpyArray a = ReadNpy(files[f]);
    if (a.ndim() != 3) throw FormatError(files[f].string(), fmt::format("feature map has {} dimensions, expected 3", a.ndim()));
    if (a.dtype != DType::kFloat16 && a.dtype != DType::kFloat32 && a.dtype != DType::kFloat64)
      throw FormatError(files[f].string(), "feature maps must be float16/32/64");
    FeatureLayout lay = o.layout;
    if (lay == FeatureLayout::kAuto) {
      if (c.width <= 0) throw UsageError("", "--layout auto needs the image size", "pass --layout hwc|chw, or --dataset/--width/--height");
      double aspect = static_cast<double>(c.width) / c.height;
      auto close = [&](double rows, double cols) { return std::abs(cols / rows - aspect) < 0.1 * aspect; };
      bool chw = close(a.shape[1], a.shape[2]), hwc = close(a.shape[0], a.shape[1]);
      if (chw == hwc)
        throw UsageError("", fmt::format("{}: cannot tell whether shape ({}, {}, {}) is (H,W,C) or (C,H,W)", files[f].string(),
                                         a.shape[0], a.shape[1], a.shape[2]),
                         "pass --layout hwc or --layout chw");
      lay = chw ? FeatureLayout::kChw : FeatureLayout::kHwc;
    }
    const bool chw = lay == FeatureLayout::kChw;
    int h = static_cast<int>(chw ? a.shape[1] : a.shape[0]);
    int w = static_cast<int>(chw ? a.shape[2] : a.shape[1]);
    int ch = static_cast<int>(chw ? a.shape[0] : a.shape[2]);
    if (f == 0) {
      gh = h;
      gw = w;
      C = ch;
      layout = lay;
    } else if (h != gh || w != gw || ch != C || lay != layout) {
      throw FormatError(files[f].string(), fmt::format("feature map ({}x{}x{}, {}) differs from frame 0 ({}x{}x{}, {})", h, w, ch,
                                                       FeatureLayoutName(lay), gh, gw, C, FeatureLayoutName(layout)));
    }
    auto v = a.ToDoubles();
    std::vector<double> out(v.size());
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int k = 0; k < ch; ++k) {
          size_t src = chw ? (static_cast<size_t>(k) * h + y) * w + x : (static_cast<size_t>(y) * w + x) * ch + k;
          double val = v[src];
          if (!std::isfinite(val)) throw ValueError(files[f].string(), "feature map has a non-finite value");
          out[(static_cast<size_t>(y) * w + x) * ch + k] = val;
        }
    WriteNpy(dir / FrameFileName(static_cast<int>(f), ".npy"), NpyArray::FromDoubles(out, {h, w, ch}, DType::kFloat32));
    progress.Advance();
  }
  double sx = o.stride, sy = o.stride;
  if (!(sx > 0)) {
    if (c.width <= 0) throw UsageError("", "the stride is unknown", "pass --stride or the image size (--dataset / --width --height)");
    sx = static_cast<double>(c.width) / gw;
    sy = static_cast<double>(c.height) / gh;
  }
  Json entry = {{"source", o.name},       {"directory", "features"}, {"layout", "HWC"},     {"source_layout", layout == FeatureLayout::kChw ? "CHW" : "HWC"},
                {"channels", C},          {"grid_width", gw},        {"grid_height", gh},   {"stride_x", sx},
                {"stride_y", sy},         {"source_files", SourceFilesJson(files)}};
  Json opts = PriorOptionsJson(o, "features");
  opts["layout"] = FeatureLayoutName(o.layout);
  opts["stride"] = o.stride;
  opts["name"] = o.name;
  MergePriorsManifest(o.out, o.seq, static_cast<int>(files.size()), c.width, c.height, "features", entry, opts);
}

}  // namespace paw4d::io
