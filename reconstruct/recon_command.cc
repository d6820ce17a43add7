#include "reconstruct/recon_command.h"
#include "reconstruct/reference_stage.h"
#include "reconstruct/shape_stage.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "core/cli.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/progress.h"
#include "core/version.h"

namespace paw4d::recon {
namespace {

constexpr const char* kPredictionVersion = "1.0.0";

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

Vec3d ModelCentre(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, Vec3d* half_extent,
                  Vec3d* root) {
  FrameParams p;
  p.pose = MatX3d::Zero(model.num_joints(), 3);
  p.translation.setZero();
  const model::ModelOutput o = PoseModel(model, betas, 1.0, p);
  const Vec3d lo = o.vertices.colwise().minCoeff().transpose(), hi = o.vertices.colwise().maxCoeff().transpose();
  if (half_extent) *half_extent = 0.5 * (hi - lo);
  if (root) *root = o.joints.row(0).transpose();
  return 0.5 * (lo + hi);
}

// The motion stage. With RSC features baked from the reference frame (the depth path), two
// passes: the first without L_RSC, whose pose of the reference frame then re-bakes the features
// (the shape stage's placement is only as good as one partial depth view; mis-assigned features
// pull the wrong vertices), the second from the first's result with L_RSC on: `refine_iterations`
// epochs, no rigid stage, σ at its final value, learning rates × 0.3, temporal terms on from the
// start; its pose prior target is the first pass's result. Otherwise one pass.
SequenceFitResult FitWithRsc(SequenceFitInput fit, const FitConfig& config, const ReferenceStageResult& ref,
                             int rsc_vertices, int refine_iterations, const std::string& name) {
  auto log_row = [](const std::string& row) { LogInfo("{}", row); };
  auto header = [](const FitConfig& c) {
    std::vector<std::string> names = MakeTerms(c).Names();
    if (c.fit_shape && c.Weight("shape_prior") > 0) names.push_back("shape_prior");
    LogInfo("{}", FormatLogHeader(names));
  };
  if (!fit.rsc || !ref.rsc_baked_on_frame || refine_iterations <= 0 || config.iterations <= 0) {  // 0: write the init
    header(config);
    return FitSequence(fit, config, log_row);
  }
  FitConfig first = config;
  first.weights["rsc"] = 0;
  LogInfo("{}: pass 1 of 2, without RSC (its pose of reference frame {} re-bakes the RSC features)", name, ref.frame);
  header(first);
  const SequenceFitResult r1 = FitSequence(fit, first, log_row);
  if (r1.diverged) return r1;
  fit.rsc = RebakeRscOnFrame(*fit.rsc, fit, ref.frame, r1.params[ref.frame], rsc_vertices);
  fit.init = r1.params;
  fit.betas = r1.betas;
  FitConfig second = config;
  second.iterations = refine_iterations;
  second.rigid_iterations = 0;
  second.sigma_start_px2 = second.sigma_end_px2;
  second.sigma_iterations = 0;
  second.temporal_ramp_iterations = 0;
  second.lr_translation *= 0.3, second.lr_rotation *= 0.3, second.lr_pose *= 0.3, second.lr_betas *= 0.3;
  LogInfo("{}: pass 2 of 2, with RSC ({} baked vertices), {} epochs", name, fit.rsc->vertices.size(), refine_iterations);
  header(second);
  SequenceFitResult r = FitSequence(fit, second, log_row);
  r.initial = r1.initial;
  r.iterations += r1.iterations;
  r.seconds += r1.seconds;
  r.times.lbs_forward += r1.times.lbs_forward, r.times.render_forward += r1.times.render_forward;
  r.times.losses += r1.times.losses, r.times.render_backward += r1.times.render_backward;
  r.times.lbs_backward += r1.times.lbs_backward;
  return r;
}

std::string WeightsSummary(const FitConfig& c) {
  std::string s;
  for (const auto& t : BuiltinTerms())
    if (c.Weight(t.name) > 0) s += fmt::format("{}{}={:g}", s.empty() ? "" : " ", t.name, c.Weight(t.name));
  return s;
}

}  // namespace

// ---- Inputs --------------------------------------------------------------------------------
SequenceInputs LoadSequenceInputs(const fs::path& seq_dir, const fs::path& priors, int fit_size, double edge_eps,
                                  const model::ArticulatedModel& model) {
  SequenceInputs in;
  RequireDirectory(seq_dir, "sequence directory");
  in.name = seq_dir.filename().string();
  if (in.name.empty()) in.name = seq_dir.parent_path().filename().string();
  const fs::path meta_path = seq_dir / "meta.json";
  RequireFile(meta_path, "sequence metadata");
  const Json meta = ReadJson(meta_path);
  const int num_frames = JsonGet<int>(meta, "num_frames", meta_path.string());
  in.width = JsonGet<int>(meta, "width", meta_path.string());
  in.height = JsonGet<int>(meta, "height", meta_path.string());
  in.species = meta.value("species", std::string());
  if (num_frames < 1) throw FormatError(meta_path.string(), "num_frames must be >= 1", "");

  // Which source feeds each input.
  Json priors_seq;
  fs::path prior_dir;
  if (!priors.empty()) {
    const Json pm = ReadManifest(priors / "manifest.json", "paw4d.priors", "1.0.0");
    if (pm.contains("sequences") && pm["sequences"].contains(in.name)) {
      priors_seq = pm["sequences"][in.name].value("priors", Json::object());
      prior_dir = priors / in.name;
      const int pf = pm["sequences"][in.name].value("num_frames", num_frames);
      if (pf != num_frames)
        throw FormatError((priors / "manifest.json").string(),
                          fmt::format("priors of {} have {} frames, the dataset {}", in.name, pf, num_frames),
                          "re-import the priors for this dataset");
    } else {
      LogWarning("priors {}: no entry for sequence {}; using the dataset's inputs", priors.string(), in.name);
    }
  }
  auto has_prior = [&](const char* kind) { return priors_seq.is_object() && priors_seq.contains(kind); };
  if (priors_seq.is_object()) in.prior_dir = prior_dir, in.priors = priors_seq;

  // Cameras.
  fs::path cam_path = seq_dir / "cameras.json";
  in.sources["cameras"] = {{"source", "dataset (ground truth)"}, {"file", cam_path.string()}};
  if (has_prior("cameras")) {
    cam_path = prior_dir / priors_seq["cameras"].value("file", std::string("cameras.json"));
    in.uses_gt_cameras = false;
    in.sources["cameras"] = {{"source", priors_seq["cameras"].value("source", std::string("prior"))},
                             {"file", cam_path.string()},
                             {"scale", priors_seq["cameras"].value("scale", std::string("unknown"))},
                             {"world_frame", priors_seq["cameras"].value("world_frame", std::string("unknown"))}};
    if (priors_seq["cameras"].value("scale", std::string()) != "metric")
      LogWarning("{}: prior cameras have scale '{}': metric results need a similarity alignment", in.name,
                 priors_seq["cameras"].value("scale", std::string("unknown")));
  }
  const CameraSequence cams = ReadCameras(cam_path);
  if (static_cast<int>(cams.frames.size()) != num_frames)
    throw FormatError(cam_path.string(), fmt::format("{} cameras for {} frames", cams.frames.size(), num_frames),
                      "cameras and frames must agree in count");
  for (size_t i = 0; i < cams.frames.size(); ++i) {
    const Intrinsics& k = cams.frames[i].intrinsics;
    if (k.width != in.width || k.height != in.height)
      throw FormatError(cam_path.string(),
                        fmt::format("camera {} is {}x{} but the frames are {}x{}", i, k.width, k.height, in.width,
                                    in.height),
                        "cameras and frames must agree in image size");
  }
  in.cameras = cams.frames;

  // Frames.
  in.rgb_files = FrameFiles(seq_dir / "rgb", ".png", num_frames, "rgb");
  const fs::path mask_dir = has_prior("masks") ? prior_dir / priors_seq["masks"].value("directory", std::string("masks"))
                                               : seq_dir / "mask";
  in.sources["masks"] = {{"source", has_prior("masks") ? priors_seq["masks"].value("source", std::string("prior"))
                                                       : std::string("dataset (ground truth)")},
                         {"directory", mask_dir.string()}};
  const auto mask_files = FrameFiles(mask_dir, ".png", num_frames, "mask");
  fs::path depth_dir;
  if (has_prior("depth")) {
    depth_dir = prior_dir / priors_seq["depth"].value("directory", std::string("depth"));
    in.sources["depth"] = {{"source", priors_seq["depth"].value("source", std::string("prior"))},
                           {"directory", depth_dir.string()},
                           {"depth_scale", priors_seq["depth"].value("depth_scale", std::string("unknown"))}};
  } else if (fs::is_directory(seq_dir / "depth")) {
    depth_dir = seq_dir / "depth";
    in.sources["depth"] = {{"source", "dataset (ground truth)"}, {"directory", depth_dir.string()}};
  } else {
    in.sources["depth"] = {{"source", "none"}};
  }
  std::vector<fs::path> depth_files;
  if (!depth_dir.empty()) depth_files = FrameFiles(depth_dir, ".exr", num_frames, "depth");

  const double s = static_cast<double>(fit_size) / std::max(in.width, in.height);
  const int fw = s < 1 ? std::max(8, static_cast<int>(std::lround(in.width * s))) : in.width;
  const int fh = s < 1 ? std::max(8, static_cast<int>(std::lround(in.height * s))) : in.height;
  in.frames.resize(num_frames);
  for (int i = 0; i < num_frames; ++i) {
    FrameObservation& o = in.frames[i];
    o.camera = in.cameras[i];
    o.camera.intrinsics = in.cameras[i].intrinsics.Resized(fw, fh);
    const cv::Mat mask = ReadMask(mask_files[i]);
    o.mask = ResizeMask(mask, fw, fh);
    if (!depth_files.empty()) o.depth = ResizeDepth(ReadExr(depth_files[i]), fw, fh);
    PrepareObservation(&o, edge_eps, mask_files[i].string());
  }

  // Pose initialisation from the priors (camera frame → world).
  if (has_prior("pose_init")) {
    const fs::path npz = prior_dir / priors_seq["pose_init"].value("file", std::string("pose_init.npz"));
    const NpzArchive a = ReadNpz(npz);
    auto get = [&](const char* key) -> const NpyArray& {
      auto it = a.find(key);
      if (it == a.end()) throw FormatError(npz.string(), fmt::format("missing array '{}'", key), "re-import the pose prior");
      return it->second;
    };
    const NpyArray& pose = get("pose");
    const NpyArray& transl = get("transl");
    const int nj = model.num_joints();
    if (pose.ndim() != 3 || pose.shape[0] != num_frames || pose.shape[2] != 3 || transl.size() != 3 * num_frames) {
      throw FormatError(npz.string(), "pose must be (T, J, 3) and transl (T, 3) with T = the number of frames", "");
    }
    if (pose.shape[1] != nj) {
      LogWarning("{}: pose prior has {} joints, the model {}: ignored (placing the rest pose instead)", in.name,
                 pose.shape[1], nj);
    } else {
      const auto pv = pose.ToDoubles(), tv = transl.ToDoubles();
      Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());
      if (a.count("betas")) {
        const auto bv = a.at("betas").ToDoubles();
        if (static_cast<int>(bv.size()) == model.num_betas())
          for (size_t b = 0; b < bv.size(); ++b) betas[b] = bv[b];
        else
          LogWarning("{}: pose prior has {} betas, the model {}: its shape is not used", in.name, bv.size(),
                     model.num_betas());
      }
      in.pose_init_betas = betas;
      // vertices_cam = Forward(pose) + transl; world = R_wc vertices_cam + t_wc. Forward rotates
      // about the rest root J0, so world pose row 0 = log(R_wc R0), translation
      // = R_wc (J0 + transl) + t_wc − J0.
      Vec3d root;
      ModelCentre(model, betas, nullptr, &root);
      in.pose_init.resize(num_frames);
      for (int t = 0; t < num_frames; ++t) {
        FrameParams& p = in.pose_init[t];
        p.pose.resize(nj, 3);
        for (int k = 0; k < nj; ++k)
          for (int c = 0; c < 3; ++c) p.pose(k, c) = pv[(static_cast<size_t>(t) * nj + k) * 3 + c];
        const Isometry3d& wc = in.cameras[t].world_from_camera;
        const Vec3d tc(tv[3 * t], tv[3 * t + 1], tv[3 * t + 2]);
        p.pose.row(0) = model::MatrixToAxisAngle(wc.linear() * model::AxisAngleToMatrix(p.pose.row(0).transpose())).transpose();
        p.translation = wc.linear() * (root + tc) + wc.translation() - root;
      }
      in.has_pose_init = true;
      in.sources["pose_init"] = {{"source", priors_seq["pose_init"].value("source", std::string("prior"))},
                                 {"file", npz.string()}};
    }
  }
  if (!in.has_pose_init) in.sources["pose_init"] = {{"source", "rest pose placed by mask and depth"}};
  return in;
}

// ---- Initialisation ------------------------------------------------------------------------
std::vector<FrameParams> InitialiseFromMasks(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                             const std::vector<FrameObservation>& frames, int num_yaws) {
  const int t_count = static_cast<int>(frames.size());
  num_yaws = std::max(1, num_yaws);
  Vec3d half, root;
  const Vec3d centre = ModelCentre(model, betas, &half, &root);
  std::vector<std::vector<double>> score(t_count, std::vector<double>(num_yaws, 0.0));
  std::vector<std::vector<FrameParams>> cand(t_count, std::vector<FrameParams>(num_yaws));
  SoftRasterOptions ro;
  for (int t = 0; t < t_count; ++t) {
    const FrameObservation& o = frames[t];
    const Intrinsics& k = o.camera.intrinsics;
    double su = 0, sv = 0, sw = 0;
    std::vector<double> zs;
    for (int v = 0; v < k.height; ++v)
      for (int u = 0; u < k.width; ++u) {
        const size_t q = static_cast<size_t>(v) * k.width + u;
        if (!o.mask_binary[q]) continue;
        su += u, sv += v, sw += 1;
        if (!o.depth.empty() && o.depth[q] > 0) zs.push_back(o.depth[q]);
      }
    const Vec2d uv(su / sw, sv / sw);
    double z;
    if (!zs.empty()) {
      std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
      z = zs[zs.size() / 2] + 0.5 * half.y();  // surface → body centre
    } else {
      // No depth: distance at which the model's length matches the mask's extent.
      const double extent_px = std::sqrt(sw);
      z = k.fx * 2.0 * std::sqrt(half.x() * half.z()) / std::max(1.0, extent_px);
    }
    const Vec3d target = o.camera.Unproject(uv, z);
    SoftRenderer renderer(k, model.faces, ro);
    RenderBuffers buf;
    const Isometry3d cw = o.camera.camera_from_world();
    for (int y = 0; y < num_yaws; ++y) {
      FrameParams p;
      p.pose = MatX3d::Zero(model.num_joints(), 3);
      const double yaw = 2 * M_PI * y / num_yaws;
      p.pose(0, 2) = yaw;
      const Mat3d r = model::AxisAngleToMatrix(Vec3d(0, 0, yaw));
      p.translation = target - root - r * (centre - root);
      const model::ModelOutput body = PoseModel(model, betas, 1.0, p);
      const MatX3d vc = (body.vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
      renderer.Render(vc, &buf);
      score[t][y] = MaskIoU(buf.coverage, o.mask_binary);
      cand[t][y] = p;
    }
  }
  // Viterbi: maximise Σ IoU − λ·|Δheading|/π.
  const double lambda = 0.3;
  std::vector<std::vector<double>> best(t_count, std::vector<double>(num_yaws));
  std::vector<std::vector<int>> from(t_count, std::vector<int>(num_yaws, 0));
  best[0] = score[0];
  for (int t = 1; t < t_count; ++t)
    for (int y = 0; y < num_yaws; ++y) {
      double b = -std::numeric_limits<double>::infinity();
      for (int x = 0; x < num_yaws; ++x) {
        const int d = std::min(std::abs(x - y), num_yaws - std::abs(x - y));
        const double v = best[t - 1][x] - lambda * 2.0 * d / num_yaws;
        if (v > b) b = v, from[t][y] = x;
      }
      best[t][y] = b + score[t][y];
    }
  std::vector<FrameParams> out(t_count);
  int y = static_cast<int>(std::max_element(best.back().begin(), best.back().end()) - best.back().begin());
  for (int t = t_count - 1; t >= 0; --t) {
    out[t] = cand[t][y];
    y = from[t][y];
  }
  // Unwrap the headings so that consecutive yaws differ by less than π.
  for (int t = 1; t < t_count; ++t) {
    double& a = out[t].pose(0, 2);
    const double prev = out[t - 1].pose(0, 2);
    while (a - prev > M_PI) a -= 2 * M_PI;
    while (a - prev < -M_PI) a += 2 * M_PI;
  }
  return out;
}

// ---- Configuration ---------------------------------------------------------------------------
FitConfig EffectiveConfig(const RunOptions& o) {
  FitConfig c = FitConfig::Default();
  if (!o.config.empty()) c.MergeJson(ReadJson(o.config), o.config.string());
  auto known = [](const std::string& name) {
    return std::any_of(BuiltinTerms().begin(), BuiltinTerms().end(), [&](const TermInfo& t) { return t.name == name; });
  };
  for (const auto& w : o.weights) {
    const auto eq = w.find('=');
    if (eq == std::string::npos) throw UsageError("", fmt::format("--weight '{}' is not TERM=VALUE", w), "e.g. --weight dice=2");
    const std::string name = w.substr(0, eq);
    if (!known(name)) throw UsageError("", fmt::format("--weight: unknown term '{}'", name), "see paw4d-recon run --help");
    double value;
    try {
      value = std::stod(w.substr(eq + 1));
    } catch (...) {
      throw UsageError("", fmt::format("--weight '{}': the value is not a number", w), "");
    }
    if (!(value >= 0) || !std::isfinite(value)) throw UsageError("", fmt::format("--weight '{}' must be >= 0", w), "");
    c.weights[name] = value;
  }
  for (const auto& d : o.disable) {
    if (!known(d)) throw UsageError("", fmt::format("--disable: unknown term '{}'", d), "see paw4d-recon run --help");
    c.weights[d] = 0;
  }
  if (o.no_depth) c.weights["surface_depth"] = c.weights["root_depth"] = 0;
  if (o.no_rsc) c.weights["rsc"] = 0;
  if (o.no_temporal) c.weights["temporal_translation"] = c.weights["temporal_rotation"] = c.weights["temporal_joints"] = 0;
  if (o.iterations >= 0) c.iterations = o.iterations;
  if (o.fit_shape) c.fit_shape = true;
  return c;
}

// ---- Output ----------------------------------------------------------------------------------
namespace {

// Vertex colours: each vertex visible in a frame (its projection lands on a pixel whose rendered
// depth matches) takes that pixel's colour; averaged over frames; unseen vertices the mean.
MatX3d BakeColours(const model::ArticulatedModel& model, const SequenceInputs& in,
                   const std::vector<model::ModelOutput>& bodies) {
  const int nv = model.num_vertices();
  MatX3d sum = MatX3d::Zero(nv, 3);
  std::vector<int> count(nv, 0);
  const int step = std::max<int>(1, static_cast<int>(bodies.size()) / 16);  // at most ~16 frames
  for (size_t t = 0; t < bodies.size(); t += step) {
    const cv::Mat rgb = ReadImage(in.rgb_files[t]);
    if (rgb.cols != in.width || rgb.rows != in.height)
      throw FormatError(in.rgb_files[t].string(),
                        fmt::format("frame is {}x{}, expected {}x{}", rgb.cols, rgb.rows, in.width, in.height),
                        "frames and cameras must agree in size");
    const FrameObservation& o = in.frames[t];
    SoftRenderer r(o.camera.intrinsics, model.faces);
    RenderBuffers b;
    const Isometry3d cw = o.camera.camera_from_world();
    const MatX3d vc = (bodies[t].vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
    r.Render(vc, &b);
    const Intrinsics& kf = o.camera.intrinsics;
    const Intrinsics& k = in.cameras[t].intrinsics;
    for (int i = 0; i < nv; ++i) {
      const double z = vc(i, 2);
      if (z <= 0) continue;
      const int uf = static_cast<int>(std::lround(kf.fx * vc(i, 0) / z + kf.cx));
      const int vf = static_cast<int>(std::lround(kf.fy * vc(i, 1) / z + kf.cy));
      if (uf < 0 || vf < 0 || uf >= kf.width || vf >= kf.height) continue;
      const double zr = b.depth[static_cast<size_t>(vf) * kf.width + uf];
      if (zr <= 0 || z > zr + 0.02 * zr) continue;  // hidden
      const int u = static_cast<int>(std::lround(k.fx * vc(i, 0) / z + k.cx));
      const int v = static_cast<int>(std::lround(k.fy * vc(i, 1) / z + k.cy));
      if (u < 0 || v < 0 || u >= k.width || v >= k.height) continue;
      Vec3d c;
      if (rgb.channels() == 1) {
        const double g = rgb.depth() == CV_16U ? rgb.at<uint16_t>(v, u) / 65535.0 : rgb.at<uint8_t>(v, u) / 255.0;
        c = Vec3d(g, g, g);
      } else if (rgb.depth() == CV_16U) {
        const uint16_t* p = rgb.ptr<uint16_t>(v) + u * rgb.channels();
        c = Vec3d(p[2], p[1], p[0]) / 65535.0;
      } else {
        const uint8_t* p = rgb.ptr<uint8_t>(v) + u * rgb.channels();
        c = Vec3d(p[2], p[1], p[0]) / 255.0;  // BGR on disk → RGB
      }
      sum.row(i) += c.transpose();
      ++count[i];
    }
  }
  Vec3d mean = Vec3d::Zero();
  int seen = 0;
  for (int i = 0; i < nv; ++i)
    if (count[i]) mean += sum.row(i).transpose() / count[i], ++seen;
  mean = seen ? Vec3d(mean / seen) : Vec3d(0.5, 0.5, 0.5);
  MatX3d colours(nv, 3);
  for (int i = 0; i < nv; ++i) colours.row(i) = count[i] ? Vec3d(sum.row(i).transpose() / count[i]).transpose() : mean.transpose();
  return colours;
}

Json LogToJson(const SequenceFitResult& r) {
  Json rows = Json::array();
  for (const auto& row : r.log) {
    Json terms = Json::object();
    for (size_t k = 0; k < row.terms.size() && k < r.term_names.size(); ++k) terms[r.term_names[k]] = row.terms[k];
    rows.push_back({{"iteration", row.iteration}, {"total", row.total}, {"terms", terms}, {"mean_iou", row.mean_iou},
                    {"sigma_px2", row.sigma_px2}, {"seconds", row.seconds}});
  }
  return rows;
}

}  // namespace

int RunRecon(const RunOptions& o) {
  if (o.seq.empty() == o.all.empty()) throw UsageError("", "give exactly one of --seq DATASET/SEQ or --all DATASET", "");
  if (o.out.empty()) throw UsageError("", "--out PRED is required", "");
  if (o.split != "all" && o.split != "eval" && o.split != "ablation")
    throw UsageError("", fmt::format("--split must be eval, ablation or all, not '{}'", o.split), "");
  if (o.fit_size < 16) throw UsageError("", "--fit-size must be >= 16 pixels", "");
  const FitConfig config = EffectiveConfig(o);
  const model::ArticulatedModel model = o.model.empty() ? model::BuildQuadrupedModel() : model::LoadModel(o.model);

  std::vector<fs::path> seq_dirs;
  if (!o.seq.empty()) {
    seq_dirs.push_back(o.seq.lexically_normal().has_filename() ? o.seq : o.seq.parent_path());
  } else {
    const Json dm = ReadManifest(o.all / "manifest.json", "paw4d.dataset", "1.0.0");
    for (const auto& s : dm.value("sequences", Json::array())) {
      const std::string split = s.value("split", std::string("eval"));
      if (o.split == "all" || split == o.split) seq_dirs.push_back(ResolveInside(o.all, s.at("name").get<std::string>()));
    }
    if (seq_dirs.empty())
      throw ValueError((o.all / "manifest.json").string(), fmt::format("no sequence in split '{}'", o.split), "");
  }

  fs::create_directories(o.out);
  Json manifest_path_json;
  Json seq_records = Json::object();
  const fs::path manifest_path = o.out / "manifest.json";
  Json prior_sequences = Json::array();
  if (fs::exists(manifest_path)) {
    const Json old = ReadManifest(manifest_path, "paw4d.prediction", kPredictionVersion);
    prior_sequences = old.value("sequences", Json::array());
    if (old.contains("options") && old["options"].contains("inputs")) seq_records = old["options"]["inputs"];
  }
  bool uses_gt_cameras = true;
  int failed = 0;
  Json failures = Json::object();
  Progress progress("recon", seq_dirs.size(), "seq");
  for (const fs::path& seq_dir : seq_dirs) {
    const std::string name = seq_dir.filename().string();
    const fs::path final_dir = o.out / name;
    const Json config_json = config.ToJson();
    const std::string config_hash =
        Sha256Bytes(config_json.dump() + o.priors.string() + o.preset + o.model.string() + std::to_string(o.fit_size) +
                    fmt::format("|shape={}|noref={}|reff={}|rscref={}", o.shape.string(), o.no_reference_shape, o.reference_frame,
                                o.rsc_refine_iterations));
    if (!o.force && fs::exists(final_dir / "fit_log.json")) {
      const Json old = ReadJson(final_dir / "fit_log.json");
      if (old.value("config_sha256", std::string()) == config_hash) {
        LogInfo("{}: already reconstructed with the same configuration, skipped (--force redoes it)", name);
        progress.Advance();
        continue;
      }
    }
    SequenceInputs in = LoadSequenceInputs(seq_dir, o.priors, o.fit_size, config.edge_eps, model);
    uses_gt_cameras = uses_gt_cameras && in.uses_gt_cameras;
    // Shape.
    Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());
    std::string shape_source = "model mean";
    if (o.preset == "auto") {
      if (model.presets.count(in.species)) betas = model.presets.at(in.species), shape_source = "preset " + in.species;
      else if (in.has_pose_init && in.pose_init_betas.size() == betas.size()) betas = in.pose_init_betas, shape_source = "pose prior betas";
    } else if (o.preset != "mean") {
      betas = model.Preset(o.preset);
      shape_source = "preset " + o.preset;
    }
    // Reference stage: instance shape (betas + offsets + scale) and the L_RSC inputs.
    MatX3d offsets;
    double scale = 1.0;
    ReferenceStageOptions ref_options;
    ref_options.use_shape = !o.no_reference_shape && o.shape.empty();
    ref_options.use_rsc = config.Weight("rsc") > 0;
    ref_options.frame = o.reference_frame;
    const ReferenceStageResult ref = RunReferenceStage(model, betas, in, ref_options);
    if (ref.has_shape) {
      betas = ref.betas, offsets = ref.offsets, scale = ref.scale;
      shape_source = fmt::format("shape stage on reference frame {}", ref.frame);
    }
    if (!o.shape.empty()) {  // a shape fitted beforehand by `paw4d-recon shape`
      const ShapeFile file = ReadShapeFile(o.shape, model);
      betas = file.betas, offsets = file.offsets, scale = file.scale;
      shape_source = "shape stage " + o.shape.string();
    }
    FitConfig seq_config = config;
    if (!ref.rsc) seq_config.weights["rsc"] = 0;
    in.sources["shape"] = {{"source", shape_source}, {"fit_shape", config.fit_shape}, {"offsets", offsets.rows() > 0},
                           {"scale", scale}};
    in.sources["rsc"] = ref.rsc ? Json{{"source", "built-in descriptor"}, {"vertices", ref.rsc->vertices.size()}}
                                : Json{{"source", "off"}};
    SequenceFitInput fit;
    fit.model = &model;
    fit.betas = betas;
    fit.scale = scale;
    fit.offsets = offsets;
    fit.rsc = ref.rsc;
    fit.frames = in.frames;
    fit.init = in.has_pose_init ? in.pose_init : InitialiseFromMasks(model, betas, in.frames, o.init_yaws);
    LogInfo("{}: {} frames at {}x{} (fit {}x{}), shape: {}, terms: {}", name, in.frames.size(), in.width, in.height,
            in.frames[0].camera.intrinsics.width, in.frames[0].camera.intrinsics.height, shape_source,
            WeightsSummary(seq_config));
    const SequenceFitResult r = FitWithRsc(fit, seq_config, ref, ref_options.rsc_vertices, o.rsc_refine_iterations, name);
    LogInfo("{}: {} iterations, IoU {:.4f} -> {:.4f}, loss {:.5g} -> {:.5g}, {}, {:.1f} s", name, r.iterations,
            r.initial.mean_iou, r.final.mean_iou, r.initial.total, r.final.total, r.stop_reason, r.seconds);
    if (r.diverged) {
      LogError("{}: the optimisation diverged ({}); the sequence is NOT written", name, r.stop_reason);
      failures[name] = r.stop_reason;
      ++failed;
      if (fs::exists(final_dir)) fs::remove_all(final_dir);
      progress.Advance();
      continue;
    }
    // Write into a partial folder, then rename.
    const fs::path partial = o.out / (name + ".partial");
    fs::remove_all(partial);
    fs::create_directories(partial / "mesh");
    std::vector<model::ModelOutput> bodies(r.params.size());
    for (size_t t = 0; t < r.params.size(); ++t) bodies[t] = PoseModel(model, r.betas, scale, r.params[t], offsets);
    const MatX3d colours = BakeColours(model, in, bodies);
    const int t_count = static_cast<int>(bodies.size()), nj = model.num_joints();
    std::vector<double> pose, transl, traj, joints, gorient;
    for (int t = 0; t < t_count; ++t) {
      Mesh mesh;
      mesh.vertices = bodies[t].vertices;
      mesh.faces = model.faces;
      mesh.colors = colours;
      WritePly(partial / "mesh" / FrameFileName(t, ".ply"), mesh);
      for (int k = 0; k < nj; ++k)
        for (int c = 0; c < 3; ++c) pose.push_back(r.params[t].pose(k, c)), joints.push_back(bodies[t].joints(k, c));
      for (int c = 0; c < 3; ++c) {
        transl.push_back(r.params[t].translation[c]);
        traj.push_back(bodies[t].joints(0, c));
        gorient.push_back(r.params[t].pose(0, c));
      }
    }
    NpzArchive params;
    params["betas"] = NpyArray::FromDoubles(std::vector<double>(r.betas.data(), r.betas.data() + r.betas.size()),
                                            {r.betas.size()});
    params["pose"] = NpyArray::FromDoubles(pose, {t_count, nj, 3});
    params["global_orient"] = NpyArray::FromDoubles(gorient, {t_count, 3});
    params["transl"] = NpyArray::FromDoubles(transl, {t_count, 3});
    params["scale"] = NpyArray::FromDoubles({scale}, {1});
    if (offsets.rows() > 0)
      params["offsets"] = NpyArray::FromDoubles(std::vector<double>(offsets.data(), offsets.data() + offsets.size()),
                                                {offsets.rows(), 3});
    WriteNpz(partial / "params.npz", params);
    WriteNpy(partial / "trajectory.npy", NpyArray::FromDoubles(traj, {t_count, 3}));
    WriteNpy(partial / "joints.npy", NpyArray::FromDoubles(joints, {t_count, nj, 3}));
    Json log{{"sequence", name},
             {"config_sha256", config_hash},
             {"iterations", r.iterations},
             {"stop_reason", r.stop_reason},
             {"seconds", r.seconds},
             {"initial", {{"total", r.initial.total}, {"mean_iou", r.initial.mean_iou}}},
             {"final", {{"total", r.final.total}, {"mean_iou", r.final.mean_iou}}},
             {"stage_seconds",
              {{"lbs_forward", r.times.lbs_forward}, {"render_forward", r.times.render_forward},
               {"losses", r.times.losses}, {"render_backward", r.times.render_backward},
               {"lbs_backward", r.times.lbs_backward}}},
             {"inputs", in.sources},
             {"reference_stage", ref.report},
             {"passes", fit.rsc && ref.rsc_baked_on_frame && o.rsc_refine_iterations > 0 ? 2 : 1},
             {"log", LogToJson(r)}};
    WriteJson(partial / "fit_log.json", log);
    if (fs::exists(final_dir)) fs::remove_all(final_dir);
    fs::rename(partial, final_dir);
    seq_records[name] = in.sources;
    if (std::find(prior_sequences.begin(), prior_sequences.end(), name) == prior_sequences.end())
      prior_sequences.push_back(name);
    progress.Advance();
  }
  progress.Finish();

  Json options{{"config", config.ToJson()},
               {"fit_size", o.fit_size},
               {"model", o.model.empty() ? std::string("built-in quadruped") : o.model.string()},
               {"model_source", model.source},
               {"preset", o.preset},
               {"priors", o.priors.string()},
               {"inputs", seq_records}};
  Json manifest = MakeManifest("paw4d.prediction", kPredictionVersion, "paw4d-recon", options);
  manifest["method"] = o.method_name;
  manifest["method_version"] = VersionText("paw4d-recon").substr(0, VersionText("paw4d-recon").find('\n'));
  manifest["mesh_frame"] = "world";
  manifest["uses_gt_cameras"] = uses_gt_cameras;
  manifest["appearance"] = "vertex_colors";
  manifest["scale_free"] = false;
  if (model.num_joints() == 35) manifest["joint_layout"] = "smal35";
  manifest["joint_names"] = model.joint_names;
  manifest["trajectory_point"] = "root_joint";
  manifest["sequences"] = prior_sequences;
  if (!failures.empty()) manifest["failed_sequences"] = failures;
  WriteJson(manifest_path, manifest);
  if (failed) LogError("{} of {} sequences diverged and were not written", failed, seq_dirs.size());
  return failed;
}

void AddRunCommand(CLI::App& app) {
  auto opts = std::make_shared<RunOptions>();
  CLI::App* run = app.add_subcommand("run", "Fit the articulated model to sequences (ORMA motion stage) and write a prediction directory.");
  run->add_option("--seq", opts->seq, "one sequence folder DATASET/SEQ (exclusive with --all)");
  run->add_option("--all", opts->all, "a dataset folder: fit every sequence of --split (exclusive with --seq)");
  run->add_option("--split", opts->split, "with --all: eval | ablation | all")->default_val("all")->check(CLI::IsMember({"eval", "ablation", "all"}));
  run->add_option("--priors", opts->priors, "priors directory (docs/formats/priors.md); default: the dataset's GT masks, cameras and depth");
  run->add_option("--out", opts->out, "prediction directory to write (docs/formats/prediction.md)")->required();
  run->add_option("--config", opts->config, "JSON fit configuration (docs/reconstruction.md); flags below override it");
  run->add_option("--model", opts->model, "articulated model .npz (docs/formats/model.md); default: the built-in quadruped");
  run->add_option("--preset", opts->preset, "shape: a preset name of the model, 'auto' (species of meta.json) or 'mean'")->default_val("auto");
  run->add_option("--method-name", opts->method_name, "method name written to the prediction manifest")->default_val("ORMA");
  run->add_option("--fit-size", opts->fit_size, "longest image side used for fitting, pixels (>= 16)")->default_val(256);
  run->add_option("--iterations", opts->iterations, "maximum epochs (0 = write the initialisation; -1 = config value, default 300)")->default_val(-1);
  run->add_option("--weight", opts->weights, "TERM=VALUE: set a loss weight (repeatable); terms: dice boundary_ratio boundary surface_depth root_depth rsc pose_prior temporal_translation temporal_rotation temporal_joints shape_prior");
  run->add_option("--disable", opts->disable, "TERM: switch a loss term off (repeatable)");
  run->add_flag("--no-depth", opts->no_depth, "switch off surface_depth and root_depth (ablation)");
  run->add_flag("--no-temporal", opts->no_temporal, "switch off the three temporal terms (ablation)");
  run->add_flag("--fit-shape", opts->fit_shape, "also fit shape coefficients shared by all frames");
  run->add_flag("--force", opts->force, "redo sequences already reconstructed with the same configuration");
  run->add_option("--shape", opts->shape, "shape.npz (or its folder) from `paw4d-recon shape`: its betas, per-vertex offsets and scale replace the reference stage's shape");
  run->add_flag("--no-reference-shape", opts->no_reference_shape, "ablation: keep the preset shape (--preset) instead of the reference stage's instance shape (betas + offsets + scale); RSC still bakes on the model the shape stage placed");
  run->add_flag("--no-rsc", opts->no_rsc, "ablation: switch off the robust semantic correspondence term (same as --disable rsc)");
  run->add_option("--rsc-refine-iterations", opts->rsc_refine_iterations, "with RSC features baked from the reference frame: epochs of the second pass after re-baking at the first pass's pose (0 = one pass with the shape stage's placement)")->default_val(100)->check(CLI::NonNegativeNumber);
  run->add_option("--reference-frame", opts->reference_frame, "reference frame of the shape stage and of RSC feature baking (0-based); -1 = the first frame with the mask away from the border and a large area")->default_val(-1);
  run->add_option("--init-yaws", opts->init_yaws, "heading candidates of the mask/depth initialisation (>= 1)")->default_val(8);
  run->callback([opts]() {
    const int failed = RunRecon(*opts);
    if (failed) throw ValueError("", fmt::format("{} sequence(s) diverged and were not written", failed),
                                 "see the log above; try a smaller learning rate or check the inputs");
  });
}

}  // namespace paw4d::recon
