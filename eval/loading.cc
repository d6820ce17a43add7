#include "eval/loading.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/raster.h"
#include "core/version.h"
#include "eval/chamfer.h"
#include "eval/image_metrics.h"

namespace paw4d::eval {

namespace {

// SMAL 35-joint layout (docs/formats/dataset.md): the four feet (left/right front, left/right
// hind), the joints paw sliding is measured on.
constexpr int kSmalPaws[] = {10, 14, 20, 24};

Vec3d SurfaceCentroid(const MatX3d& v, const MatX3i& f) {
  Vec3d sum = Vec3d::Zero();
  double area = 0;
  for (Eigen::Index i = 0; i < f.rows(); ++i) {
    const Vec3d a = v.row(f(i, 0)), b = v.row(f(i, 1)), c = v.row(f(i, 2));
    const double w = 0.5 * (b - a).cross(c - a).norm();
    sum += w * (a + b + c) / 3.0;
    area += w;
  }
  return area > 0 ? Vec3d(sum / area) : Vec3d(v.colwise().mean().transpose());
}

// Frame t of (T, J, 3) joints whose float64 values are `all`.
MatX3d JointsAt(const NpyArray& joints, const std::vector<double>& all, int t) {
  const int64_t j = joints.shape[1];
  MatX3d out(j, 3);
  for (int64_t k = 0; k < j; ++k)
    for (int c = 0; c < 3; ++c) out(k, c) = all[(static_cast<int64_t>(t) * j + k) * 3 + c];
  return out;
}

MatX3d Transform(const Isometry3d& t, const MatX3d& v) {
  MatX3d out(v.rows(), 3);
  for (Eigen::Index i = 0; i < v.rows(); ++i) out.row(i) = (t * Vec3d(v.row(i).transpose())).transpose();
  return out;
}

Mesh ReadPredictionMesh(const fs::path& path) {
  Mesh pred = ReadMesh(path);
  if (pred.num_faces() == 0) throw FormatError(path.string(), "mesh has no faces", "export a triangle mesh");
  if (!pred.vertices.allFinite())
    throw ValueError(path.string(), "mesh has non-finite (NaN or infinite) vertices", "fix the exporter");
  return pred;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

DatasetChoice ResolveDataset(const fs::path& gt_dir, const PredictionManifest& pm) {
  const fs::path manifest = pm.root / "manifest.json";
  DatasetChoice choice;
  std::error_code ec;
  if (!gt_dir.empty()) {
    choice = {gt_dir, "--gt", false, ""};
  } else if (!pm.dataset_path.empty() && fs::is_directory(pm.dataset_path, ec)) {
    choice = {pm.dataset_path, "prediction manifest", false, ""};
  } else if (const char* env = std::getenv("PAW4D_DATASET"); env && *env) {
    choice = {fs::path(env), "PAW4D_DATASET", false, ""};
  } else if (!pm.dataset_path.empty()) {
    throw UsageError(manifest.string(),
                     fmt::format("the prediction was made for dataset {}, which does not exist here", pm.dataset_path.string()),
                     "pass --gt DATASET or set PAW4D_DATASET to the dataset's folder");
  } else {
    throw UsageError(manifest.string(), "no dataset: --gt is absent and the manifest records no \"dataset\"",
                     "pass --gt DATASET or set PAW4D_DATASET (paw4d-eval --pred DIR --gt DATASET)");
  }
  if (pm.dataset_sha256.empty()) return choice;
  const fs::path dataset_manifest = choice.path / "manifest.json";
  if (!fs::is_regular_file(dataset_manifest, ec)) return choice;  // ReadDatasetManifest says what is wrong
  const std::string sha = Sha256File(dataset_manifest);
  if (sha == pm.dataset_sha256) {
    choice.hash_checked = true;
    return choice;
  }
  const std::string problem =
      fmt::format("dataset manifest SHA-256 {}… differs from the {}… the prediction was made for ({})", sha.substr(0, 12),
                  pm.dataset_sha256.substr(0, 12), pm.dataset_path.string());
  if (choice.source != "--gt")
    throw ValueError(dataset_manifest.string(), problem,
                     "score against the dataset the prediction was made for (--gt), or re-run the method on this one");
  choice.note = problem + "; scored against --gt as asked";
  LogWarning("{}: {}", dataset_manifest.string(), choice.note);
  return choice;
}

bool TopologyCache::Watertight(const Mesh& mesh) {
  if (ready_.load(std::memory_order_acquire) && Same(mesh)) return watertight_;
  const bool watertight = ValidateMesh(mesh).watertight();
  std::lock_guard<std::mutex> lock(mutex_);
  if (!ready_.load(std::memory_order_relaxed)) {
    faces_ = mesh.faces;
    num_vertices_ = mesh.vertices.rows();
    watertight_ = watertight;
    ready_.store(true, std::memory_order_release);
  }
  return watertight;
}

bool TopologyCache::Same(const Mesh& mesh) const {
  return mesh.vertices.rows() == num_vertices_ && mesh.faces.rows() == faces_.rows() &&
         std::equal(faces_.data(), faces_.data() + faces_.size(), mesh.faces.data());
}

Camera SequenceContext::EvalCamera(int t) const {
  return formats::EvaluationCamera(gt_cameras.frames[t], pred->mesh_frame, pred_cameras ? &pred_cameras->frames[t] : nullptr);
}

Isometry3d SequenceContext::PredWorldFromMesh(int t) const {
  if (pred->mesh_frame == "world") return Isometry3d::Identity();
  return pred_cameras ? pred_cameras->frames[t].world_from_camera : gt_cameras.frames[t].world_from_camera;
}

// ---------------------------------------------------------------------------------------------

namespace {

void CheckCoverage(SequenceContext* ctx) {
  const PredictionManifest& pm = *ctx->pred;
  const DatasetSequence& seq = ctx->seq;
  for (int t = 0; t < seq.num_frames; ++t) {
    const auto path = formats::FindPredictionMesh(pm.root, seq.name, t);
    ctx->pred_mesh_paths.push_back(path ? *path : fs::path());
    if (path) ctx->frames.push_back(t);
    else ctx->missing.push_back(t);
  }
  std::error_code ec;
  const fs::path mesh_dir = pm.root / seq.name / "mesh";
  if (fs::is_directory(mesh_dir, ec)) {
    const auto files = ListFiles(mesh_dir, {".ply", ".obj", ".off", ".glb", ".gltf", ".fbx"});
    if (static_cast<int>(files.size()) > static_cast<int>(ctx->frames.size()))
      throw FormatError(mesh_dir.string(),
                        fmt::format("{} mesh files for {} frames (frame count mismatch or badly named files)",
                                    files.size(), seq.num_frames),
                        "name meshes 000000.ply .. " + FrameFileName(seq.num_frames - 1, ".ply"));
  }
}

void ReadCamerasOf(SequenceContext* ctx) {
  const PredictionManifest& pm = *ctx->pred;
  const DatasetSequence& seq = ctx->seq;
  ctx->gt_cameras = ReadCameras(ctx->gt_dir / "cameras.json");
  if (static_cast<int>(ctx->gt_cameras.frames.size()) != seq.num_frames)
    throw FormatError((ctx->gt_dir / "cameras.json").string(),
                      fmt::format("{} cameras, the dataset manifest says {} frames", ctx->gt_cameras.frames.size(),
                                  seq.num_frames),
                      "validate the dataset with paw4d-gen validate");
  if (auto p = formats::FindPredictionFile(pm.root, seq.name + "/cameras.json")) {
    ctx->pred_cameras = ReadCameras(*p);  // refuses NaN / inf entries naming the file and frame
    if (static_cast<int>(ctx->pred_cameras->frames.size()) != seq.num_frames)
      throw FormatError(p->string(),
                        fmt::format("{} cameras for {} frames", ctx->pred_cameras->frames.size(), seq.num_frames),
                        "write one camera per dataset frame");
  } else if (!ctx->frames.empty()) {
    // Own world without its cameras: refused. A sequence with no predicted frame places nothing
    // in that world; it is reported as missing (RequireCoverage, --allow-missing) instead.
    formats::RequireOwnCamerasWhereNeeded(pm, seq.name);
  }
}

void ReadJointsOf(SequenceContext* ctx) {
  const PredictionManifest& pm = *ctx->pred;
  const DatasetSequence& seq = ctx->seq;
  if (std::error_code ec; fs::exists(ctx->gt_dir / "joints.npy", ec)) {
    ctx->gt_joints = ReadNpy(ctx->gt_dir / "joints.npy");
    if (ctx->gt_joints->ndim() != 3 || ctx->gt_joints->shape[0] != seq.num_frames || ctx->gt_joints->shape[2] != 3)
      throw FormatError((ctx->gt_dir / "joints.npy").string(), "shape is not (num_frames, J, 3)", "regenerate the dataset");
  }
  if (auto p = formats::FindPredictionFile(pm.root, seq.name + "/joints.npy")) {
    ctx->pred_joints = ReadNpy(*p);
    const auto& s = ctx->pred_joints->shape;
    if (ctx->pred_joints->ndim() != 3 || s[0] != seq.num_frames || s[2] != 3)
      throw FormatError(p->string(), fmt::format("shape ({}) is not ({}, J, 3)", fmt::join(s, ", "), seq.num_frames),
                        "write (T, J, 3) joints, one row per dataset frame");
    if (!pm.joint_layout.empty() && ctx->gt_joints) {
      const int jp = static_cast<int>(s[1]), jg = static_cast<int>(ctx->gt_joints->shape[1]);
      if (pm.joint_layout == "smal35") {
        if (jp != jg)
          throw FormatError(p->string(), fmt::format("{} joints, the dataset has {} (joint_layout smal35)", jp, jg),
                            "use joint_layout custom with a joint_map");
        for (int j = 0; j < jp; ++j) ctx->joint_pairs.emplace_back(j, j);
      } else {
        for (auto [a, b] : pm.joint_map) {
          if (a >= jp || b >= jg)
            throw FormatError((pm.root / "manifest.json").string(),
                              fmt::format("joint_map pair [{}, {}] is out of range ({} predicted, {} GT joints)", a, b, jp, jg),
                              "fix joint_map");
          ctx->joint_pairs.emplace_back(a, b);
        }
      }
      for (auto [a, b] : ctx->joint_pairs)
        if (b == 0) ctx->pred_root = a;
    } else if (pm.joint_layout.empty()) {
      ctx->notes.insert("pa_mpjpe: joints.npy present but no joint_layout in the manifest");
    }
  }
  if (auto p = formats::FindPredictionFile(pm.root, seq.name + "/trajectory.npy")) {
    ctx->pred_trajectory = ReadNpy(*p);
    const auto& s = ctx->pred_trajectory->shape;
    if (ctx->pred_trajectory->ndim() != 2 || s[0] != seq.num_frames || s[1] != 3)
      throw FormatError(p->string(), fmt::format("shape ({}) is not ({}, 3)", fmt::join(s, ", "), seq.num_frames),
                        "write (T, 3) world root positions");
  }
  if (ctx->gt_joints) ctx->gt_joints_values = ctx->gt_joints->ToDoubles();
  if (ctx->pred_joints) ctx->pred_joints_values = ctx->pred_joints->ToDoubles();
  if (ctx->pred_trajectory) ctx->pred_trajectory_values = ctx->pred_trajectory->ToDoubles();
}

// World placement (trajectory and world metrics) and whether the prediction is in GT's world.
void DecidePlacement(SequenceContext* ctx) {
  const PredictionManifest& pm = *ctx->pred;
  const bool inferred = pm.mesh_frame == "world" || ctx->pred_cameras.has_value() || ctx->pred_trajectory.has_value();
  ctx->world_placement = pm.places_in_world.value_or(inferred);
  ctx->in_gt_world = pm.mesh_frame == "world" ? pm.uses_gt_cameras : (!ctx->pred_cameras || pm.uses_gt_cameras);
  if (ctx->world_placement) {
    if (ctx->pred_trajectory) ctx->trajectory_source = "trajectory_npy";
    else if (ctx->pred_root >= 0 && ctx->gt_joints) ctx->trajectory_source = "root_joint";
    else ctx->trajectory_source = "centroid";
  } else if (pm.places_in_world.has_value()) {
    ctx->notes.insert("trajectory and world metrics: null, the method recovers no world placement (manifest "
                      "places_in_world: false)");
  } else {
    ctx->notes.insert("trajectory: camera-frame meshes without own cameras or trajectory.npy have no world trajectory");
  }
}

}  // namespace

SequenceContext PrepareSequence(const EvalOptions& o, const PredictionManifest& pm, const DatasetManifest& dm,
                                const DatasetSequence& seq, FrameAlign align) {
  SequenceContext ctx;
  ctx.options = &o;
  ctx.pred = &pm;
  ctx.seq = seq;
  ctx.gt_dir = dm.root / seq.name;
  ctx.align = align;
  RequireDirectory(ctx.gt_dir, "dataset sequence folder");
  CheckCoverage(&ctx);  // first: ReadCamerasOf asks for own cameras only where frames were predicted
  ReadCamerasOf(&ctx);
  ReadJointsOf(&ctx);
  DecidePlacement(&ctx);
  if (ctx.joint_pairs.empty()) ctx.notes.insert("pa_mpjpe: no joint correspondence (joints.npy + joint_layout on both sides)");
  else if (ctx.joint_pairs.size() < 3) ctx.notes.insert("pa_mpjpe: fewer than 3 corresponding joints");
  if (pm.vertex_correspondence != "gt")
    ctx.notes.insert("pa_mpvpe: no vertex correspondence (manifest vertex_correspondence = none)");
  return ctx;
}

// ---------------------------------------------------------------------------------------------

namespace {

// Motion points of frame t; `pred_world` / `gt` are read here when the source needs them.
MotionFrame MotionAt(const SequenceContext& ctx, int t) {
  MotionFrame m;
  m.frame = t;
  const PredictionManifest& pm = *ctx.pred;
  MatX3d pred_joints, gt_joints;
  if (ctx.pred_joints && ctx.gt_joints) {
    pred_joints = JointsAt(*ctx.pred_joints, ctx.pred_joints_values, t);  // own world or camera frame
    if (pm.mesh_frame == "camera") pred_joints = Transform(ctx.PredWorldFromMesh(t), pred_joints);
    gt_joints = JointsAt(*ctx.gt_joints, ctx.gt_joints_values, t);
    const auto n = static_cast<Eigen::Index>(ctx.joint_pairs.size());
    m.pred_joints.resize(n, 3);
    m.gt_joints.resize(n, 3);
    std::vector<Eigen::Index> paws;
    for (Eigen::Index i = 0; i < n; ++i) {
      m.pred_joints.row(i) = pred_joints.row(ctx.joint_pairs[i].first);
      m.gt_joints.row(i) = gt_joints.row(ctx.joint_pairs[i].second);
      if (gt_joints.rows() >= 25 && std::find(std::begin(kSmalPaws), std::end(kSmalPaws), ctx.joint_pairs[i].second) != std::end(kSmalPaws))
        paws.push_back(i);
    }
    if (paws.size() == std::size(kSmalPaws)) {
      m.pred_paws.resize(4, 3);
      m.gt_paws.resize(4, 3);
      for (int k = 0; k < 4; ++k) m.pred_paws.row(k) = m.pred_joints.row(paws[k]), m.gt_paws.row(k) = m.gt_joints.row(paws[k]);
    }
  }
  if (!ctx.world_placement) return m;
  m.has_point = true;
  auto gt_centroid = [&] {
    const Mesh gt = ReadMesh(ctx.gt_dir / "mesh" / FrameFileName(t, ".ply"));
    return SurfaceCentroid(gt.vertices, gt.faces);
  };
  if (ctx.trajectory_source == "trajectory_npy") {
    const std::vector<double>& v = ctx.pred_trajectory_values;
    m.pred_point = Vec3d(v[3 * t], v[3 * t + 1], v[3 * t + 2]);
    // The GT joints were read above only when the prediction has joints too.
    m.gt_point = pm.trajectory_point == "root_joint" && ctx.gt_joints
                     ? Vec3d(JointsAt(*ctx.gt_joints, ctx.gt_joints_values, t).row(0).transpose())
                     : gt_centroid();
  } else if (ctx.trajectory_source == "root_joint") {
    m.pred_point = pred_joints.row(ctx.pred_root).transpose();
    m.gt_point = gt_joints.row(0).transpose();
  } else {
    const Mesh pred = ReadPredictionMesh(ctx.pred_mesh_paths[t]);
    m.pred_point = pm.mesh_frame == "world" ? SurfaceCentroid(pred.vertices, pred.faces)
                                            : SurfaceCentroid(Transform(ctx.PredWorldFromMesh(t), pred.vertices), pred.faces);
    m.gt_point = gt_centroid();
  }
  return m;
}

}  // namespace

void LoadMotionAndAlignWorld(SequenceContext* ctx) {
  ctx->motion.assign(ctx->frames.size(), MotionFrame());
  std::vector<std::exception_ptr> errors(ctx->frames.size());
  tbb::parallel_for(size_t{0}, ctx->frames.size(), [&](size_t k) {
    try {
      ctx->motion[k] = MotionAt(*ctx, ctx->frames[k]);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);
  if (!ctx->world_placement) {
    ctx->world.requested = WorldAlignName(ctx->options->world_align);
    ctx->world.used = "none";
    ctx->world.reason = "no world placement";
    ctx->world.residual_m = ctx->world.conditioning = kNaN;
    return;
  }
  WorldAlignInputs in;
  in.pred_track.resize(static_cast<Eigen::Index>(ctx->motion.size()), 3);
  in.gt_track.resize(in.pred_track.rows(), 3);
  for (size_t k = 0; k < ctx->motion.size(); ++k) {
    const MotionFrame& m = ctx->motion[k];
    const int t = m.frame;
    in.pred_track.row(static_cast<Eigen::Index>(k)) = m.pred_point.transpose();
    in.gt_track.row(static_cast<Eigen::Index>(k)) = m.gt_point.transpose();
    if (ctx->pred_cameras) {
      in.pred_world_from_camera.push_back(ctx->pred_cameras->frames[t].world_from_camera);
      in.gt_world_from_camera.push_back(ctx->gt_cameras.frames[t].world_from_camera);
    }
    if (m.pred_joints.rows() > 0) in.pred_joints.push_back(m.pred_joints), in.gt_joints.push_back(m.gt_joints);
  }
  ctx->world = AlignWorld(in, ctx->options->world_align, ctx->in_gt_world, ctx->options->align_frames);
  if (ctx->world.used != "none" || !ctx->in_gt_world)
    LogInfo("{}: world alignment {} (scale {:.6g}, residual {:.3g} m): {}", ctx->seq.name, ctx->world.used,
            ctx->world.transform.scale, ctx->world.residual_m, ctx->world.reason);
}

void BakeColors(SequenceContext* ctx) {
  const int t = ctx->frames.front();
  const Mesh pred = ReadPredictionMesh(ctx->pred_mesh_paths[t]);
  const cv::Mat rgb = ToBgr8(ReadImage(ctx->gt_dir / "rgb" / FrameFileName(t, ".png")), (ctx->gt_dir / "rgb").string());
  const Camera cam = ctx->EvalCamera(t);
  RasterOptions ro;
  const RasterResult raster = Rasterize(cam, pred.vertices, pred.faces, ro);
  MatXd colors(pred.vertices.rows(), 3);
  std::vector<char> visible(pred.vertices.rows(), 0);
  Vec3d sum = Vec3d::Zero();
  int count = 0;
  for (Eigen::Index i = 0; i < pred.vertices.rows(); ++i) {
    const Vec3d x = pred.vertices.row(i).transpose();
    const Vec3d xc = cam.CameraFromWorld(x);
    if (xc.z() <= 1e-6) continue;
    const Vec2d uv = cam.Project(x);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    if (u < 0 || v < 0 || u >= rgb.cols || v >= rgb.rows) continue;
    const float z = raster.depth.at<float>(v, u);
    if (z <= 0 || std::abs(z - xc.z()) > 0.01 * xc.z() + 1e-3) continue;
    const cv::Vec3b c = rgb.at<cv::Vec3b>(v, u);
    colors.row(i) << c[0], c[1], c[2];
    visible[i] = 1;
    sum += Vec3d(c[0], c[1], c[2]);
    ++count;
  }
  ctx->baked_mean = count > 0 ? Vec3d(sum / count) : Vec3d::Constant(128);
  for (Eigen::Index i = 0; i < colors.rows(); ++i)
    if (!visible[i]) colors.row(i) = ctx->baked_mean.transpose();
  ctx->baked_colors = colors;
}

// ---------------------------------------------------------------------------------------------

namespace {

cv::Mat ReadRender(const SequenceContext& ctx, int t, const cv::Size& size) {
  const PredictionManifest& pm = *ctx.pred;
  const auto path = formats::FindPredictionFile(pm.root, ctx.seq.name + "/render/" + FrameFileName(t, ".png"));
  if (!path)
    throw IoError((pm.root / ctx.seq.name / "render" / FrameFileName(t, ".png")).string(),
                  "missing render (the manifest says appearance = renders)",
                  "write every frame's render or set appearance to vertex_colors / none");
  cv::Mat render = ReadImage(*path);
  if (render.size() != size)
    throw FormatError(path->string(),
                      fmt::format("render is {}x{}, the dataset frame {}x{}", render.cols, render.rows, size.width, size.height),
                      "render at the dataset's image size");
  if (render.depth() == CV_16U) render.convertTo(render, CV_8U, 1.0 / 257.0);
  ToBgr8(render, path->string());  // refuses unsupported depths and channel counts
  return render;
}

MatXd VertexColors(const SequenceContext& ctx, const Mesh& pred, const fs::path& path, std::vector<std::string>* notes) {
  MatXd colors;
  if (ctx.pred->appearance == "vertex_colors") {
    if (pred.colors.rows() != pred.vertices.rows())
      throw FormatError(path.string(), "mesh has no vertex colours (the manifest says appearance = vertex_colors)",
                        "export colours or set appearance to none");
    colors.resize(pred.vertices.rows(), 3);
    for (Eigen::Index i = 0; i < colors.rows(); ++i)
      for (int k = 0; k < 3; ++k) colors(i, k) = 255.0 * std::clamp(pred.colors(i, 2 - k), 0.0, 1.0);  // RGB→BGR
    return colors;
  }
  if (ctx.baked_colors.rows() == pred.vertices.rows()) return ctx.baked_colors;
  colors.resize(pred.vertices.rows(), 3);
  for (Eigen::Index i = 0; i < colors.rows(); ++i) colors.row(i) = ctx.baked_mean.transpose();
  notes->push_back("appearance: vertex count differs from the baking frame; mean baked colour used");
  return colors;
}

}  // namespace

FrameInputs LoadFrame(const SequenceContext& ctx, int t, const MotionFrame* motion) {
  const EvalOptions& opt = *ctx.options;
  FrameInputs in;
  in.frame = t;
  // Ground truth.
  in.gt_mesh = ReadMesh(ctx.gt_dir / "mesh" / FrameFileName(t, ".ply"));
  const Camera& gt_cam = ctx.gt_cameras.frames[t];
  in.gt_rgb = ToBgr8(ReadImage(ctx.gt_dir / "rgb" / FrameFileName(t, ".png")), (ctx.gt_dir / "rgb").string());
  in.gt_mask = ReadMask(ctx.gt_dir / "mask" / FrameFileName(t, ".png"));
  if (in.gt_rgb.size() != in.gt_mask.size() || in.gt_rgb.cols != gt_cam.intrinsics.width ||
      in.gt_rgb.rows != gt_cam.intrinsics.height)
    throw FormatError((ctx.gt_dir / "rgb" / FrameFileName(t, ".png")).string(),
                      fmt::format("image {}x{}, mask {}x{}, camera {}x{}", in.gt_rgb.cols, in.gt_rgb.rows, in.gt_mask.cols,
                                  in.gt_mask.rows, gt_cam.intrinsics.width, gt_cam.intrinsics.height),
                      "the dataset is inconsistent: regenerate or validate it with paw4d-gen validate");
  // Prediction.
  PAW4D_CHECK(!ctx.pred_mesh_paths[t].empty(), "frame {} vanished", t);
  const fs::path& pred_path = ctx.pred_mesh_paths[t];
  in.pred_mesh = ReadPredictionMesh(pred_path);
  in.eval_camera = ctx.EvalCamera(t);
  if (in.eval_camera.intrinsics.width != in.gt_rgb.cols || in.eval_camera.intrinsics.height != in.gt_rgb.rows)
    throw FormatError((ctx.pred->root / ctx.seq.name / "cameras.json").string(),
                      fmt::format("camera image size {}x{} differs from the dataset's {}x{}", in.eval_camera.intrinsics.width,
                                  in.eval_camera.intrinsics.height, in.gt_rgb.cols, in.gt_rgb.rows),
                      "give intrinsics for the dataset's image size (Intrinsics::Resized)");
  in.pred_in_gt_world =
      ctx.pred->mesh_frame == "world" ? in.pred_mesh.vertices : Transform(ctx.PredWorldFromMesh(t), in.pred_mesh.vertices);
  if (ctx.world.used != "none") in.pred_in_gt_world = ctx.world.transform.Apply(in.pred_in_gt_world);
  if (ctx.pred->appearance == "renders") in.render = ReadRender(ctx, t, in.gt_rgb.size());
  else in.colors_bgr = VertexColors(ctx, in.pred_mesh, pred_path, &in.notes);
  in.vertex_correspondence = ctx.pred->vertex_correspondence == "gt";
  if (in.vertex_correspondence && in.pred_mesh.vertices.rows() != in.gt_mesh.vertices.rows())
    throw FormatError(pred_path.string(),
                      fmt::format("{} vertices, the GT mesh has {} (vertex_correspondence is \"gt\")",
                                  in.pred_mesh.vertices.rows(), in.gt_mesh.vertices.rows()),
                      "set vertex_correspondence to none unless the topology is the GT's");
  if ((ctx.align == FrameAlign::kSe3 || ctx.align == FrameAlign::kSim3) &&
      in.pred_mesh.vertices.rows() != in.gt_mesh.vertices.rows())
    throw FormatError(pred_path.string(),
                      fmt::format("{} vertices, the GT mesh has {} (--align {} needs vertex correspondence)",
                                  in.pred_mesh.vertices.rows(), in.gt_mesh.vertices.rows(), FrameAlignName(ctx.align)),
                      "use --align icp or none");
  if (motion && motion->pred_joints.rows() >= 3) in.pred_joints = motion->pred_joints, in.gt_joints = motion->gt_joints;
  in.pred_watertight = ctx.pred_topology->Watertight(in.pred_mesh);
  in.gt_watertight = ctx.gt_topology->Watertight(in.gt_mesh);
  in.pred_seed = DeriveSeed(opt.seed, ctx.seq.name, t, 0);
  in.gt_seed = DeriveSeed(opt.seed, ctx.seq.name, t, 1);
  return in;
}

}  // namespace paw4d::eval
