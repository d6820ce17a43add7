#include "eval/scoring.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/raster.h"
#include "eval/chamfer.h"
#include "geometry/icp.h"
#include "geometry/sampling.h"
#include "eval/image_metrics.h"
#include "eval/iou3d.h"
#include "eval/world_metrics.h"

namespace paw4d::eval {

// Order = column order in results.json and the CSV.
const std::vector<MetricDef>& Metrics() {
  static const std::vector<MetricDef> defs = {
      {"iou", "higher", "", "2D Appearance", "IoU", true},
      {"psnr", "higher", "dB", "2D Appearance", "PSNR", true},
      {"psnr_masked", "higher", "dB", "2D Appearance", nullptr, true},
      {"psnr_composite", "higher", "dB", "2D Appearance", nullptr, true},
      {"ssim", "higher", "", "2D Appearance", nullptr, true},
      {"ms_ssim", "higher", "", "2D Appearance", nullptr, true},
      {"gmsd", "lower", "", "2D Appearance", "LPIPS-proxy (GMSD)", true},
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
      {"w_mpjpe", "lower", "mm", "World Motion", nullptr, false},
      {"wa_mpjpe", "lower", "mm", "World Motion", nullptr, false},
      {"rte", "lower", "%", "World Motion", nullptr, false},
      {"accel_error", "lower", "m/s^2", "World Motion", nullptr, false},
      {"paw_sliding", "lower", "m/s", "World Motion", nullptr, false},
  };
  return defs;
}

int MetricIndex(const std::string& name) {
  const auto& m = Metrics();
  for (size_t i = 0; i < m.size(); ++i)
    if (name == m[i].name) return static_cast<int>(i);
  throw InternalError("", "unknown metric " + name);
}

int NumMetrics() { return static_cast<int>(Metrics().size()); }

namespace {

// Renders per-vertex colours (BGR 0..255, #V×3) where the raster has a face.
cv::Mat RenderColors(const RasterResult& raster, const MatX3i& faces, const MatXd& colors_bgr255) {
  const cv::Mat attr = InterpolateVertexAttribute(raster, faces, colors_bgr255);
  cv::Mat out;
  attr.convertTo(out, CV_8UC3);  // rounds and saturates
  return out;
}

// The 1.0.0 composite: the prediction's appearance over the GT frame inside its own pixels.
// `pred_pixels` receives the prediction's pixels (alpha ≥ 128 for RGBA renders, else the mesh
// silhouette).
cv::Mat Composite(const FrameInputs& in, const RasterResult& raster, const cv::Mat& pred_mask, cv::Mat* pred_pixels) {
  cv::Mat composite = in.gt_rgb.clone();
  *pred_pixels = pred_mask.clone();
  if (!in.render.empty()) {
    const cv::Mat& render = in.render;  // 8-bit (the loader converts 16-bit renders)
    const cv::Mat rgb = ToBgr8(render, "render");
    cv::Mat alpha;
    if (render.channels() == 4) {
      cv::extractChannel(render, alpha, 3);
      cv::threshold(alpha, *pred_pixels, 127, 255, cv::THRESH_BINARY);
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
    return composite;
  }
  const cv::Mat rendered = RenderColors(raster, in.pred_mesh.faces, in.colors_bgr);
  rendered.copyTo(composite, pred_mask);
  return composite;
}

void ScoreAppearance(const FrameInputs& in, FrameScore* r) {
  auto set = [&](const char* name, double v) { r->values[MetricIndex(name)] = v; };
  RasterOptions ro;
  ro.num_threads = 1;  // frames are already parallel
  const RasterResult raster = Rasterize(in.eval_camera, in.pred_mesh.vertices, in.pred_mesh.faces, ro);
  const cv::Mat pred_mask = raster.Mask();
  set("iou", MaskIoU(pred_mask, in.gt_mask));
  cv::Mat pred_pixels;
  const cv::Mat composite = Composite(in, raster, pred_mask, &pred_pixels);
  set("psnr_composite", Psnr(composite, in.gt_rgb));
  // Headline composite: GT animal pixels the prediction leaves uncovered count against it.
  cv::Mat uncovered, headline = composite;
  cv::bitwise_and(in.gt_mask, ~pred_pixels, uncovered);
  if (cv::countNonZero(uncovered) > 0) {
    headline = composite.clone();
    headline.setTo(cv::Scalar(kUncoveredFill[0], kUncoveredFill[1], kUncoveredFill[2]), uncovered);
  }
  cv::Mat region;
  cv::bitwise_or(pred_pixels, in.gt_mask, region);
  const ImageMetrics im = ComputeImageMetrics(headline, in.gt_rgb, region);  // one pass, same values
  set("psnr", im.psnr);
  set("psnr_masked", im.psnr_masked);
  set("ssim", im.ssim);
  set("ms_ssim", im.ms_ssim);
  set("gmsd", im.gmsd);
}

void ScoreGeometry(const FrameInputs& in, const FrameScoring& opt, FrameScore* r) {
  auto set = [&](const char* name, double v) { r->values[MetricIndex(name)] = v; };
  const Mesh& gt = in.gt_mesh;
  const MatX3d& pred_world = in.pred_in_gt_world;
  MatX3d pred_samples = geometry::SampleSurface(pred_world, in.pred_mesh.faces, opt.samples, in.pred_seed);
  const MatX3d gt_samples = geometry::SampleSurface(gt.vertices, gt.faces, opt.samples, in.gt_seed);
  Similarity align;
  if (opt.align == FrameAlign::kIcp) {
    const geometry::IcpResult icp = geometry::AlignSimilarityIcp(pred_samples, gt_samples);
    align = icp.transform;
    r->icp_residual = icp.residual;
  } else if (opt.align == FrameAlign::kSe3 || opt.align == FrameAlign::kSim3) {
    if (pred_world.rows() != gt.vertices.rows())
      throw FormatError(fmt::format("frame {}", in.frame),
                        fmt::format("{} vertices, the GT mesh has {} (--align {} needs vertex correspondence)",
                                    pred_world.rows(), gt.vertices.rows(), FrameAlignName(opt.align)),
                        "use --align icp or none");
    align = geometry::Umeyama(pred_world, gt.vertices, opt.align == FrameAlign::kSe3 ? AlignMode::kSe3 : AlignMode::kSim3);
  }
  const bool aligned = opt.align != FrameAlign::kNone;
  const MatX3d pred_aligned = aligned ? align.Apply(pred_world) : pred_world;
  r->frame_alignment = align;
  r->pred_mesh_check = CheckPredictionMesh(pred_aligned, in.pred_mesh.faces);
  if (aligned) pred_samples = align.Apply(pred_samples);
  const double h = opt.voxel_size > 0 ? opt.voxel_size : opt.voxel_rel * BoundingBoxDiagonal(gt.vertices);
  r->voxel_size = h;
  const IoU3dResult vox = VoxelIoU3d(pred_aligned, in.pred_mesh.faces, gt.vertices, gt.faces, h);
  set("iou3d", vox.iou);
  r->winding_evaluated = vox.pred.evaluated;
  r->winding_ambiguous = vox.pred.ambiguous;
  r->pred_ray_crossing = vox.pred.method == VoxelMethod::kRayCrossing;
  r->gt_ray_crossing = vox.gt.method == VoxelMethod::kRayCrossing;
  const ChamferResult ch = ChamferFromSamples(pred_samples, gt_samples, FscoreThresholds());
  set("chamfer", ch.chamfer);
  set("chamfer_acc", ch.accuracy);
  set("chamfer_comp", ch.completeness);
  set("chamfer_sq", ch.chamfer_sq);
  set("fscore_1cm", ch.fscore[0]);
  set("fscore_2cm", ch.fscore[1]);
  set("fscore_5cm", ch.fscore[2]);
}

void ScorePose(const FrameInputs& in, FrameScore* r) {
  if (in.vertex_correspondence) {
    if (in.pred_in_gt_world.rows() != in.gt_mesh.vertices.rows())
      throw FormatError(fmt::format("frame {}", in.frame),
                        fmt::format("{} vertices, the GT mesh has {} (vertex_correspondence is \"gt\")",
                                    in.pred_in_gt_world.rows(), in.gt_mesh.vertices.rows()),
                        "set vertex_correspondence to none unless the topology is the GT's");
    r->values[MetricIndex("pa_mpvpe")] = ProcrustesAlignedError(in.pred_in_gt_world, in.gt_mesh.vertices);
  }
  if (in.pred_joints.rows() >= 3) r->values[MetricIndex("pa_mpjpe")] = ProcrustesAlignedError(in.pred_joints, in.gt_joints);
}

}  // namespace

FrameScore ScoreFrame(const FrameInputs& in, const FrameScoring& options) {
  PAW4D_CHECK(options.align != FrameAlign::kAuto, "ScoreFrame needs a resolved alignment");
  PAW4D_CHECK(in.pred_in_gt_world.rows() == in.pred_mesh.vertices.rows(), "pred_in_gt_world has {} rows for {} vertices",
              in.pred_in_gt_world.rows(), in.pred_mesh.vertices.rows());
  PAW4D_CHECK(!in.render.empty() || in.colors_bgr.rows() == in.pred_mesh.vertices.rows(),
              "frame {} has neither a render nor per-vertex colours", in.frame);
  PAW4D_CHECK(in.pred_joints.rows() == in.gt_joints.rows(), "joint rows differ");
  FrameScore r;
  r.frame = in.frame;
  r.values.assign(NumMetrics(), kNaN);
  r.pred_watertight = in.pred_watertight;
  r.gt_watertight = in.gt_watertight;
  r.notes = in.notes;
  ScoreAppearance(in, &r);
  ScoreGeometry(in, options, &r);
  ScorePose(in, &r);
  return r;
}

namespace {

// Frames of `motion` with a point, the predicted points mapped into the GT world.
PointTrack RootTrack(const std::vector<MotionFrame>& motion, const Similarity& world, bool apply) {
  PointTrack track;
  for (const MotionFrame& m : motion) {
    if (!m.has_point) continue;
    track.frames.push_back(m.frame);
    track.pred.emplace_back(MatX3d((apply ? world.Apply(m.pred_point) : m.pred_point).transpose()));
    track.gt.emplace_back(MatX3d(m.gt_point.transpose()));
  }
  return track;
}

PointTrack JointTrack(const std::vector<MotionFrame>& motion, const Similarity& world, bool apply, bool paws) {
  PointTrack track;
  for (const MotionFrame& m : motion) {
    const MatX3d& p = paws ? m.pred_paws : m.pred_joints;
    if (p.rows() == 0) continue;
    track.frames.push_back(m.frame);
    track.pred.push_back(apply ? world.Apply(p) : p);
    track.gt.push_back(paws ? m.gt_paws : m.gt_joints);
  }
  return track;
}

MatX3d Stacked(const std::vector<MatX3d>& rows) {
  MatX3d out(static_cast<Eigen::Index>(rows.size()), 3);
  for (size_t i = 0; i < rows.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = rows[i].row(0);
  return out;
}

}  // namespace

MotionScore ScoreMotion(const std::vector<MotionFrame>& motion, const WorldAlignment& world, double fps,
                        const MotionScoring& options) {
  MotionScore s;
  auto set = [&](const char* name, double value, int count) {
    if (!std::isfinite(value)) return;
    s.values.emplace_back(MetricIndex(name), value);
    s.counts.emplace_back(MetricIndex(name), count);
  };
  const bool apply = world.used != "none";
  const PointTrack root = RootTrack(motion, world.transform, apply);
  // evo-style trajectory statistics and jitter over the scored frames.
  if (root.size() >= 3) {
    const MatX3d pred = Stacked(root.pred), gt = Stacked(root.gt);
    try {
      const TrajectoryResult tr = TrajectoryError(pred, gt, options.traj_align);
      const int n = static_cast<int>(root.size());
      set("traj_rmse", tr.stats.rmse, n);
      set("traj_mean", tr.stats.mean, n);
      set("traj_median", tr.stats.median, n);
      set("traj_std", tr.stats.std, n);
      set("traj_min", tr.stats.min, n);
      set("traj_max", tr.stats.max, n);
      const MatX3d aligned = tr.alignment.Apply(pred);
      s.trajectory_gt = gt;
      s.trajectory_pred_aligned = aligned;
      // Jitter of the aligned prediction over runs of 4 consecutive frames.
      double sum = 0;
      int windows = 0;
      for (size_t i = 0; i + 3 < root.size(); ++i) {
        if (root.frames[i + 3] - root.frames[i] != 3) continue;
        sum += (aligned.row(i + 3) - 3 * aligned.row(i + 2) + 3 * aligned.row(i + 1) - aligned.row(i)).norm();
        ++windows;
      }
      if (windows > 0) set("jitter", sum / windows * fps * fps * fps, windows);
    } catch (const ValueError& e) {
      s.notes.push_back(std::string("trajectory: ") + e.problem());
    }
    const double rte = RootTranslationError(root);
    if (std::isfinite(rte)) set("rte", rte, static_cast<int>(root.size()));
    else s.notes.push_back("rte: null (fewer than 3 frames or a GT path shorter than 1 mm)");
  }
  const PointTrack joints = JointTrack(motion, world.transform, apply, false);
  const PointTrack motion_points = joints.size() > 0 ? joints : root;
  if (joints.size() > 0 && joints.pred[0].rows() > 0) {
    const auto w = SegmentAlignedJointErrors(joints, options.segment_length, options.first_align_frames);
    const auto wa = SegmentAlignedJointErrors(joints, options.segment_length, 0);
    const auto finite = [](const std::vector<double>& v) {
      return static_cast<int>(std::count_if(v.begin(), v.end(), [](double x) { return std::isfinite(x); }));
    };
    set("w_mpjpe", FiniteMean(w), finite(w));
    set("wa_mpjpe", FiniteMean(wa), finite(wa));
  } else {
    s.notes.push_back("w_mpjpe, wa_mpjpe: no corresponding joints");
  }
  if (motion_points.size() >= 3) set("accel_error", AccelerationError(motion_points, fps), static_cast<int>(motion_points.size()));
  const PointTrack paws = JointTrack(motion, world.transform, apply, true);
  if (paws.size() >= 2) {
    const double sliding = PawSliding(paws, fps, {options.planted_height_m, options.planted_speed_mps});
    if (std::isfinite(sliding)) set("paw_sliding", sliding, static_cast<int>(paws.size()));
    else s.notes.push_back("paw_sliding: no GT paw is ever planted");
  } else {
    s.notes.push_back("paw_sliding: no corresponding paw joints");
  }
  return s;
}

}  // namespace paw4d::eval
