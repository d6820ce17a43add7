#include "eval/evaluate.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <atomic>
#include <memory>
#include <mutex>
#include <set>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/progress.h"
#include "core/raster.h"
#include "core/version.h"
#include "eval/alignment.h"
#include "eval/chamfer.h"
#include "eval/image_metrics.h"
#include "eval/iou3d.h"
#include "formats/prediction.h"
#include "geometry/icp.h"
#include "geometry/sampling.h"
#include "geometry/similarity.h"

namespace paw4d::eval {

using formats::CheckPrediction;
using formats::DatasetManifest;
using formats::DatasetSequence;
using formats::FindPredictionFile;
using formats::FindPredictionMesh;
using formats::PredictionManifest;
using formats::ReadDatasetManifest;
using formats::ReadPredictionManifest;
using geometry::AlignMode;
using geometry::AlignSimilarityIcp;
using geometry::IcpOptions;
using geometry::IcpResult;
using geometry::ParseAlignMode;
using geometry::SampleSurface;
using geometry::Similarity;
using geometry::Umeyama;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct MetricDef {
  const char* name;
  const char* direction;
  const char* unit;
  const char* group;
  const char* column;  // paper column or nullptr
  bool frame_level;
};

// Order = column order in results.json and the CSV.
const std::vector<MetricDef>& Metrics() {
  static const std::vector<MetricDef> defs = {
      {"iou", "higher", "", "2D Appearance", "IoU", true},
      {"psnr", "higher", "dB", "2D Appearance", "PSNR", true},
      {"psnr_masked", "higher", "dB", "2D Appearance", nullptr, true},
      {"ssim", "higher", "", "2D Appearance", nullptr, true},
      {"ms_ssim", "higher", "", "2D Appearance", nullptr, true},
      {"gmsd", "lower", "", "2D Appearance", "LPIPS-proxy", true},
      {"iou3d", "higher", "", "3D Geometry", "IoU3D", true},
      {"chamfer", "lower", "m", "3D Geometry", "Chamfer", true},
      {"chamfer_acc", "lower", "m", "3D Geometry", nullptr, true},
      {"chamfer_comp", "lower", "m", "3D Geometry", nullptr, true},
      {"chamfer_sq", "lower", "m^2", "3D Geometry", nullptr, true},
      {"fscore_1cm", "higher", "", "3D Geometry", nullptr, true},
      {"fscore_2cm", "higher", "", "3D Geometry", nullptr, true},
      {"fscore_5cm", "higher", "", "3D Geometry", nullptr, true},
      {"pa_mpvpe", "lower", "mm", "3D Pose", "PA-MPVPE", true},
      {"pa_mpjpe", "lower", "mm", "3D Pose", "PA-MPJPE", true},
      {"traj_rmse", "lower", "m", "Trajectory", "RMSE", false},
      {"traj_mean", "lower", "m", "Trajectory", nullptr, false},
      {"traj_median", "lower", "m", "Trajectory", nullptr, false},
      {"traj_std", "lower", "m", "Trajectory", nullptr, false},
      {"traj_min", "lower", "m", "Trajectory", nullptr, false},
      {"traj_max", "lower", "m", "Trajectory", nullptr, false},
      {"jitter", "lower", "m/s^3", "Trajectory", nullptr, false},
  };
  return defs;
}
int MetricIndex(const std::string& name) {
  const auto& m = Metrics();
  for (size_t i = 0; i < m.size(); ++i)
    if (name == m[i].name) return static_cast<int>(i);
  throw InternalError("", "unknown metric " + name);
}
const int kNumMetrics = static_cast<int>(Metrics().size());

Json Number(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

// ---------------------------------------------------------------------------------------------
// Per-sequence context.

// Watertightness (MeshReport::watertight) is topological: it depends on the faces and the vertex
// count only. Frames whose mesh has the faces of the first validated frame of the sequence
// (the dataset's GT meshes share one topology; so do most predictions) reuse its answer instead
// of re-validating the mesh each frame; others are validated. Same values, any thread order.
class TopologyCache {
 public:
  bool Watertight(const Mesh& mesh) {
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

 private:
  bool Same(const Mesh& mesh) const {
    return mesh.vertices.rows() == num_vertices_ && mesh.faces.rows() == faces_.rows() &&
           std::equal(faces_.data(), faces_.data() + faces_.size(), mesh.faces.data());
  }
  std::mutex mutex_;
  std::atomic<bool> ready_{false};
  MatX3i faces_;  // written once, before ready_
  Eigen::Index num_vertices_ = -1;
  bool watertight_ = false;
};

struct SequenceContext {
  const EvalOptions* options = nullptr;
  const PredictionManifest* pred = nullptr;
  DatasetSequence seq;
  fs::path gt_dir;            // DATASET/<seq>
  CameraSequence gt_cameras;
  std::optional<CameraSequence> pred_cameras;
  std::optional<NpyArray> gt_joints, pred_joints, pred_trajectory;
  // Their values as float64, converted once per sequence (not once per frame).
  std::vector<double> gt_joints_values, pred_joints_values, pred_trajectory_values;
  std::vector<fs::path> pred_mesh_paths;         // per frame; empty where missing (resolved once)
  std::unique_ptr<TopologyCache> gt_topology = std::make_unique<TopologyCache>();
  std::unique_ptr<TopologyCache> pred_topology = std::make_unique<TopologyCache>();
  std::vector<std::pair<int, int>> joint_pairs;  // (pred, gt)
  int pred_root = -1;                            // pred joint index matched to GT joint 0
  std::string align;                             // resolved: none | icp | se3 | sim3
  bool world_placement = false;                  // a world trajectory can be formed
  std::string trajectory_source;                 // root_joint | centroid | trajectory_npy | ""
  std::vector<int> frames;                       // frames to score (present)
  std::vector<int> missing;
  // Baked appearance (appearance == none): BGR 0..255 per vertex of the baking frame.
  MatXd baked_colors;
  Vec3d baked_mean = Vec3d::Constant(128);
  std::set<std::string> notes;
};

struct FrameResult {
  int frame = 0;
  std::vector<double> values;  // kNumMetrics, NaN = not applicable
  double voxel_size = kNaN, icp_residual = kNaN;
  int pred_watertight = 0, gt_watertight = 0;
  int64_t winding_evaluated = 0, winding_ambiguous = 0;
  int pred_ray_crossing = 0, gt_ray_crossing = 0;  // IoU3D inside test: exact ray path (closed mesh)
  bool has_point = false;
  Vec3d pred_point = Vec3d::Zero(), gt_point = Vec3d::Zero();
  std::vector<std::string> notes;
  std::exception_ptr error;
};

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

cv::Mat To8UC3(const cv::Mat& image, const fs::path& file) {
  cv::Mat img = image;
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U) throw FormatError(file.string(), "expected an 8- or 16-bit PNG", "re-export as 8-bit RGB(A)");
  if (img.channels() == 3) return img;
  cv::Mat out;
  if (img.channels() == 4) cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
  else if (img.channels() == 1) cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  else throw FormatError(file.string(), fmt::format("{} channels", img.channels()), "expected RGB or RGBA");
  return out;
}

// Renders per-vertex colours (BGR 0..255, #V×3) where the raster has a face.
cv::Mat RenderColors(const RasterResult& raster, const MatX3i& faces, const MatXd& colors_bgr255) {
  const cv::Mat attr = InterpolateVertexAttribute(raster, faces, colors_bgr255);
  cv::Mat out;
  attr.convertTo(out, CV_8UC3);  // rounds and saturates
  return out;
}

// ---------------------------------------------------------------------------------------------

FrameResult EvaluateFrame(const SequenceContext& ctx, int t) {
  FrameResult r;
  r.frame = t;
  r.values.assign(kNumMetrics, kNaN);
  const EvalOptions& opt = *ctx.options;
  const PredictionManifest& pm = *ctx.pred;
  auto set = [&](const char* name, double v) { r.values[MetricIndex(name)] = v; };

  // Ground truth.
  const fs::path gt_mesh_path = ctx.gt_dir / "mesh" / FrameFileName(t, ".ply");
  const Mesh gt = ReadMesh(gt_mesh_path);
  const Camera& gt_cam = ctx.gt_cameras.frames[t];
  const cv::Mat gt_rgb = To8UC3(ReadImage(ctx.gt_dir / "rgb" / FrameFileName(t, ".png")), ctx.gt_dir / "rgb");
  const cv::Mat gt_mask = ReadMask(ctx.gt_dir / "mask" / FrameFileName(t, ".png"));
  if (gt_rgb.size() != gt_mask.size() || gt_rgb.cols != gt_cam.intrinsics.width || gt_rgb.rows != gt_cam.intrinsics.height)
    throw FormatError((ctx.gt_dir / "rgb" / FrameFileName(t, ".png")).string(),
                      fmt::format("image {}x{}, mask {}x{}, camera {}x{}", gt_rgb.cols, gt_rgb.rows, gt_mask.cols,
                                  gt_mask.rows, gt_cam.intrinsics.width, gt_cam.intrinsics.height),
                      "the dataset is inconsistent: regenerate or validate it with paw4d-gen validate");

  // Prediction.
  const std::optional<fs::path> pred_path =
      ctx.pred_mesh_paths[t].empty() ? std::nullopt : std::optional<fs::path>(ctx.pred_mesh_paths[t]);
  PAW4D_CHECK(pred_path.has_value(), "frame {} vanished", t);
  const Mesh pred = ReadMesh(*pred_path);
  if (pred.num_faces() == 0)
    throw FormatError(pred_path->string(), "mesh has no faces", "export a triangle mesh");
  if (!pred.vertices.allFinite())
    throw ValueError(pred_path->string(), "mesh has non-finite (NaN or infinite) vertices", "fix the exporter");

  // Evaluation camera and world-frame vertices.
  Camera eval_cam = gt_cam;
  MatX3d pred_world = pred.vertices;
  if (pm.mesh_frame == "camera") {
    const Camera& own = ctx.pred_cameras ? ctx.pred_cameras->frames[t] : gt_cam;
    eval_cam.intrinsics = own.intrinsics;
    eval_cam.world_from_camera = Isometry3d::Identity();
    pred_world = Transform(own.world_from_camera, pred.vertices);
  }
  if (eval_cam.intrinsics.width != gt_rgb.cols || eval_cam.intrinsics.height != gt_rgb.rows)
    throw FormatError((pm.root / ctx.seq.name / "cameras.json").string(),
                      fmt::format("camera image size {}x{} differs from the dataset's {}x{}", eval_cam.intrinsics.width,
                                  eval_cam.intrinsics.height, gt_rgb.cols, gt_rgb.rows),
                      "give intrinsics for the dataset's image size (Intrinsics::Resized)");

  // --- 2D: IoU.
  RasterOptions ro;
  ro.num_threads = 1;  // frames are already parallel
  const RasterResult raster = Rasterize(eval_cam, pred.vertices, pred.faces, ro);
  const cv::Mat pred_mask = raster.Mask();
  set("iou", MaskIoU(pred_mask, gt_mask));

  // --- 2D: appearance composited over the GT frame.
  cv::Mat composite = gt_rgb.clone();
  cv::Mat pred_pixels = pred_mask.clone();
  if (pm.appearance == "renders") {
    const auto render_path = FindPredictionFile(pm.root, ctx.seq.name + "/render/" + FrameFileName(t, ".png"));
    if (!render_path)
      throw IoError((pm.root / ctx.seq.name / "render" / FrameFileName(t, ".png")).string(),
                    "missing render (the manifest says appearance = renders)",
                    "write every frame's render or set appearance to vertex_colors / none");
    cv::Mat render = ReadImage(*render_path);
    if (render.size() != gt_rgb.size())
      throw FormatError(render_path->string(),
                        fmt::format("render is {}x{}, the dataset frame {}x{}", render.cols, render.rows, gt_rgb.cols,
                                    gt_rgb.rows),
                        "render at the dataset's image size");
    if (render.depth() == CV_16U) render.convertTo(render, CV_8U, 1.0 / 257.0);
    const cv::Mat rgb = To8UC3(render, *render_path);
    cv::Mat alpha;
    if (render.channels() == 4) {
      cv::extractChannel(render, alpha, 3);
      cv::threshold(alpha, pred_pixels, 127, 255, cv::THRESH_BINARY);
    } else {
      alpha = pred_mask;
    }
    for (int y = 0; y < composite.rows; ++y) {
      const uint8_t* a = alpha.ptr<uint8_t>(y);
      const cv::Vec3b* p = rgb.ptr<cv::Vec3b>(y);
      cv::Vec3b* c = composite.ptr<cv::Vec3b>(y);
      for (int x = 0; x < composite.cols; ++x) {
        if (!a[x]) continue;
        const double w = a[x] / 255.0;
        for (int k = 0; k < 3; ++k) c[x][k] = cv::saturate_cast<uint8_t>(w * p[x][k] + (1 - w) * c[x][k]);
      }
    }
  } else {
    MatXd colors;
    if (pm.appearance == "vertex_colors") {
      if (pred.colors.rows() != pred.vertices.rows())
        throw FormatError(pred_path->string(), "mesh has no vertex colours (the manifest says appearance = vertex_colors)",
                          "export colours or set appearance to none");
      colors.resize(pred.vertices.rows(), 3);
      for (Eigen::Index i = 0; i < colors.rows(); ++i)
        for (int k = 0; k < 3; ++k) colors(i, k) = 255.0 * std::clamp(pred.colors(i, 2 - k), 0.0, 1.0);  // RGB→BGR
    } else if (ctx.baked_colors.rows() == pred.vertices.rows()) {
      colors = ctx.baked_colors;
    } else {
      colors.resize(pred.vertices.rows(), 3);
      for (Eigen::Index i = 0; i < colors.rows(); ++i) colors.row(i) = ctx.baked_mean.transpose();
      r.notes.push_back("appearance: vertex count differs from the baking frame; mean baked colour used");
    }
    const cv::Mat rendered = RenderColors(raster, pred.faces, colors);
    rendered.copyTo(composite, pred_mask);
  }
  cv::Mat region;
  cv::bitwise_or(pred_pixels, gt_mask, region);
  const ImageMetrics im = ComputeImageMetrics(composite, gt_rgb, region);  // one pass, same values
  set("psnr", im.psnr);
  set("psnr_masked", im.psnr_masked);
  set("ssim", im.ssim);
  set("ms_ssim", im.ms_ssim);
  set("gmsd", im.gmsd);

  // --- 3D geometry: alignment, IoU3D, Chamfer.
  r.pred_watertight = ctx.pred_topology->Watertight(pred);
  r.gt_watertight = ctx.gt_topology->Watertight(gt);
  MatX3d pred_samples = SampleSurface(pred_world, pred.faces, opt.samples, DeriveSeed(opt.seed, ctx.seq.name, t, 0));
  const MatX3d gt_samples = SampleSurface(gt.vertices, gt.faces, opt.samples, DeriveSeed(opt.seed, ctx.seq.name, t, 1));
  Similarity align;
  if (ctx.align == "icp") {
    const IcpResult icp = AlignSimilarityIcp(pred_samples, gt_samples);
    align = icp.transform;
    r.icp_residual = icp.residual;
  } else if (ctx.align == "se3" || ctx.align == "sim3") {
    if (pred_world.rows() != gt.vertices.rows())
      throw FormatError(pred_path->string(),
                        fmt::format("{} vertices, the GT mesh has {} (--align {} needs vertex correspondence)",
                                    pred_world.rows(), gt.vertices.rows(), ctx.align),
                        "use --align icp or none");
    align = Umeyama(pred_world, gt.vertices, ctx.align == "se3" ? AlignMode::kSe3 : AlignMode::kSim3);
  }
  const MatX3d pred_aligned = ctx.align == "none" ? pred_world : align.Apply(pred_world);
  if (ctx.align != "none") pred_samples = align.Apply(pred_samples);
  const double h = opt.voxel_size > 0 ? opt.voxel_size : opt.voxel_rel * BoundingBoxDiagonal(gt.vertices);
  r.voxel_size = h;
  const IoU3dResult vox = VoxelIoU3d(pred_aligned, pred.faces, gt.vertices, gt.faces, h);
  set("iou3d", vox.iou);
  r.winding_evaluated = vox.pred.evaluated;
  r.winding_ambiguous = vox.pred.ambiguous;
  r.pred_ray_crossing = vox.pred.method == VoxelMethod::kRayCrossing;
  r.gt_ray_crossing = vox.gt.method == VoxelMethod::kRayCrossing;
  const ChamferResult ch = ChamferFromSamples(pred_samples, gt_samples, FscoreThresholds());
  set("chamfer", ch.chamfer);
  set("chamfer_acc", ch.accuracy);
  set("chamfer_comp", ch.completeness);
  set("chamfer_sq", ch.chamfer_sq);
  set("fscore_1cm", ch.fscore[0]);
  set("fscore_2cm", ch.fscore[1]);
  set("fscore_5cm", ch.fscore[2]);

  // --- 3D pose.
  if (pm.vertex_correspondence == "gt") {
    if (pred_world.rows() != gt.vertices.rows())
      throw FormatError(pred_path->string(),
                        fmt::format("{} vertices, the GT mesh has {} (vertex_correspondence is \"gt\")",
                                    pred_world.rows(), gt.vertices.rows()),
                        "set vertex_correspondence to none unless the topology is the GT's");
    set("pa_mpvpe", ProcrustesAlignedError(pred_world, gt.vertices));
  }
  MatX3d pred_joints_world, gt_joints;
  if (ctx.pred_joints && ctx.gt_joints) {
    MatX3d pj = JointsAt(*ctx.pred_joints, ctx.pred_joints_values, t);
    if (pm.mesh_frame == "camera")
      pj = Transform(ctx.pred_cameras ? ctx.pred_cameras->frames[t].world_from_camera : gt_cam.world_from_camera, pj);
    pred_joints_world = pj;
    gt_joints = JointsAt(*ctx.gt_joints, ctx.gt_joints_values, t);
    if (ctx.joint_pairs.size() >= 3) {
      MatX3d a(ctx.joint_pairs.size(), 3), b(ctx.joint_pairs.size(), 3);
      for (size_t i = 0; i < ctx.joint_pairs.size(); ++i) {
        a.row(i) = pj.row(ctx.joint_pairs[i].first);
        b.row(i) = gt_joints.row(ctx.joint_pairs[i].second);
      }
      set("pa_mpjpe", ProcrustesAlignedError(a, b));
    }
  }

  // --- Trajectory points (world, unaligned).
  if (ctx.world_placement) {
    r.has_point = true;
    if (ctx.trajectory_source == "trajectory_npy") {
      const std::vector<double>& v = ctx.pred_trajectory_values;
      r.pred_point = Vec3d(v[3 * t], v[3 * t + 1], v[3 * t + 2]);
      r.gt_point = pm.trajectory_point == "root_joint" && ctx.gt_joints ? Vec3d(JointsAt(*ctx.gt_joints, ctx.gt_joints_values, t).row(0).transpose())
                                                                          : SurfaceCentroid(gt.vertices, gt.faces);
    } else if (ctx.trajectory_source == "root_joint") {
      r.pred_point = pred_joints_world.row(ctx.pred_root).transpose();
      r.gt_point = gt_joints.row(0).transpose();
    } else {
      r.pred_point = SurfaceCentroid(pred_world, pred.faces);
      r.gt_point = SurfaceCentroid(gt.vertices, gt.faces);
    }
  }
  return r;
}

// Colours for appearance = none: project the prediction of the first scored frame into its GT
// frame; vertices whose depth matches the z-buffer take the pixel colour (BGR), others the mean.
void BakeColors(SequenceContext* ctx) {
  const int t = ctx->frames.front();
  const Mesh pred = ReadMesh(ctx->pred_mesh_paths[t]);
  const cv::Mat rgb = To8UC3(ReadImage(ctx->gt_dir / "rgb" / FrameFileName(t, ".png")), ctx->gt_dir / "rgb");
  Camera cam = ctx->gt_cameras.frames[t];
  if (ctx->pred->mesh_frame == "camera") {
    if (ctx->pred_cameras) cam.intrinsics = ctx->pred_cameras->frames[t].intrinsics;
    cam.world_from_camera = Isometry3d::Identity();
  }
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

std::string ResolveAlign(const EvalOptions& o, const PredictionManifest& pm) {
  static const std::set<std::string> allowed = {"auto", "none", "icp", "se3", "sim3"};
  if (!allowed.count(o.align))
    throw UsageError("", fmt::format("--align {} is not one of auto, none, icp, se3, sim3", o.align), "see --help");
  if (o.align == "auto") return pm.mesh_frame == "world" && !pm.scale_free ? "none" : "icp";
  if ((o.align == "se3" || o.align == "sim3") && pm.vertex_correspondence != "gt")
    throw UsageError((pm.root / "manifest.json").string(),
                     fmt::format("--align {} needs vertex correspondence, the manifest says vertex_correspondence = {}",
                                 o.align, pm.vertex_correspondence),
                     "use --align icp (no correspondences needed) or none");
  return o.align;
}

void CheckOptions(const EvalOptions& o) {
  if (o.split != "eval" && o.split != "ablation" && o.split != "all")
    throw UsageError("", fmt::format("--split {} is not one of eval, ablation, all", o.split), "see --help");
  ParseAlignMode(o.traj_align);
  if (o.samples < 100 || o.samples > 10000000)
    throw UsageError("", fmt::format("--samples {} is outside [100, 10000000]", o.samples), "the protocol uses 10000");
  if (!(o.voxel_rel > 0 && o.voxel_rel <= 0.5))
    throw UsageError("", fmt::format("--voxel-rel {} is outside (0, 0.5]", o.voxel_rel), "the protocol uses 1/128");
  if (o.voxel_size < 0 || !std::isfinite(o.voxel_size))
    throw UsageError("", fmt::format("--voxel-size {} must be positive (metres) or 0 for relative", o.voxel_size), "");
  if (o.threads < 0) throw UsageError("", "--threads must be >= 0", "0 uses every core");
}

// Builds the per-sequence context: file checks, coverage, cameras, joints.
SequenceContext PrepareSequence(const EvalOptions& o, const PredictionManifest& pm, const DatasetManifest& dm,
                                const DatasetSequence& seq, const std::string& align) {
  SequenceContext ctx;
  ctx.options = &o;
  ctx.pred = &pm;
  ctx.seq = seq;
  ctx.gt_dir = dm.root / seq.name;
  ctx.align = align;
  RequireDirectory(ctx.gt_dir, "dataset sequence folder");
  ctx.gt_cameras = ReadCameras(ctx.gt_dir / "cameras.json");
  if (static_cast<int>(ctx.gt_cameras.frames.size()) != seq.num_frames)
    throw FormatError((ctx.gt_dir / "cameras.json").string(),
                      fmt::format("{} cameras, the dataset manifest says {} frames", ctx.gt_cameras.frames.size(),
                                  seq.num_frames),
                      "validate the dataset with paw4d-gen validate");
  // Coverage.
  for (int t = 0; t < seq.num_frames; ++t) {
    const auto path = FindPredictionMesh(pm.root, seq.name, t);
    ctx.pred_mesh_paths.push_back(path ? *path : fs::path());
    if (path) ctx.frames.push_back(t);
    else ctx.missing.push_back(t);
  }
  {
    std::error_code ec;
    const fs::path mesh_dir = pm.root / seq.name / "mesh";
    if (fs::is_directory(mesh_dir, ec)) {
      const auto files = ListFiles(mesh_dir, {".ply", ".obj", ".off", ".glb", ".gltf", ".fbx"});
      if (static_cast<int>(files.size()) > static_cast<int>(ctx.frames.size()))
        throw FormatError(mesh_dir.string(),
                          fmt::format("{} mesh files for {} frames (frame count mismatch or badly named files)",
                                      files.size(), seq.num_frames),
                          "name meshes 000000.ply .. " + FrameFileName(seq.num_frames - 1, ".ply"));
    }
  }
  const std::string pred_seq = seq.name + "/";
  if (auto p = FindPredictionFile(pm.root, pred_seq + "cameras.json")) {
    ctx.pred_cameras = ReadCameras(*p);
    if (static_cast<int>(ctx.pred_cameras->frames.size()) != seq.num_frames)
      throw FormatError(p->string(),
                        fmt::format("{} cameras for {} frames", ctx.pred_cameras->frames.size(), seq.num_frames),
                        "write one camera per dataset frame");
  }
  if (std::error_code ec; fs::exists(ctx.gt_dir / "joints.npy", ec)) {
    ctx.gt_joints = ReadNpy(ctx.gt_dir / "joints.npy");
    if (ctx.gt_joints->ndim() != 3 || ctx.gt_joints->shape[0] != seq.num_frames || ctx.gt_joints->shape[2] != 3)
      throw FormatError((ctx.gt_dir / "joints.npy").string(), "shape is not (num_frames, J, 3)", "regenerate the dataset");
  }
  if (auto p = FindPredictionFile(pm.root, pred_seq + "joints.npy")) {
    ctx.pred_joints = ReadNpy(*p);
    const auto& s = ctx.pred_joints->shape;
    if (ctx.pred_joints->ndim() != 3 || s[0] != seq.num_frames || s[2] != 3)
      throw FormatError(p->string(), fmt::format("shape ({}) is not ({}, J, 3)", fmt::join(s, ", "), seq.num_frames),
                        "write (T, J, 3) joints, one row per dataset frame");
    if (!pm.joint_layout.empty() && ctx.gt_joints) {
      const int jp = static_cast<int>(s[1]), jg = static_cast<int>(ctx.gt_joints->shape[1]);
      if (pm.joint_layout == "smal35") {
        if (jp != jg)
          throw FormatError(p->string(), fmt::format("{} joints, the dataset has {} (joint_layout smal35)", jp, jg),
                            "use joint_layout custom with a joint_map");
        for (int j = 0; j < jp; ++j) ctx.joint_pairs.emplace_back(j, j);
      } else {
        for (auto [a, b] : pm.joint_map) {
          if (a >= jp || b >= jg)
            throw FormatError((pm.root / "manifest.json").string(),
                              fmt::format("joint_map pair [{}, {}] is out of range ({} predicted, {} GT joints)", a, b, jp, jg),
                              "fix joint_map");
          ctx.joint_pairs.emplace_back(a, b);
        }
      }
      for (auto [a, b] : ctx.joint_pairs)
        if (b == 0) ctx.pred_root = a;
    } else if (pm.joint_layout.empty()) {
      ctx.notes.insert("pa_mpjpe: joints.npy present but no joint_layout in the manifest");
    }
  }
  if (auto p = FindPredictionFile(pm.root, pred_seq + "trajectory.npy")) {
    ctx.pred_trajectory = ReadNpy(*p);
    const auto& s = ctx.pred_trajectory->shape;
    if (ctx.pred_trajectory->ndim() != 2 || s[0] != seq.num_frames || s[1] != 3)
      throw FormatError(p->string(), fmt::format("shape ({}) is not ({}, 3)", fmt::join(s, ", "), seq.num_frames),
                        "write (T, 3) world root positions");
  }
  ctx.world_placement = pm.mesh_frame == "world" || ctx.pred_cameras.has_value() || ctx.pred_trajectory.has_value();
  if (ctx.world_placement) {
    if (ctx.pred_trajectory) ctx.trajectory_source = "trajectory_npy";
    else if (ctx.pred_root >= 0 && ctx.gt_joints) ctx.trajectory_source = "root_joint";
    else ctx.trajectory_source = "centroid";
  } else {
    ctx.notes.insert("trajectory: camera-frame meshes without own cameras or trajectory.npy have no world trajectory");
  }
  if (ctx.joint_pairs.empty()) ctx.notes.insert("pa_mpjpe: no joint correspondence (joints.npy + joint_layout on both sides)");
  else if (ctx.joint_pairs.size() < 3) ctx.notes.insert("pa_mpjpe: fewer than 3 corresponding joints");
  if (pm.vertex_correspondence != "gt")
    ctx.notes.insert("pa_mpvpe: no vertex correspondence (manifest vertex_correspondence = none)");
  if (ctx.gt_joints) ctx.gt_joints_values = ctx.gt_joints->ToDoubles();
  if (ctx.pred_joints) ctx.pred_joints_values = ctx.pred_joints->ToDoubles();
  if (ctx.pred_trajectory) ctx.pred_trajectory_values = ctx.pred_trajectory->ToDoubles();
  return ctx;
}

struct SequenceResult {
  const SequenceContext* ctx;
  std::vector<FrameResult> frames;
  std::vector<double> values;  // kNumMetrics
  std::vector<int> counts;     // frames entering each frame-level value
  // World trajectory used for the trajectory metrics (GT, and prediction after the trajectory
  // alignment), for plots in paw4d-board; empty when no trajectory was formed.
  MatX3d trajectory_gt, trajectory_pred_aligned;
};

void Aggregate(SequenceResult* s, AlignMode traj_mode) {
  s->values.assign(kNumMetrics, kNaN);
  s->counts.assign(kNumMetrics, 0);
  for (int m = 0; m < kNumMetrics; ++m) {
    if (!Metrics()[m].frame_level) continue;
    double sum = 0;
    int n = 0;
    for (const auto& f : s->frames)
      if (std::isfinite(f.values[m])) sum += f.values[m], ++n;
    s->counts[m] = n;
    if (n > 0) s->values[m] = sum / n;
  }
  // Trajectory over the scored frames.
  std::vector<const FrameResult*> pts;
  for (const auto& f : s->frames)
    if (f.has_point) pts.push_back(&f);
  if (pts.size() >= 3) {
    MatX3d pred(pts.size(), 3), gt(pts.size(), 3);
    for (size_t i = 0; i < pts.size(); ++i) pred.row(i) = pts[i]->pred_point.transpose(), gt.row(i) = pts[i]->gt_point.transpose();
    try {
      const TrajectoryResult tr = TrajectoryError(pred, gt, traj_mode);
      const double stats[] = {tr.stats.rmse, tr.stats.mean, tr.stats.median, tr.stats.std, tr.stats.min, tr.stats.max};
      const char* names[] = {"traj_rmse", "traj_mean", "traj_median", "traj_std", "traj_min", "traj_max"};
      for (int k = 0; k < 6; ++k) s->values[MetricIndex(names[k])] = stats[k], s->counts[MetricIndex(names[k])] = static_cast<int>(pts.size());
      // Jitter of the aligned prediction over runs of consecutive frames.
      const MatX3d aligned = tr.alignment.Apply(pred);
      s->trajectory_gt = gt;
      s->trajectory_pred_aligned = aligned;
      double sum = 0;
      int n = 0;
      for (size_t i = 0; i + 3 < pts.size(); ++i) {
        if (pts[i + 3]->frame - pts[i]->frame != 3) continue;
        sum += (aligned.row(i + 3) - 3 * aligned.row(i + 2) + 3 * aligned.row(i + 1) - aligned.row(i)).norm();
        ++n;
      }
      if (n > 0) {
        const double fps = s->ctx->seq.fps;
        s->values[MetricIndex("jitter")] = sum / n * fps * fps * fps;
        s->counts[MetricIndex("jitter")] = n;
      }
    } catch (const ValueError& e) {
      const_cast<SequenceContext*>(s->ctx)->notes.insert(std::string("trajectory: ") + e.problem());
    }
  }
}

Json MeansOver(const std::vector<const SequenceResult*>& seqs, bool frame_weighted) {
  Json out = Json::object();
  for (int m = 0; m < kNumMetrics; ++m) {
    double sum = 0, weight = 0;
    for (const SequenceResult* s : seqs) {
      if (!std::isfinite(s->values[m])) continue;
      const double w = frame_weighted ? s->counts[m] : 1.0;
      sum += w * s->values[m];
      weight += w;
    }
    out[Metrics()[m].name] = weight > 0 ? Number(sum / weight) : Json(nullptr);
  }
  return out;
}

Json GroupSummary(const std::vector<const SequenceResult*>& seqs) {
  Json g = Json::object();
  int frames = 0;
  for (auto* s : seqs) frames += static_cast<int>(s->frames.size());
  g["sequences"] = seqs.size();
  g["frames"] = frames;
  g["sequence_mean"] = MeansOver(seqs, false);
  g["frame_mean"] = MeansOver(seqs, true);
  return g;
}

std::string FormatCsvNumber(double v) { return std::isfinite(v) ? fmt::format("{:.17g}", v) : std::string(); }

}  // namespace

const std::vector<double>& FscoreThresholds() {
  static const std::vector<double> t = {0.01, 0.02, 0.05};
  return t;
}

Json Evaluate(const EvalOptions& o, std::string* csv) {
  CheckOptions(o);
  const PredictionManifest pm = ReadPredictionManifest(o.pred_dir);
  const DatasetManifest dm = ReadDatasetManifest(o.gt_dir);
  const std::string align = ResolveAlign(o, pm);
  const AlignMode traj_mode = ParseAlignMode(o.traj_align);

  std::vector<DatasetSequence> chosen;
  for (const auto& s : dm.sequences) {
    if (o.split != "all" && s.split != o.split) continue;
    if (!o.sequences.empty() && std::find(o.sequences.begin(), o.sequences.end(), s.name) == o.sequences.end()) continue;
    chosen.push_back(s);
  }
  for (const auto& name : o.sequences)
    if (std::none_of(dm.sequences.begin(), dm.sequences.end(), [&](const auto& s) { return s.name == name; }))
      throw UsageError((dm.root / "manifest.json").string(), fmt::format("--sequence {} is not in the dataset", name), "");
  if (chosen.empty())
    throw ValueError((dm.root / "manifest.json").string(), fmt::format("no sequence in split '{}'", o.split),
                     "use --split all or another split");
  std::sort(chosen.begin(), chosen.end(), [](const auto& a, const auto& b) { return a.name < b.name; });

  // Contexts and coverage.
  std::vector<std::unique_ptr<SequenceContext>> contexts;
  int total_missing = 0;
  std::string first_missing;
  for (const auto& s : chosen) {
    contexts.push_back(std::make_unique<SequenceContext>(PrepareSequence(o, pm, dm, s, align)));
    const auto& c = *contexts.back();
    if (!c.missing.empty() && first_missing.empty())
      first_missing = (o.pred_dir / s.name / "mesh" / FrameFileName(c.missing.front(), ".ply")).string();
    total_missing += static_cast<int>(c.missing.size());
  }
  if (total_missing > 0 && !o.allow_missing)
    throw IoError(first_missing,
                  fmt::format("{} of the split's frames have no predicted mesh (first missing shown)", total_missing),
                  "predict every frame, or pass --allow-missing to score what exists and report coverage");

  // Frames, in parallel; results stored by index and reduced in a fixed order.
  std::vector<SequenceResult> results(contexts.size());
  size_t total_frames = 0;
  for (const auto& c : contexts) total_frames += c->frames.size();
  Progress progress("eval", total_frames, "frame");
  tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    for (size_t i = 0; i < contexts.size(); ++i) {
      SequenceContext& ctx = *contexts[i];
      results[i].ctx = &ctx;
      if (ctx.frames.empty()) continue;
      if (pm.appearance == "none") BakeColors(&ctx);
      results[i].frames.resize(ctx.frames.size());
      tbb::parallel_for(size_t{0}, ctx.frames.size(), [&](size_t k) {
        try {
          results[i].frames[k] = EvaluateFrame(ctx, ctx.frames[k]);
        } catch (...) {
          results[i].frames[k].error = std::current_exception();
        }
        progress.Advance();
      });
      for (const auto& f : results[i].frames)
        if (f.error) std::rethrow_exception(f.error);
      Aggregate(&results[i], traj_mode);
    }
  });
  progress.Finish();

  // results.json
  Json options = Json::object();
  options["split"] = o.split;
  options["sequences"] = o.sequences;
  options["align"] = align;
  options["align_requested"] = o.align;
  options["traj_align"] = o.traj_align;
  options["samples"] = o.samples;
  options["seed"] = o.seed;
  options["voxel_rel"] = o.voxel_rel;
  options["voxel_size"] = o.voxel_size > 0 ? Json(o.voxel_size) : Json(nullptr);
  options["fscore_thresholds_m"] = FscoreThresholds();
  options["allow_missing"] = o.allow_missing;
  options["perceptual_proxy"] = "gmsd";
  options["icp"] = {{"starts", 24}, {"coarse_points", IcpOptions{}.coarse_points},
                    {"coarse_iterations", IcpOptions{}.coarse_iterations}, {"fine_iterations", IcpOptions{}.fine_iterations}};
  options["winding_number"] = {{"beta_coarse", 2.0}, {"beta_precise", 10.0}, {"refine_band", 0.15}, {"inside", "|w| >= 0.5"},
                              {"closed_oriented_meshes", "exact ray crossings"}};
  options["psnr_cap_db"] = kPsnrCap;
  options["pa_mpvpe_transform"] = "fitted on vertices (own Procrustes per frame)";

  Json out = MakeManifest("paw4d.results", kResultsFormatVersion, "paw4d-eval", options);
  Json results_json = Json::object();
  results_json["format"] = out["format"];
  results_json["format_version"] = out["format_version"];
  results_json["protocol_version"] = kProtocolVersion;
  results_json["tool"] = out["tool"];
  results_json["method"] = pm.method;
  results_json["method_version"] = pm.method_version;
  results_json["dataset"] = {{"path", fs::absolute(o.gt_dir).lexically_normal().string()},
                             {"manifest_sha256", dm.sha256},
                             {"format_version", dm.format_version}};
  results_json["prediction"] = {{"path", fs::absolute(o.pred_dir).lexically_normal().string()},
                                {"manifest_sha256", pm.sha256},
                                {"format_version", pm.format_version},
                                {"mesh_frame", pm.mesh_frame},
                                {"uses_gt_cameras", pm.uses_gt_cameras},
                                {"appearance", pm.appearance},
                                {"scale_free", pm.scale_free},
                                {"vertex_correspondence", pm.vertex_correspondence}};
  results_json["options"] = out["options"];
  Json metrics = Json::array();
  for (const auto& m : Metrics())
    metrics.push_back({{"name", m.name}, {"direction", m.direction}, {"unit", m.unit}, {"group", m.group},
                       {"column", m.column ? Json(m.column) : Json(nullptr)}, {"level", m.frame_level ? "frame" : "sequence"}});
  results_json["metrics"] = metrics;

  Json sequences = Json::array();
  int frames_expected = 0, frames_scored = 0, sequences_scored = 0;
  std::vector<const SequenceResult*> all;
  for (const auto& r : results) {
    const SequenceContext& c = *r.ctx;
    Json s = Json::object();
    s["name"] = c.seq.name;
    s["species"] = c.seq.species;
    s["camera_mode"] = c.seq.camera_mode;
    s["split"] = c.seq.split;
    s["num_frames"] = c.seq.num_frames;
    s["coverage"] = {{"frames_expected", c.seq.num_frames},
                     {"frames_scored", r.frames.size()},
                     {"fraction", static_cast<double>(r.frames.size()) / c.seq.num_frames},
                     {"missing", c.missing}};
    s["appearance_source"] = pm.appearance == "none" ? "baked_first_frame" : pm.appearance;
    s["trajectory_source"] = c.trajectory_source.empty() ? Json(nullptr) : Json(c.trajectory_source);
    double wt = 0, gwt = 0, amb = 0, ev = 0, vs = 0, icp = 0, pray = 0, gray = 0;
    int icp_n = 0;
    std::set<std::string> notes = c.notes;
    for (const auto& f : r.frames) {
      wt += f.pred_watertight, gwt += f.gt_watertight, amb += f.winding_ambiguous, ev += f.winding_evaluated, vs += f.voxel_size;
      pray += f.pred_ray_crossing, gray += f.gt_ray_crossing;
      if (std::isfinite(f.icp_residual)) icp += f.icp_residual, ++icp_n;
      for (const auto& n : f.notes) notes.insert(n);
    }
    const double nf = static_cast<double>(r.frames.size());
    s["diagnostics"] = {{"pred_watertight_fraction", nf > 0 ? Number(wt / nf) : Json(nullptr)},
                        {"gt_watertight_fraction", nf > 0 ? Number(gwt / nf) : Json(nullptr)},
                        {"pred_winding_ambiguous_fraction", ev > 0 ? Number(amb / ev) : Json(nullptr)},
                        {"pred_ray_crossing_fraction", nf > 0 ? Number(pray / nf) : Json(nullptr)},
                        {"gt_ray_crossing_fraction", nf > 0 ? Number(gray / nf) : Json(nullptr)},
                        {"voxel_size_m_mean", nf > 0 ? Number(vs / nf) : Json(nullptr)},
                        {"icp_mean_residual_m", icp_n > 0 ? Number(icp / icp_n) : Json(nullptr)}};
    Json mv = Json::object();
    for (int m = 0; m < kNumMetrics; ++m) mv[Metrics()[m].name] = r.values.empty() ? Json(nullptr) : Number(r.values[m]);
    s["metrics"] = mv;
    s["notes"] = std::vector<std::string>(notes.begin(), notes.end());
    if (r.trajectory_gt.rows() > 0) {
      // Positions in metres, world frame; "pred" is after the trajectory alignment (options).
      auto rows = [](const MatX3d& m) {
        Json a = Json::array();
        for (Eigen::Index i = 0; i < m.rows(); ++i) a.push_back({Number(m(i, 0)), Number(m(i, 1)), Number(m(i, 2))});
        return a;
      };
      s["trajectory"] = {{"gt", rows(r.trajectory_gt)}, {"pred", rows(r.trajectory_pred_aligned)}};
    }
    sequences.push_back(s);
    frames_expected += c.seq.num_frames;
    frames_scored += static_cast<int>(r.frames.size());
    if (!r.frames.empty()) {
      ++sequences_scored;
      all.push_back(&r);
    }
  }
  results_json["sequences"] = sequences;

  Json summary = Json::object();
  summary["sequence_mean"] = MeansOver(all, false);
  summary["frame_mean"] = MeansOver(all, true);
  Json count = Json::object();
  for (int m = 0; m < kNumMetrics; ++m) {
    int ns = 0, nfr = 0;
    for (auto* s : all)
      if (std::isfinite(s->values[m])) ++ns, nfr += s->counts[m];
    count[Metrics()[m].name] = {{"sequences", ns}, {"frames", nfr}};
  }
  summary["count"] = count;
  summary["coverage"] = {{"frames_expected", frames_expected},
                         {"frames_scored", frames_scored},
                         {"fraction", frames_expected > 0 ? static_cast<double>(frames_scored) / frames_expected : 0.0},
                         {"sequences_expected", results.size()},
                         {"sequences_scored", sequences_scored}};
  std::map<std::string, std::vector<const SequenceResult*>> by_species, by_mode;
  for (auto* s : all) by_species[s->ctx->seq.species].push_back(s), by_mode[s->ctx->seq.camera_mode].push_back(s);
  Json species = Json::object(), modes = Json::object();
  for (const auto& [k, v] : by_species) species[k] = GroupSummary(v);
  for (const auto& [k, v] : by_mode) modes[k] = GroupSummary(v);
  summary["per_species"] = species;
  summary["per_camera_mode"] = modes;
  results_json["summary"] = summary;

  Json worst = Json::array();
  for (int m = 0; m < kNumMetrics; ++m) {
    if (!Metrics()[m].column) continue;
    std::vector<std::pair<double, std::string>> v;
    const bool higher = std::string(Metrics()[m].direction) == "higher";
    for (auto* s : all)
      if (std::isfinite(s->values[m])) v.emplace_back(higher ? s->values[m] : -s->values[m], s->ctx->seq.name);
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    Json list = Json::array();
    for (size_t i = 0; i < std::min<size_t>(5, v.size()); ++i)
      list.push_back({{"name", v[i].second}, {"value", higher ? v[i].first : -v[i].first}});
    worst.push_back({{"metric", Metrics()[m].name}, {"sequences", list}});
  }
  results_json["worst_sequences"] = worst;

  if (csv) {
    std::string text = "sequence,frame";
    for (const auto& m : Metrics())
      if (m.frame_level) text += std::string(",") + m.name;
    text += ",voxel_size_m,pred_watertight\n";
    for (const auto& r : results)
      for (const auto& f : r.frames) {
        text += r.ctx->seq.name + "," + std::to_string(f.frame);
        for (int m = 0; m < kNumMetrics; ++m)
          if (Metrics()[m].frame_level) text += "," + FormatCsvNumber(f.values[m]);
        text += "," + FormatCsvNumber(f.voxel_size) + "," + std::to_string(f.pred_watertight) + "\n";
      }
    *csv = text;
  }
  return results_json;
}

void RunEval(const EvalOptions& options) {
  std::string csv;
  const Json results = Evaluate(options, options.per_frame_csv.empty() ? nullptr : &csv);
  if (!options.out.empty()) WriteJson(options.out, results);
  if (!options.per_frame_csv.empty()) WriteFileAtomic(options.per_frame_csv, csv);
  const Json& mean = results["summary"]["sequence_mean"];
  fmt::print("{} on {} ({} sequences, {} frames, coverage {:.1f}%)\n", results["method"].get<std::string>(),
             options.gt_dir.string(), results["summary"]["coverage"]["sequences_scored"].get<int>(),
             results["summary"]["coverage"]["frames_scored"].get<int>(),
             100.0 * results["summary"]["coverage"]["fraction"].get<double>());
  for (const auto& m : results["metrics"]) {
    if (m["column"].is_null()) continue;
    const Json& v = mean[m["name"].get<std::string>()];
    fmt::print("  {:<12} {:>12} {}\n", m["column"].get<std::string>(), v.is_null() ? "n/a" : fmt::format("{:.4f}", v.get<double>()),
               m["unit"].get<std::string>());
  }
  if (!options.out.empty()) LogInfo("wrote {}", options.out.string());
}

void RunCheck(const fs::path& pred_dir, const std::optional<fs::path>& gt_dir) {
  const auto problems = CheckPrediction(pred_dir, gt_dir);
  for (const auto& p : problems) fmt::print("{}\n", p);
  if (!problems.empty())
    throw FormatError(pred_dir.string(), fmt::format("{} problem(s) found (listed above)", problems.size()),
                      "see docs/formats/prediction.md");
  fmt::print("{}: valid paw4d.prediction directory\n", pred_dir.string());
}

void AddEvalCommands(CLI::App& app) {
  auto o = std::make_shared<EvalOptions>();
  auto out = std::make_shared<std::string>(), csv = std::make_shared<std::string>();
  auto pred = std::make_shared<std::string>(), gt = std::make_shared<std::string>();
  auto voxel_rel = std::make_shared<std::string>("1/128");
  app.add_option("--pred", *pred, "Prediction directory (docs/formats/prediction.md)");
  app.add_option("--gt", *gt, "Dataset directory (docs/formats/dataset.md)");
  app.add_option("--out", *out, "Write results.json here (docs/formats/results.md); default: none, summary on stdout");
  app.add_option("--per-frame", *csv, "Write the per-frame metrics CSV here");
  app.add_option("--split", o->split, "Sequences to score: eval | ablation | all")
      ->check(CLI::IsMember({"eval", "ablation", "all"}));
  app.add_option("--sequence", o->sequences, "Only these sequence names (repeatable); default: the whole split");
  app.add_option("--align", o->align,
                 "3D alignment before IoU3D/Chamfer: auto (none for world-frame metric predictions, icp otherwise) | "
                 "none | icp (per-frame multi-start similarity ICP) | se3 | sim3 (Umeyama on corresponding vertices)")
      ->check(CLI::IsMember({"auto", "none", "icp", "se3", "sim3"}));
  app.add_option("--traj-align", o->traj_align, "Trajectory alignment (evo-style Umeyama): none | se3 | sim3")
      ->check(CLI::IsMember({"none", "se3", "sim3"}));
  app.add_option("--samples", o->samples, "Surface samples per mesh for Chamfer / F-score / ICP (count)")
      ->check(CLI::Range(100, 10000000));
  app.add_option("--seed", o->seed, "Seed of the surface sampling");
  app.add_option("--voxel-rel", *voxel_rel, "IoU3D voxel size relative to the GT bbox diagonal (number or a/b)");
  app.add_option("--voxel-size", o->voxel_size, "IoU3D voxel size in metres (overrides --voxel-rel); 0 = relative")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--allow-missing", o->allow_missing,
               "Score the frames that have predictions and report coverage instead of failing");
  app.add_option("--threads", o->threads, "Worker threads (0 = all cores); results do not depend on it")
      ->check(CLI::NonNegativeNumber);

  auto* check = app.add_subcommand("check", "Validate a prediction directory (docs/formats/prediction.md)");
  auto check_pred = std::make_shared<std::string>(), check_gt = std::make_shared<std::string>();
  check->add_option("--pred", *check_pred, "Prediction directory")->required();
  check->add_option("--gt", *check_gt, "Dataset directory to check frame counts and image sizes against");
  check->callback([check_pred, check_gt] {
    RunCheck(*check_pred, check_gt->empty() ? std::nullopt : std::optional<fs::path>(*check_gt));
  });

  app.callback([&app, o, out, csv, pred, gt, voxel_rel] {
    if (!app.get_subcommands().empty()) return;
    if (pred->empty() || gt->empty())
      throw UsageError("", "--pred and --gt are required", "paw4d-eval --pred DIR --gt DATASET [--out results.json]");
    o->pred_dir = *pred;
    o->gt_dir = *gt;
    o->out = *out;
    o->per_frame_csv = *csv;
    const std::string& v = *voxel_rel;
    try {
      const auto slash = v.find('/');
      size_t used = 0;
      if (slash == std::string::npos) {
        o->voxel_rel = std::stod(v, &used);
        if (used != v.size()) throw std::invalid_argument(v);
      } else {
        const double a = std::stod(v.substr(0, slash)), b = std::stod(v.substr(slash + 1));
        o->voxel_rel = a / b;
      }
    } catch (const std::exception&) {
      throw UsageError("", fmt::format("--voxel-rel '{}' is not a number or a fraction a/b", v), "e.g. 1/128 or 0.0078125");
    }
    RunEval(*o);
  });
}

}  // namespace paw4d::eval
