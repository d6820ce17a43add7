// Simulated priors (see prior_sim.h and docs/generator.md, section "priors").
#include "dataset_gen/prior_sim.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/random.h"
#include "core/npy.h"
#include "dataset_gen/prior_pose.h"
#include "model/joint_map.h"
#include "model/model.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "formats/priors.h"

namespace paw4d::gen {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr const char* kSource = "simulated (paw4d-gen priors)";

// The toolkit's SplitMix64 stream (core/random.h: portable, std distributions differ between
// standard libraries) with the normal and direction samples the priors need.
class Rng {
 public:
  explicit Rng(uint64_t seed) : stream_(seed) {}
  uint64_t Next() { return stream_.Next(); }
  double Uniform() { return stream_.Uniform(); }  // [0, 1)
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  double Normal() {  // Box–Muller; 1 − U avoids log(0)
    const double u1 = 1.0 - Uniform(), u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  Vec3d Normal3() {
    const double x = Normal(), y = Normal();
    return Vec3d(x, y, Normal());
  }
  Vec3d UnitVector() {
    Vec3d v = Normal3();
    while (v.norm() < 1e-12) v = Normal3();
    return v.normalized();
  }

 private:
  SplitMix64 stream_;
};

// Independent streams per (seed, sequence, component, frame): adding a kind or a sequence does
// not change the others.
uint64_t StreamSeed(uint64_t seed, const std::string& tag, int64_t index = -1) {
  Rng r(seed ^ 0xA0761D6478BD642Full);
  uint64_t h = r.Next();
  for (unsigned char c : tag) h = Rng(h ^ c).Next();
  return Rng(h ^ static_cast<uint64_t>(index + 1) * 0xE7037ED1A0B428DBull).Next();
}

Mat3d SmallRotation(const Vec3d& rotation_vector) {
  const double a = rotation_vector.norm();
  if (a == 0) return Mat3d::Identity();
  return Eigen::AngleAxisd(a, rotation_vector / a).toRotationMatrix();
}

struct ParamEntry {
  const char* name;
  double PriorSimParams::*field;
  double per_level;  // size at level 1
};
const std::vector<ParamEntry>& ParamTable() {
  static const std::vector<ParamEntry> table = {
      {"camera_rotation_deg", &PriorSimParams::camera_rotation_deg, 0.3},
      {"camera_translation_m", &PriorSimParams::camera_translation_m, 0.01},
      {"drift_rotation_deg", &PriorSimParams::drift_rotation_deg, 1.0},
      {"drift_translation_m", &PriorSimParams::drift_translation_m, 0.05},
      {"focal_error", &PriorSimParams::focal_error, 0.02},
      {"depth_noise", &PriorSimParams::depth_noise, 0.03},
      {"depth_frame_scale", &PriorSimParams::depth_frame_scale, 0.01},
      {"depth_blur_px", &PriorSimParams::depth_blur_px, 0.75},
      {"depth_far_m", &PriorSimParams::depth_far_m, 0.0},  // level-dependent: 30 m / L (see AtLevel)
      {"mask_offset_px", &PriorSimParams::mask_offset_px, 1.0},
      {"mask_boundary_px", &PriorSimParams::mask_boundary_px, 0.75},
      {"mask_drop_rate", &PriorSimParams::mask_drop_rate, 0.02},
      {"mask_shift_rate", &PriorSimParams::mask_shift_rate, 0.02},
      {"mask_shift_px", &PriorSimParams::mask_shift_px, 3.0},
      {"pose_rotation_deg", &PriorSimParams::pose_rotation_deg, 5.0},
      {"pose_root_deg", &PriorSimParams::pose_root_deg, 3.0},
      {"pose_depth_error", &PriorSimParams::pose_depth_error, 0.05},
      {"pose_swap_rate", &PriorSimParams::pose_swap_rate, 0.03},
      {"pose_flip_rate", &PriorSimParams::pose_flip_rate, 0.01},
  };
  return table;
}
bool IsCameraParam(const std::string& n) { return n.rfind("camera_", 0) == 0 || n.rfind("drift_", 0) == 0 || n == "focal_error"; }
bool IsDepthParam(const std::string& n) { return n.rfind("depth_", 0) == 0; }

Json MatrixRows(const Mat3d& m) {
  Json rows = Json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

// Smooth zero-mean field of unit standard deviation: white noise blurred with σ = `corr_px`.
cv::Mat SmoothNoiseField(int width, int height, double corr_px, Rng& rng) {
  cv::Mat f(height, width, CV_64F);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) f.at<double>(v, u) = rng.Normal();
  cv::GaussianBlur(f, f, cv::Size(0, 0), corr_px, corr_px, cv::BORDER_REFLECT);
  cv::Scalar mean, sd;
  cv::meanStdDev(f, mean, sd);
  if (sd[0] > 0) f = (f - mean[0]) / sd[0];
  return f;
}

// Signed distance (pixels) to the mask boundary, positive inside, ±0.5 at the pixels next to it,
// so that "sdf + offset > 0" is the mask itself at offset 0 and grows it by about `offset` px.
cv::Mat SignedDistance(const cv::Mat& mask) {
  const cv::Mat fg = mask > 127, bg = mask <= 127;
  cv::Mat in, out;
  cv::distanceTransform(fg, in, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);  // fg: distance to the nearest bg
  cv::distanceTransform(bg, out, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  cv::Mat sdf(mask.size(), CV_64F);
  const bool no_bg = cv::countNonZero(bg) == 0, no_fg = cv::countNonZero(fg) == 0;
  for (int v = 0; v < mask.rows; ++v)
    for (int u = 0; u < mask.cols; ++u) {
      const bool inside = fg.at<uint8_t>(v, u) != 0;
      double d = inside ? (no_bg ? 1e6 : in.at<float>(v, u) - 0.5) : -(no_fg ? 1e6 : out.at<float>(v, u) - 0.5);
      sdf.at<double>(v, u) = d;
    }
  return sdf;
}

cv::Mat ShiftMask(const cv::Mat& mask, int dx, int dy) {
  cv::Mat out = cv::Mat::zeros(mask.size(), CV_8U);
  const cv::Mat m = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, dy);
  cv::warpAffine(mask, out, m, mask.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT, cv::Scalar(0));
  return out;
}

struct SequenceMeta {
  std::string name;
  std::string species;  // meta.json "species" (a preset name of the model, or not)
  int num_frames = 0, width = 0, height = 0;
  std::string meta_sha256;
};

SequenceMeta ReadSequenceMeta(const fs::path& dataset, const std::string& name) {
  const formats::SequenceMeta meta = formats::ReadSequenceMeta(ResolveInside(dataset, name));
  SequenceMeta s;
  s.name = name;
  s.num_frames = meta.sequence.num_frames;
  s.width = meta.width;
  s.height = meta.height;
  s.species = meta.sequence.species;
  s.meta_sha256 = meta.sha256;
  return s;
}

fs::path FrameFile(const fs::path& dir, int frame, const char* ext, const char* what) {
  const fs::path p = dir / FrameFileName(frame, ext);
  if (!fs::is_regular_file(p))
    throw IoError(p.string(), fmt::format("missing {} frame {}", what, frame), "the dataset sequence is incomplete: regenerate it");
  return p;
}

Json KindEntry(Json entry, const SequenceMeta& seq, const PriorSimOptions& o, const Json& options) {
  entry["source"] = kSource;
  entry["simulated"] = true;
  entry["source_files"] = Json::array({{{"path", (o.dataset / seq.name / "meta.json").string()}, {"sha256", seq.meta_sha256}}});
  return formats::PriorEntry(std::move(entry), "paw4d-gen", options);
}

// The sequence's GT joints (DATASET/<seq>/joints.npy, (T, J, 3) world metres) as T J×3 matrices.
std::vector<MatX3d> ReadGtJoints(const fs::path& seq_dir, int num_frames) {
  const fs::path file = seq_dir / "joints.npy";
  if (!fs::is_regular_file(file))
    throw IoError(file.string(), "missing: the pose prior is fitted to the GT joints",
                  "drop pose_init from --kinds (this sequence has no GT joints)");
  const NpyArray a = ReadNpy(file);
  if (a.ndim() != 3 || a.shape[0] != num_frames || a.shape[2] != 3)
    throw FormatError(file.string(), fmt::format("joints must be (T, J, 3) with T = {} frames", num_frames),
                      "regenerate the sequence");
  const auto v = a.ToDoubles();
  const auto nj = static_cast<Eigen::Index>(a.shape[1]);
  std::vector<MatX3d> joints(num_frames, MatX3d(nj, 3));
  for (int t = 0; t < num_frames; ++t)
    for (Eigen::Index k = 0; k < nj; ++k)
      for (int c = 0; c < 3; ++c) joints[t](k, c) = v[(static_cast<size_t>(t) * nj + k) * 3 + c];
  return joints;
}

// PRIORS/<seq>/pose_init.npz as docs/formats/priors.md specifies it (simulated: no `pred_cam`
// and `crop`, which only an image-crop estimator has; priors 1.3.0).
void WritePoseInit(const fs::path& file, const CameraPosePrior& prior, const CameraSequence& gt_cams, int width,
                   int height) {
  const auto T = static_cast<int64_t>(prior.pose.size());
  const auto J = static_cast<int64_t>(prior.pose.empty() ? 0 : prior.pose[0].rows());
  const auto B = static_cast<int64_t>(prior.betas.size());
  std::vector<double> pose, global, transl, ks, betas(prior.betas.data(), prior.betas.data() + B), per_frame;
  for (int64_t t = 0; t < T; ++t) {
    for (int64_t k = 0; k < J; ++k)
      for (int c = 0; c < 3; ++c) pose.push_back(prior.pose[t](k, c));
    for (int c = 0; c < 3; ++c) global.push_back(prior.pose[t](0, c)), transl.push_back(prior.transl[t][c]);
    const Mat3d k = gt_cams.frames[t].intrinsics.K();
    for (int r = 0; r < 9; ++r) ks.push_back(k(r / 3, r % 3));
    per_frame.insert(per_frame.end(), betas.begin(), betas.end());
  }
  NpzArchive npz;
  npz["betas"] = NpyArray::FromDoubles(betas, {B}, DType::kFloat32);
  npz["betas_per_frame"] = NpyArray::FromDoubles(per_frame, {T, B}, DType::kFloat32);
  npz["pose"] = NpyArray::FromDoubles(pose, {T, J, 3}, DType::kFloat32);
  npz["global_orient"] = NpyArray::FromDoubles(global, {T, 3}, DType::kFloat32);
  npz["transl"] = NpyArray::FromDoubles(transl, {T, 3}, DType::kFloat32);
  npz["K"] = NpyArray::FromDoubles(ks, {T, 3, 3}, DType::kFloat64);
  npz["image_size"] = NpyArray::FromInt64({width, height}, {2}, DType::kInt32);
  npz["valid"] = NpyArray::FromInt64(std::vector<int64_t>(T, 1), {T}, DType::kUInt8);
  WriteNpz(file, npz);
}

// The pose prior of one sequence: IK of the built-in model onto the GT joints, moved into each
// GT camera's frame, then the estimator-like errors. Returns its manifest entry (without KindEntry).
Json SimulatePoseInit(const model::ArticulatedModel& model, const SequenceMeta& seq, const fs::path& gt,
                      const CameraSequence& gt_cams, const PriorSimParams& p, uint64_t seed, const fs::path& dir) {
  const std::vector<MatX3d> joints = ReadGtJoints(gt, seq.num_frames);
  const auto pairs = model::AnimalJointMap(model.joint_names);
  for (auto [m, g] : pairs)
    if (g >= joints[0].rows())
      throw FormatError((gt / "joints.npy").string(),
                        fmt::format("{} joints per frame, not the SMAL-35 layout of the built-in animals", joints[0].rows()),
                        "drop pose_init from --kinds (the joint map fits the built-in animals' rigs only)");
  const bool preset = model.presets.count(seq.species) > 0;
  const Eigen::VectorXd betas0 = preset ? model.presets.at(seq.species) : Eigen::VectorXd::Zero(model.num_betas());
  JointFit fit;
  try {
    fit = FitModelToJoints(model, joints, pairs, betas0);
  } catch (const ValueError& e) {
    throw FormatError((gt / "joints.npy").string(), e.problem(), "regenerate the sequence");
  }
  const CameraPosePrior prior = SimulatePoseErrors(model, ToCameraFrames(model, fit, gt_cams), p, seed);
  WritePoseInit(dir / "pose_init.npz", prior, gt_cams, seq.width, seq.height);
  Json events = Json::object();
  for (size_t t = 0; t < prior.events.size(); ++t)
    if (prior.events[t] != "ok") events[std::to_string(t)] = prior.events[t];
  return {{"file", "pose_init.npz"},
          {"model", "smal-35"},
          {"model_source", model.source},
          {"num_joints", model.num_joints()},
          {"num_betas", model.num_betas()},
          {"rotation", "axis-angle"},
          {"frame", "camera"},
          {"translation_units", "metres (the model's own units, not the prior cameras' scale)"},
          {"valid_frames", seq.num_frames},
          {"focal_convention", "the dataset's intrinsics (K); simulated, no crop camera"},
          {"ik", {{"method", "Levenberg-Marquardt on the model's analytic joint Jacobian, joint map of model/joint_map.h"},
                  {"initial_betas", preset ? "preset " + seq.species : "model mean"},
                  {"mapped_joints", pairs.size()},
                  {"rms_m", fit.RmsOverFrames()},
                  {"max_frame_rms_m", fit.MaxFrameRms()}}},
          {"frame_events", events},
          {"notes", "simulated AniMer+-like pose: the built-in model fitted to the GT joints, in each GT camera's "
                    "frame, with joint-angle, root and depth noise, leg swaps and flipped frames; not AniMer+ output"}};
}

// One sequence: reads the ground truth, writes PRIORS/<seq>/..., returns its manifest entry.
formats::PriorsSequence SimulateSequence(const PriorSimOptions& o, const PriorSimParams& p, const SequenceMeta& seq,
                                         const fs::path& out, const Json& options, const model::ArticulatedModel* model) {
  const fs::path gt = ResolveInside(o.dataset, seq.name);
  const fs::path dir = out / seq.name;
  fs::create_directories(dir);
  const Similarity world = RandomWorldSimilarity(StreamSeed(o.seed, seq.name + "/world"), o.world_scale);
  const auto has = [&](PriorKind k) { return std::find(o.kinds.begin(), o.kinds.end(), k) != o.kinds.end(); };
  Json priors = Json::object();
  Json events_json = Json::object();

  const CameraSequence gt_cams = ReadCameras(gt / "cameras.json");
  if (static_cast<int>(gt_cams.frames.size()) != seq.num_frames)
    throw FormatError((gt / "cameras.json").string(),
                      fmt::format("{} cameras for {} frames", gt_cams.frames.size(), seq.num_frames), "regenerate the sequence");
  CameraSequence prior_cams;
  if (has(PriorKind::kCameras)) {
    prior_cams = SimulateCameras(gt_cams, world, p, StreamSeed(o.seed, seq.name + "/cameras"));
    WriteCameras(dir / "cameras.json", prior_cams);
    priors["cameras"] = KindEntry(
        {{"file", "cameras.json"}, {"scale", "arbitrary"}, {"world_frame", "source"},
         {"source_width", seq.width}, {"source_height", seq.height},
         {"notes", "simulated: the dataset's cameras in a world moved by a random similarity, with per-frame noise, "
                   "a slow drift and a focal error (docs/generator.md); not MegaSaM output"}},
        seq, o, options);
  }
  if (has(PriorKind::kDepth)) {
    const fs::path depth_out = dir / "depth";
    fs::create_directories(depth_out);
    double lo = std::numeric_limits<double>::infinity(), hi = 0;
    for (int t = 0; t < seq.num_frames; ++t) {
      const cv::Mat z = ReadExr(FrameFile(gt / "depth", t, ".exr", "depth"));
      if (z.cols != seq.width || z.rows != seq.height)
        throw FormatError((gt / "depth" / FrameFileName(t, ".exr")).string(),
                          fmt::format("depth is {}x{}, the sequence {}x{}", z.cols, z.rows, seq.width, seq.height), "");
      const cv::Mat zp = SimulateDepth(z, world.scale, p, StreamSeed(o.seed, seq.name + "/depth", t));
      double mn, mx;
      cv::minMaxLoc(zp, &mn, &mx);
      lo = std::min(lo, mn), hi = std::max(hi, mx);
      WriteExrDepth(depth_out / FrameFileName(t, ".exr"), zp);
    }
    // The depth's K: the cameras it is consistent with (the prior's when written, else the dataset's).
    const Intrinsics& k = (has(PriorKind::kCameras) ? prior_cams : gt_cams).frames[0].intrinsics;
    priors["depth"] = KindEntry(
        {{"directory", "depth"}, {"depth_scale", "arbitrary"},
         {"scale_shared_with", has(PriorKind::kCameras) ? "cameras" : "none"},
         {"width", seq.width}, {"height", seq.height},
         {"intrinsics", {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}}},
         {"value_range", {lo, hi}}, {"background", "far_clip"}, {"source_dtype", "float32"},
         {"notes", has(PriorKind::kCameras)
                       ? "simulated: dataset depth x the world scale of the prior cameras, with noise, blur and far clip"
                       : "simulated: dataset depth x an unknown scale (the cameras stay the dataset's: calibrate it)"}},
        seq, o, options);
  }
  if (has(PriorKind::kMasks)) {
    std::vector<cv::Mat> masks(seq.num_frames);
    for (int t = 0; t < seq.num_frames; ++t) {
      masks[t] = ReadMask(FrameFile(gt / "mask", t, ".png", "mask"));
      if (masks[t].cols != seq.width || masks[t].rows != seq.height)
        throw FormatError((gt / "mask" / FrameFileName(t, ".png")).string(), "mask size differs from the sequence", "");
    }
    std::vector<std::string> events;
    const auto sim = SimulateMasks(masks, p, StreamSeed(o.seed, seq.name + "/masks"), &events);
    fs::create_directories(dir / "masks");
    for (int t = 0; t < seq.num_frames; ++t) WritePng(dir / "masks" / FrameFileName(t, ".png"), sim[t]);
    Json ev = Json::object();
    for (int t = 0; t < seq.num_frames; ++t)
      if (events[t] != "ok") ev[std::to_string(t)] = events[t];
    priors["masks"] = KindEntry({{"directory", "masks"}, {"width", seq.width}, {"height", seq.height},
                                 {"source_kind", "png"}, {"frame_events", ev},
                                 {"notes", "simulated SAM-like masks: erosion/dilation, boundary noise, stale "
                                           "(dropped) and shifted frames; not SAM output"}},
                                seq, o, options);
  }
  if (has(PriorKind::kPoseInit))
    priors["pose_init"] = KindEntry(
        SimulatePoseInit(*model, seq, gt, gt_cams, p, StreamSeed(o.seed, seq.name + "/pose_init"), dir), seq, o, options);
  formats::PriorsSequence entry;
  entry.name = seq.name;
  entry.num_frames = seq.num_frames;
  entry.image_width = seq.width;
  entry.image_height = seq.height;
  entry.records["simulation"] = {{"prior_from_dataset", PriorFromDatasetJson(world)}, {"params", p.ToJson()},
                                 {"level", o.level}, {"seed", o.seed}};
  entry.priors = priors;
  return entry;
}

}  // namespace

// ---- The prior's world ----------------------------------------------------------------------
Camera MoveCamera(const Similarity& prior_from_dataset, const Camera& gt) {
  Camera c = gt;
  c.world_from_camera.linear() = prior_from_dataset.rotation * gt.world_from_camera.linear();
  c.world_from_camera.translation() = prior_from_dataset.Apply(Vec3d(gt.world_from_camera.translation()));
  return c;
}

Json PriorFromDatasetJson(const Similarity& w) {
  return {{"scale", w.scale},
          {"rotation", MatrixRows(w.rotation)},
          {"translation", {w.translation.x(), w.translation.y(), w.translation.z()}},
          {"formula", "x_prior = scale * rotation * x_dataset + translation"}};
}

Similarity RandomWorldSimilarity(uint64_t seed, double fixed_scale) {
  Rng rng(seed);
  Similarity w;
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());  // uniform on SO(3)
  if (q.norm() < 1e-12) q = Eigen::Quaterniond::Identity();
  w.rotation = q.normalized().toRotationMatrix();
  w.translation = Vec3d(rng.Uniform(-5, 5), rng.Uniform(-5, 5), rng.Uniform(-5, 5));
  const double log_scale = rng.Uniform(std::log(0.2), std::log(5.0));
  w.scale = fixed_scale > 0 ? fixed_scale : std::exp(log_scale);
  return w;
}

// ---- Parameters -----------------------------------------------------------------------------
PriorSimParams PriorSimParams::AtLevel(double level) {
  PriorSimParams p;
  for (const auto& e : ParamTable()) p.*(e.field) = e.per_level * level;
  p.depth_far_m = level > 0 ? 30.0 / level : 0.0;  // level 1: 30 m, level 4: 7.5 m; level 0: no clip
  return p;
}

std::vector<std::string> PriorSimParams::Names() {
  std::vector<std::string> n;
  for (const auto& e : ParamTable()) n.push_back(e.name);
  return n;
}

void PriorSimParams::Set(const std::string& name, double value) {
  for (const auto& e : ParamTable())
    if (name == e.name) {
      this->*(e.field) = value;
      return;
    }
  throw ValueError("", fmt::format("unknown prior-simulation parameter '{}'", name),
                   fmt::format("known: {}", fmt::join(Names(), ", ")));
}

void PriorSimParams::Check() const {
  for (const auto& e : ParamTable()) {
    const double v = this->*(e.field);
    if (!std::isfinite(v) || v < 0)
      throw ValueError("", fmt::format("prior-simulation parameter {} = {} must be finite and >= 0", e.name, v), "");
  }
  for (double r : {mask_drop_rate, mask_shift_rate, pose_swap_rate, pose_flip_rate})
    if (r > 1) throw ValueError("", fmt::format("rates (mask_*_rate, pose_*_rate) must be <= 1, got {}", r), "");
}

Json PriorSimParams::ToJson() const {
  Json j = Json::object();
  for (const auto& e : ParamTable()) j[e.name] = this->*(e.field);
  return j;
}

PriorKind ParsePriorKind(const std::string& name) {
  if (name == "cameras") return PriorKind::kCameras;
  if (name == "depth") return PriorKind::kDepth;
  if (name == "masks") return PriorKind::kMasks;
  if (name == "pose_init") return PriorKind::kPoseInit;
  throw UsageError("--kinds", fmt::format("unknown prior kind '{}'", name), "use cameras, depth, masks and/or pose_init");
}
std::string PriorKindName(PriorKind kind) {
  switch (kind) {
    case PriorKind::kCameras: return "cameras";
    case PriorKind::kDepth: return "depth";
    case PriorKind::kMasks: return "masks";
    case PriorKind::kPoseInit: return "pose_init";
  }
  return "?";
}

void PriorSimOptions::Check() const {
  if (dataset.empty()) throw UsageError("DATASET", "the dataset folder is required", "");
  if (out.empty()) throw UsageError("--out", "the priors folder is required", "");
  // Component levels < 0 mean "the --level value".
  for (double l : {level, camera_level, depth_level, mask_level, pose_level})
    if (!std::isfinite(l)) throw UsageError("--level", "levels must be finite", "0 = exact GT in a moved world");
  if (level < 0) throw UsageError("--level", fmt::format("the level must be >= 0, got {}", level), "0 = exact GT in a moved world");
  if (!std::isfinite(world_scale) || world_scale < 0)
    throw UsageError("--world-scale", fmt::format("must be > 0 (or 0 = random in [0.2, 5]), got {}", world_scale), "");
  if (kinds.empty()) throw UsageError("--kinds", "at least one prior kind is needed", "cameras, depth, masks, pose_init");
  EffectiveParams().Check();
}

PriorSimParams PriorSimOptions::EffectiveParams() const {
  const PriorSimParams base = PriorSimParams::AtLevel(level);
  PriorSimParams p = base;
  auto component = [&](double l, auto pick) {
    if (l < 0) return;
    const PriorSimParams at = PriorSimParams::AtLevel(l);
    for (const auto& e : ParamTable())
      if (pick(std::string(e.name))) p.*(e.field) = at.*(e.field);
  };
  component(camera_level, IsCameraParam);
  component(depth_level, IsDepthParam);
  component(mask_level, [](const std::string& n) { return n.rfind("mask_", 0) == 0; });
  component(pose_level, [](const std::string& n) { return n.rfind("pose_", 0) == 0; });
  for (const auto& [name, value] : params) p.Set(name, value);
  return p;
}

// ---- Simulations ----------------------------------------------------------------------------
CameraSequence SimulateCameras(const CameraSequence& gt, const Similarity& world, const PriorSimParams& p,
                               uint64_t seed) {
  Rng rng(seed);
  const Vec3d drift_axis = rng.UnitVector(), drift_dir = rng.UnitVector();
  const double focal = std::exp(p.focal_error * rng.Normal());
  const int n = static_cast<int>(gt.frames.size());
  CameraSequence out;
  for (int t = 0; t < n; ++t) {
    const double ramp = n > 1 ? static_cast<double>(t) / (n - 1) : 0.0;
    Camera c = gt.frames[t];
    const Vec3d dr = p.camera_rotation_deg * kDegToRad * rng.Normal3() + p.drift_rotation_deg * kDegToRad * ramp * drift_axis;
    const Vec3d dt = p.camera_translation_m * rng.Normal3() + p.drift_translation_m * ramp * drift_dir;
    c.world_from_camera.linear() = c.world_from_camera.linear() * SmallRotation(dr);  // perturbation in the camera frame
    c.world_from_camera.translation() += dt;
    c.intrinsics.fx *= focal, c.intrinsics.fy *= focal;
    out.frames.push_back(MoveCamera(world, c));
  }
  return out;
}

cv::Mat SimulateDepth(const cv::Mat& gt_depth, double world_scale, const PriorSimParams& p, uint64_t seed) {
  PAW4D_CHECK(gt_depth.type() == CV_32FC1, "depth must be CV_32FC1");
  Rng rng(seed);
  cv::Mat z;
  gt_depth.convertTo(z, CV_64F);
  // Sky (0, non-finite) and everything beyond the far clip get the far value: the clip when there
  // is one, else the frame's farthest depth (a prior depth has no background).
  double farthest = 0;
  for (int v = 0; v < z.rows; ++v)
    for (int u = 0; u < z.cols; ++u) {
      const double d = z.at<double>(v, u);
      if (std::isfinite(d) && d > 0) farthest = std::max(farthest, d);
    }
  const double far = p.depth_far_m > 0 ? (farthest > 0 ? std::min(p.depth_far_m, farthest) : p.depth_far_m)
                                       : (farthest > 0 ? farthest : 1.0);
  for (int v = 0; v < z.rows; ++v)
    for (int u = 0; u < z.cols; ++u) {
      double& d = z.at<double>(v, u);
      if (!std::isfinite(d) || d <= 0 || d > far) d = far;
    }
  if (p.depth_blur_px > 0) cv::GaussianBlur(z, z, cv::Size(0, 0), p.depth_blur_px, p.depth_blur_px, cv::BORDER_REFLECT);
  const double frame_factor = std::exp(p.depth_frame_scale * rng.Normal());
  cv::Mat out(z.size(), CV_32F);
  for (int v = 0; v < z.rows; ++v)
    for (int u = 0; u < z.cols; ++u) {
      const double noise = p.depth_noise > 0 ? std::exp(p.depth_noise * rng.Normal()) : 1.0;
      out.at<float>(v, u) = static_cast<float>(world_scale * frame_factor * noise * z.at<double>(v, u));
    }
  return out;
}

std::vector<cv::Mat> SimulateMasks(const std::vector<cv::Mat>& gt_masks, const PriorSimParams& p, uint64_t seed,
                                   std::vector<std::string>* events) {
  Rng rng(seed);
  const double seq_offset = p.mask_offset_px * rng.Uniform(-1, 1);
  std::vector<cv::Mat> out(gt_masks.size());
  if (events) events->assign(gt_masks.size(), "ok");
  for (size_t t = 0; t < gt_masks.size(); ++t) {
    const cv::Mat& m = gt_masks[t];
    PAW4D_CHECK(m.type() == CV_8UC1, "masks must be CV_8UC1");
    // Random draws in a fixed order whatever the parameters are zero or not (determinism by seed).
    const double frame_offset = seq_offset + (p.mask_offset_px / 3.0) * rng.Normal();
    const double drop = rng.Uniform(), shift = rng.Uniform(), angle = rng.Uniform(0, 2 * 3.14159265358979323846);
    const uint64_t field_seed = rng.Next();
    if (t > 0 && drop < p.mask_drop_rate) {
      out[t] = out[t - 1].clone();  // the tracker kept the last mask
      if (events) (*events)[t] = "dropped";
      continue;
    }
    cv::Mat mask;
    if (p.mask_offset_px > 0 || p.mask_boundary_px > 0) {
      cv::Mat level = SignedDistance(m) + frame_offset;
      if (p.mask_boundary_px > 0) {
        Rng field_rng(field_seed);
        level += p.mask_boundary_px * SmoothNoiseField(m.cols, m.rows, 4.0, field_rng);
      }
      mask = cv::Mat(m.size(), CV_8U);
      for (int v = 0; v < m.rows; ++v)
        for (int u = 0; u < m.cols; ++u) mask.at<uint8_t>(v, u) = level.at<double>(v, u) > 0 ? 255 : 0;
    } else {
      mask = cv::Mat(m.size(), CV_8U);
      for (int v = 0; v < m.rows; ++v)
        for (int u = 0; u < m.cols; ++u) mask.at<uint8_t>(v, u) = m.at<uint8_t>(v, u) > 127 ? 255 : 0;
    }
    if (shift < p.mask_shift_rate && p.mask_shift_px > 0) {
      const int dx = static_cast<int>(std::lround(p.mask_shift_px * std::cos(angle)));
      const int dy = static_cast<int>(std::lround(p.mask_shift_px * std::sin(angle)));
      mask = ShiftMask(mask, dx, dy);
      if (events) (*events)[t] = "shifted";
    }
    // A simulated mask never vanishes (SAM keeps some region): keep the unshifted one then.
    if (cv::countNonZero(mask) == 0 && cv::countNonZero(m) > 0) {
      mask = m > 127;
      if (events) (*events)[t] = "ok";
    }
    out[t] = mask;
  }
  return out;
}

// ---- The command ------------------------------------------------------------------------------
Json SimulatePriors(const PriorSimOptions& o) {
  o.Check();
  const PriorSimParams p = o.EffectiveParams();
  const fs::path dataset_manifest = o.dataset / formats::layout::kManifestFile;
  RequireFile(dataset_manifest, "dataset manifest (is DATASET a rendered dataset?)");
  const formats::DatasetManifest dm = formats::ReadDatasetManifest(o.dataset);
  std::vector<std::string> names = o.sequences;
  if (names.empty())
    for (const formats::DatasetSequence& s : dm.sequences) names.push_back(s.name);
  else
    for (const auto& n : names)
      if (!dm.Find(n))
        throw ValueError(dataset_manifest.string(), fmt::format("no sequence '{}' in the dataset", n),
                         "pass a name listed in the dataset's manifest.json");
  if (names.empty()) throw ValueError(dataset_manifest.string(), "the dataset has no sequences", "");
  if (fs::exists(o.out) && !o.force)
    throw UsageError("--out", fmt::format("{} exists", o.out.string()), "pass --force to replace it, or pick a new folder");

  Json kinds = Json::array();
  for (PriorKind k : o.kinds) kinds.push_back(PriorKindName(k));
  const Json options{{"kind", "simulated"}, {"dataset", o.dataset.string()}, {"dataset_manifest_sha256", dm.sha256},
                     {"seed", o.seed}, {"level", o.level}, {"camera_level", o.camera_level}, {"depth_level", o.depth_level},
                     {"mask_level", o.mask_level}, {"pose_level", o.pose_level}, {"world_scale", o.world_scale}, {"kinds", kinds}, {"params", p.ToJson()}};
  const fs::path partial = o.out.string() + ".partial";
  fs::remove_all(partial);
  fs::create_directories(partial);
  formats::PriorsManifest manifest;  // written by the one priors manifest writer (formats/priors.h)
  manifest.records["simulated"] = true;
  // The built-in model the pose prior drives (≈ 1.5 s to build: only when it is asked for).
  const bool pose = std::find(o.kinds.begin(), o.kinds.end(), PriorKind::kPoseInit) != o.kinds.end();
  const model::ArticulatedModel model = pose ? model::BuildQuadrupedModel() : model::ArticulatedModel();
  for (const auto& name : names) {
    const SequenceMeta seq = ReadSequenceMeta(o.dataset, name);
    manifest.sequences.push_back(SimulateSequence(o, p, seq, partial, options, &model));
    LogInfo("{}: simulated priors (level {:g}, world scale {:.4g})", name, o.level,
            manifest.sequences.back().records["simulation"]["prior_from_dataset"]["scale"].get<double>());
  }
  const Json json = formats::PriorsManifestJson(manifest, "paw4d-gen", options);
  WriteJson(partial / formats::layout::kManifestFile, json);
  if (fs::exists(o.out)) fs::remove_all(o.out);
  fs::rename(partial, o.out);
  return json;
}

}  // namespace paw4d::gen
