// Inputs of one sequence (see sequence_inputs.h).
#include "reconstruct/sequence_inputs.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/option_checks.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "formats/priors.h"

namespace paw4d::recon {
namespace {

constexpr const char* kGroundTruth = "dataset (ground truth)";

Image MatToImage(const cv::Mat& m) {
  cv::Mat d;
  m.convertTo(d, CV_64F);
  Image out(static_cast<size_t>(d.rows) * d.cols);
  for (int v = 0; v < d.rows; ++v)
    for (int u = 0; u < d.cols; ++u) out[static_cast<size_t>(v) * d.cols + u] = d.at<double>(v, u);
  return out;
}

std::vector<fs::path> FrameFiles(const fs::path& dir, const std::string& ext, int count, const std::string& what) {
  RequireDirectory(dir, what + " directory");
  std::vector<fs::path> files;
  for (int i = 0; i < count; ++i) {
    fs::path p = dir / FrameFileName(i, ext);
    if (!fs::is_regular_file(p))
      throw IoError(p.string(), fmt::format("missing {} frame {} of {}", what, i, count),
                    "every frame 0..T-1 needs a file; regenerate or re-import the sequence");
    files.push_back(p);
  }
  const auto present = ListFiles(dir, {ext});
  if (static_cast<int>(present.size()) != count)
    throw FormatError(dir.string(), fmt::format("{} {} files for {} frames", present.size(), what, count),
                      "the number of frames must match the cameras and the metadata");
  return files;
}

// Masks resized by area averaging (soft at the fitting size), depth by nearest neighbour.
Image ResizeMask(const cv::Mat& mask, int w, int h) {
  cv::Mat f;
  mask.convertTo(f, CV_64F, 1.0 / 255.0);
  if (f.cols != w || f.rows != h) cv::resize(f, f, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  return MatToImage(f);
}
Image ResizeDepth(const cv::Mat& depth, int w, int h) {
  cv::Mat d = depth;
  if (d.cols != w || d.rows != h) cv::resize(depth, d, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  Image out = MatToImage(d);
  for (double& z : out)
    if (!std::isfinite(z) || z < 0) z = 0;
  return out;
}

// The priors manifest entry of the sequence (null when the priors do not have it).
Json ReadSequencePriors(const fs::path& priors, const std::string& name, int num_frames) {
  if (priors.empty()) return Json();
  const formats::PriorsManifest pm = formats::ReadPriorsManifest(priors);
  const formats::PriorsSequence* s = pm.Find(name);
  if (!s) {
    LogWarning("priors {}: no entry for sequence {}; using the dataset's inputs", priors.string(), name);
    return Json();
  }
  if (s->num_frames > 0 && s->num_frames != num_frames)
    throw FormatError((priors / formats::layout::kManifestFile).string(),
                      fmt::format("priors of {} have {} frames, the dataset {}", name, s->num_frames, num_frames),
                      "re-import the priors for this dataset");
  return s->priors;
}

bool HasPrior(const SequenceInputs& in, const char* kind) { return in.priors.is_object() && in.priors.contains(kind); }

void LoadCameras(SequenceInputs* in, const fs::path& seq_dir, int num_frames) {
  fs::path cam_path = seq_dir / "cameras.json";
  in->sources["cameras"] = {{"source", kGroundTruth}, {"file", cam_path.string()}};
  if (HasPrior(*in, "cameras")) {
    const Json& e = in->priors["cameras"];
    cam_path = ResolveInside(in->prior_dir, e.value("file", std::string("cameras.json")));
    in->uses_gt_cameras = false;
    in->cameras_metric = e.value("scale", std::string()) == "metric";
    in->cameras_z_up = e.value("world_frame", std::string()) == "toolkit";
    in->sources["cameras"] = {{"source", e.value("source", std::string("prior"))},
                              {"file", cam_path.string()},
                              {"scale", e.value("scale", std::string("unknown"))},
                              {"world_frame", e.value("world_frame", std::string("unknown"))}};
  }
  const CameraSequence cams = ReadCameras(cam_path);
  if (static_cast<int>(cams.frames.size()) != num_frames)
    throw FormatError(cam_path.string(), fmt::format("{} cameras for {} frames", cams.frames.size(), num_frames),
                      "cameras and frames must agree in count");
  for (size_t i = 0; i < cams.frames.size(); ++i) {
    const Intrinsics& k = cams.frames[i].intrinsics;
    if (k.width != in->width || k.height != in->height)
      throw FormatError(cam_path.string(),
                        fmt::format("camera {} is {}x{} but the frames are {}x{}", i, k.width, k.height, in->width,
                                    in->height),
                        "cameras and frames must agree in image size");
    const Isometry3d& wc = cams.frames[i].world_from_camera;
    if (!wc.matrix().allFinite())
      throw FormatError(cam_path.string(), fmt::format("camera {} has a non-finite world_from_camera", i),
                        "re-export or re-import the cameras");
  }
  in->cameras = cams.frames;
}

// Which depth directory feeds the depth terms, and whether it shares the cameras' scale.
fs::path ChooseDepth(SequenceInputs* in, const fs::path& seq_dir) {
  if (HasPrior(*in, "depth")) {
    const Json& e = in->priors["depth"];
    const fs::path dir = ResolveInside(in->prior_dir, e.value("directory", std::string("depth")));
    const std::string scale = e.value("depth_scale", std::string("unknown"));
    const bool shared = e.value("scale_shared_with", std::string()) == "cameras" && HasPrior(*in, "cameras");
    in->depth_consistent = shared || (scale == "metric" && in->cameras_metric);
    in->sources["depth"] = {{"source", e.value("source", std::string("prior"))},
                            {"directory", dir.string()},
                            {"depth_scale", scale},
                            {"scale_shared_with_cameras", shared}};
    return dir;
  }
  if (fs::is_directory(seq_dir / "depth")) {
    in->uses_gt_depth = true;
    in->depth_consistent = in->cameras_metric;  // metric depth against prior cameras of unknown scale: calibrate
    in->sources["depth"] = {{"source", kGroundTruth}, {"directory", (seq_dir / "depth").string()}};
    return seq_dir / "depth";
  }
  in->sources["depth"] = {{"source", "none"}};
  return {};
}

void LoadFrames(SequenceInputs* in, const fs::path& seq_dir, int num_frames, const SequenceInputOptions& o) {
  in->rgb_files = FrameFiles(seq_dir / "rgb", ".png", num_frames, "rgb");
  in->uses_gt_masks = !HasPrior(*in, "masks");
  const fs::path mask_dir = in->uses_gt_masks
                                ? seq_dir / "mask"
                                : ResolveInside(in->prior_dir, in->priors["masks"].value("directory", std::string("masks")));
  in->sources["masks"] = {{"source", in->uses_gt_masks ? std::string(kGroundTruth)
                                                       : in->priors["masks"].value("source", std::string("prior"))},
                          {"directory", mask_dir.string()}};
  const auto mask_files = FrameFiles(mask_dir, ".png", num_frames, "mask");
  const fs::path depth_dir = ChooseDepth(in, seq_dir);
  std::vector<fs::path> depth_files;
  if (!depth_dir.empty()) depth_files = FrameFiles(depth_dir, ".exr", num_frames, "depth");

  const double s = static_cast<double>(o.fit_size) / std::max(in->width, in->height);
  const int fw = s < 1 ? std::max(8, static_cast<int>(std::lround(in->width * s))) : in->width;
  const int fh = s < 1 ? std::max(8, static_cast<int>(std::lround(in->height * s))) : in->height;
  in->frames.resize(num_frames);
  for (int i = 0; i < num_frames; ++i) {
    FrameObservation& obs = in->frames[i];
    obs.camera = in->cameras[i];
    obs.camera.intrinsics = in->cameras[i].intrinsics.Resized(fw, fh);
    obs.mask = ResizeMask(ReadMask(mask_files[i]), fw, fh);
    if (!depth_files.empty()) obs.depth = ResizeDepth(ReadExr(depth_files[i]), fw, fh);
    PrepareObservation(&obs, o.edge_eps, mask_files[i].string());
  }
}

// The cameras a pose prior's source assumed: `K` (T, 3, 3) at `image_size` [W, H]; empty when the
// file has no K (then its translation is taken as meant for the fit's camera).
std::vector<Intrinsics> PoseInitIntrinsics(const NpzArchive& a, const fs::path& npz, int num_frames) {
  if (!a.count("K")) return {};
  const NpyArray& k = a.at("K");
  if (k.size() != 9 * static_cast<int64_t>(num_frames) || !a.count("image_size") || a.at("image_size").size() != 2)
    throw FormatError(npz.string(), "K must be (T, 3, 3) with T = the number of frames, beside image_size (2,)",
                      "re-import the pose prior (docs/formats/priors.md)");
  const auto kv = k.ToDoubles(), size = a.at("image_size").ToDoubles();
  std::vector<Intrinsics> cameras(num_frames);
  for (int t = 0; t < num_frames; ++t) {
    Mat3d m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = kv[9 * static_cast<size_t>(t) + 3 * r + c];
    cameras[t] = Intrinsics::FromK(m, static_cast<int>(size[0]), static_cast<int>(size[1]));
    cameras[t].Check(fmt::format("{} K of frame {}", npz.string(), t));
  }
  return cameras;
}

// The pose prior as read (camera frames); has_pose_init once PlacePoseInit placed it.
void LoadPoseInit(SequenceInputs* in, int num_frames, const model::ArticulatedModel& model) {
  in->sources["pose_init"] = {{"source", "rest pose placed by mask and depth"}};
  if (!HasPrior(*in, "pose_init")) return;
  const fs::path npz = ResolveInside(in->prior_dir, in->priors["pose_init"].value("file", std::string("pose_init.npz")));
  const NpzArchive a = ReadNpz(npz);
  auto get = [&](const char* key) -> const NpyArray& {
    auto it = a.find(key);
    if (it == a.end()) throw FormatError(npz.string(), fmt::format("missing array '{}'", key), "re-import the pose prior");
    return it->second;
  };
  const NpyArray& pose = get("pose");
  const NpyArray& transl = get("transl");
  const int nj = model.num_joints();
  if (pose.ndim() != 3 || pose.shape[0] != num_frames || pose.shape[2] != 3 || transl.size() != 3 * num_frames)
    throw FormatError(npz.string(), "pose must be (T, J, 3) and transl (T, 3) with T = the number of frames", "");
  if (pose.shape[1] != nj) {
    LogWarning("{}: pose prior has {} joints, the model {}: ignored (placing the rest pose instead)", in->name,
               pose.shape[1], nj);
    return;
  }
  const auto pv = pose.ToDoubles(), tv = transl.ToDoubles();
  Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());
  if (a.count("betas")) {
    const auto bv = a.at("betas").ToDoubles();
    if (static_cast<int>(bv.size()) == model.num_betas())
      for (size_t b = 0; b < bv.size(); ++b) betas[b] = bv[b];
    else
      LogWarning("{}: pose prior has {} betas, the model {}: its shape is not used", in->name, bv.size(),
                 model.num_betas());
  }
  in->pose_init_betas = betas;
  const std::vector<Intrinsics> source_cameras = PoseInitIntrinsics(a, npz, num_frames);
  in->pose_init_camera.resize(num_frames);
  for (int t = 0; t < num_frames; ++t) {
    CameraFramePose& p = in->pose_init_camera[t];
    p.pose.resize(nj, 3);
    for (int k = 0; k < nj; ++k)
      for (int c = 0; c < 3; ++c) p.pose(k, c) = pv[(static_cast<size_t>(t) * nj + k) * 3 + c];
    p.translation = Vec3d(tv[3 * t], tv[3 * t + 1], tv[3 * t + 2]);
    if (!source_cameras.empty()) p.intrinsics = source_cameras[t];
  }
  in->sources["pose_init"] = {{"source", in->priors["pose_init"].value("source", std::string("prior"))},
                              {"file", npz.string()}};
}

}  // namespace

Json InputWorld::ToJson() const {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({rotation(r, 0), rotation(r, 1), rotation(r, 2)});
  return {{"scale", scale}, {"rotation", rows}, {"formula", "x_input = scale * rotation * x_fit"}};
}

cv::Mat ObservedMask(const FrameObservation& obs) {
  const Intrinsics& k = obs.camera.intrinsics;
  cv::Mat m(k.height, k.width, CV_8U);
  for (int q = 0; q < k.width * k.height; ++q) m.data[q] = obs.mask_binary[q] ? 255 : 0;
  return m;
}

cv::Mat ObservedDepth(const FrameObservation& obs) {
  const Intrinsics& k = obs.camera.intrinsics;
  cv::Mat d(k.height, k.width, CV_32F, cv::Scalar(0));
  if (obs.depth.empty()) return d;
  for (int q = 0; q < k.width * k.height; ++q) d.ptr<float>()[q] = static_cast<float>(obs.depth[q]);
  return d;
}

Vec3d SameImagePlacement(const Vec3d& in_prior_camera, const Intrinsics& prior, const Intrinsics& fit) {
  const double z = in_prior_camera.z();
  if (prior.width <= 0 || !(z > 0)) return in_prior_camera;  // no source camera, or no pixel (e.g. a frame without detection)
  const Intrinsics source = prior.Resized(fit.width, fit.height);
  const double u = source.fx * in_prior_camera.x() / z + source.cx, v = source.fy * in_prior_camera.y() / z + source.cy;
  const double z_fit = z * std::sqrt((fit.fx * fit.fy) / (source.fx * source.fy));
  return Vec3d((u - fit.cx) * z_fit / fit.fx, (v - fit.cy) * z_fit / fit.fy, z_fit);
}

void PlacePoseInit(SequenceInputs* in, const model::ArticulatedModel& model) {
  if (in->pose_init_camera.empty()) return;
  FrameParams rest;
  rest.pose = MatX3d::Zero(model.num_joints(), 3);
  rest.translation.setZero();
  const Vec3d root = PoseModel(model, in->pose_init_betas, 1.0, rest).joints.row(0).transpose();
  in->pose_init.resize(in->pose_init_camera.size());
  for (size_t t = 0; t < in->pose_init_camera.size(); ++t) {
    const CameraFramePose& c = in->pose_init_camera[t];
    FrameParams& p = in->pose_init[t];
    const Isometry3d& wc = in->frames[t].camera.world_from_camera;
    p.pose = c.pose;
    p.pose.row(0) = model::MatrixToAxisAngle(wc.linear() * model::AxisAngleToMatrix(c.pose.row(0).transpose())).transpose();
    const Vec3d root_in_camera = SameImagePlacement(root + c.translation, c.intrinsics, in->frames[t].camera.intrinsics);
    p.translation = wc.linear() * root_in_camera + wc.translation() - root;
  }
  in->has_pose_init = true;
}

SequenceInputs LoadSequenceInputs(const fs::path& seq_dir, const SequenceInputOptions& o,
                                  const model::ArticulatedModel& model) {
  o.Check();
  SequenceInputs in;
  RequireDirectory(seq_dir, "sequence directory");
  in.name = seq_dir.filename().string();
  if (in.name.empty()) in.name = seq_dir.parent_path().filename().string();
  const formats::SequenceMeta meta = formats::ReadSequenceMeta(seq_dir);
  const int num_frames = meta.sequence.num_frames;
  in.width = meta.width;
  in.height = meta.height;
  in.species = meta.sequence.species;

  const Json priors_seq = ReadSequencePriors(o.priors, in.name, num_frames);
  if (priors_seq.is_object()) in.prior_dir = o.priors / in.name, in.priors = priors_seq;
  LoadCameras(&in, seq_dir, num_frames);
  LoadFrames(&in, seq_dir, num_frames, o);
  LoadPoseInit(&in, num_frames, model);
  PlacePoseInit(&in, model);
  return in;
}

void SequenceInputOptions::Check() const {
  RequireAtLeast("--fit-size (pixels)", fit_size, 16);
  RequirePositive("edge_eps", edge_eps, "the fit configuration's Sobel smoothing");
}

}  // namespace paw4d::recon
