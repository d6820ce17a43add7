#include "eval/world_alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/SVD>

#include "core/errors.h"

namespace paw4d::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

MatX3d Centres(const std::vector<Isometry3d>& world_from_camera) {
  MatX3d c(static_cast<Eigen::Index>(world_from_camera.size()), 3);
  for (size_t i = 0; i < world_from_camera.size(); ++i) c.row(static_cast<Eigen::Index>(i)) = world_from_camera[i].translation().transpose();
  return c;
}

double RmsResidual(const Similarity& s, const MatX3d& pred, const MatX3d& gt) {
  return std::sqrt((s.Apply(pred) - gt).rowwise().squaredNorm().mean());
}

// A fitted alignment, or why there is none.
struct Fit {
  std::optional<WorldAlignment> alignment;
  std::string why_not;
};

Fit FitSim3(const MatX3d& pred, const MatX3d& gt, const char* used) {
  if (pred.rows() < 3) return {std::nullopt, fmt::format("{}: {} point(s), Sim(3) needs 3", used, pred.rows())};
  double gt_spread = 0, pred_spread = 0;
  const double gt_planarity = Planarity(gt, &gt_spread), pred_planarity = Planarity(pred, &pred_spread);
  if (gt_spread < kMinSpreadM)
    return {std::nullopt, fmt::format("{}: static (GT RMS spread {:.3g} m < {} m)", used, gt_spread, kMinSpreadM)};
  if (!(pred_spread > 0)) return {std::nullopt, fmt::format("{}: the predicted points do not move", used)};
  const double conditioning = std::min(gt_planarity, pred_planarity);
  if (conditioning < kMinPlanarity)
    return {std::nullopt, fmt::format("{}: collinear (sigma2/sigma1 = {:.3g} < {})", used, conditioning, kMinPlanarity)};
  WorldAlignment a;
  a.used = used;
  a.transform = geometry::Umeyama(pred, gt, geometry::AlignMode::kSim3);
  a.residual_m = RmsResidual(a.transform, pred, gt);
  a.conditioning = conditioning;
  a.points = static_cast<int>(pred.rows());
  return {a, ""};
}

Fit FitCameras(const WorldAlignInputs& in) {
  if (in.pred_world_from_camera.empty()) return {std::nullopt, "cameras: the prediction has no cameras.json"};
  return FitSim3(Centres(in.pred_world_from_camera), Centres(in.gt_world_from_camera), "cameras");
}

Fit FitTrajectory(const WorldAlignInputs& in) {
  if (in.pred_track.rows() == 0) return {std::nullopt, "trajectory: no root or centroid track"};
  return FitSim3(in.pred_track, in.gt_track, "trajectory");
}

Fit FitFirstFrames(const WorldAlignInputs& in, int k) {
  const size_t frames = std::min<size_t>(static_cast<size_t>(std::max(k, 1)),
                                         in.pred_joints.empty() ? static_cast<size_t>(in.pred_track.rows())
                                                                : in.pred_joints.size());
  const auto rows = static_cast<Eigen::Index>(frames);
  if (in.pred_joints.empty()) return FitSim3(in.pred_track.topRows(rows), in.gt_track.topRows(rows), "first_frames");
  const Eigen::Index n = in.pred_joints[0].rows();
  MatX3d pred(static_cast<Eigen::Index>(frames) * n, 3), gt(pred.rows(), 3);
  for (size_t i = 0; i < frames; ++i) {
    pred.middleRows(static_cast<Eigen::Index>(i) * n, n) = in.pred_joints[i];
    gt.middleRows(static_cast<Eigen::Index>(i) * n, n) = in.gt_joints[i];
  }
  return FitSim3(pred, gt, "first_frames");
}

// Median of the ratios ‖gt root − gt camera centre‖ / ‖pred root − pred camera centre‖ over
// the frames where both are defined: the GT-world-per-prediction-world scale of a camera pose
// fit (the distance of the camera to the animal is what a monocular method gets wrong in scale).
std::optional<double> CameraToSubjectScale(const WorldAlignInputs& in) {
  std::vector<double> ratios;
  for (Eigen::Index t = 0; t < in.pred_track.rows(); ++t) {
    const double pred_distance = (in.pred_track.row(t).transpose() - in.pred_world_from_camera[t].translation()).norm();
    const double gt_distance = (in.gt_track.row(t).transpose() - in.gt_world_from_camera[t].translation()).norm();
    if (pred_distance > 1e-12 && std::isfinite(gt_distance / pred_distance)) ratios.push_back(gt_distance / pred_distance);
  }
  if (ratios.empty()) return std::nullopt;
  std::sort(ratios.begin(), ratios.end());
  const size_t m = ratios.size();
  return m % 2 ? ratios[m / 2] : 0.5 * (ratios[m / 2 - 1] + ratios[m / 2]);
}

// Chordal L2 mean of the per-frame world rotations R_gt,t · R_pred,tᵀ (gt_world_from_pred_world
// as each frame's camera pair says it): the rotation R minimising Σ_t ‖R − R_gt,t R_pred,tᵀ‖_F²,
// i.e. the SVD projection U·diag(1, 1, det(U Vᵀ))·Vᵀ of their sum onto SO(3) (Hartley, Trumpf,
// Dai and Li, "Rotation averaging", IJCV 2013: the L2 chordal mean).
Mat3d ChordalMeanWorldRotation(const WorldAlignInputs& in) {
  Mat3d sum = Mat3d::Zero();
  for (size_t t = 0; t < in.pred_world_from_camera.size(); ++t)
    sum += in.gt_world_from_camera[t].linear() * in.pred_world_from_camera[t].linear().transpose();
  Eigen::JacobiSVD<Mat3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3d u = svd.matrixU(), v = svd.matrixV();
  const Vec3d sign(1, 1, (u * v.transpose()).determinant() < 0 ? -1 : 1);
  return u * sign.asDiagonal() * v.transpose();
}

// The documented fallback: every frame's camera pose. Rotation = chordal mean of the per-frame
// rotations, scale = median camera-to-subject distance ratio, translation = least squares over
// all camera centres given both: argmin_t Σ ‖c_gt,t − (s R c_pred,t + t)‖² = mean c_gt − s R mean c_pred.
Fit FitCameraPose(const WorldAlignInputs& in) {
  if (in.pred_world_from_camera.empty() || in.pred_track.rows() == 0)
    return {std::nullopt, "camera_pose: needs the prediction's cameras and a root or centroid track"};
  const std::optional<double> scale = CameraToSubjectScale(in);
  if (!scale) return {std::nullopt, "camera_pose: the track passes through every camera centre"};
  WorldAlignment a;
  a.used = "camera_pose";
  a.transform.scale = *scale;
  a.transform.rotation = ChordalMeanWorldRotation(in);
  const Vec3d pred_centre = Centres(in.pred_world_from_camera).colwise().mean().transpose();
  const Vec3d gt_centre = Centres(in.gt_world_from_camera).colwise().mean().transpose();
  a.transform.translation = gt_centre - a.transform.scale * a.transform.rotation * pred_centre;
  a.residual_m = RmsResidual(a.transform, in.pred_track, in.gt_track);
  a.conditioning = kNaN;
  a.points = static_cast<int>(in.pred_track.rows());
  return {a, ""};
}

WorldAlignment Identity(const std::string& reason) {
  WorldAlignment a;
  a.used = "none";
  a.reason = reason;
  a.residual_m = kNaN;
  a.conditioning = kNaN;
  return a;
}

}  // namespace

WorldAlign ParseWorldAlign(const std::string& text) {
  if (text == "auto") return WorldAlign::kAuto;
  if (text == "none") return WorldAlign::kNone;
  if (text == "cameras") return WorldAlign::kCameras;
  if (text == "trajectory") return WorldAlign::kTrajectory;
  if (text == "first-frames" || text == "first_frames") return WorldAlign::kFirstFrames;
  throw UsageError("", fmt::format("--world-align {} is not one of auto, none, cameras, trajectory, first-frames", text),
                   "see --help");
}

const char* WorldAlignName(WorldAlign mode) {
  switch (mode) {
    case WorldAlign::kAuto: return "auto";
    case WorldAlign::kNone: return "none";
    case WorldAlign::kCameras: return "cameras";
    case WorldAlign::kTrajectory: return "trajectory";
    case WorldAlign::kFirstFrames: return "first_frames";
  }
  return "?";
}

double Planarity(const MatX3d& points, double* spread) {
  if (spread) *spread = 0;
  if (points.rows() < 2) return 0;
  const MatX3d centred = points.rowwise() - points.colwise().mean();
  Eigen::JacobiSVD<MatX3d> svd(centred);
  const Vec3d sigma = svd.singularValues() / std::sqrt(static_cast<double>(points.rows()));
  if (spread) *spread = sigma(0);
  return sigma(0) > 0 ? sigma(1) / sigma(0) : 0;
}

WorldAlignment AlignWorld(const WorldAlignInputs& in, WorldAlign mode, bool in_gt_world, int align_frames) {
  PAW4D_CHECK(in.pred_world_from_camera.size() == in.gt_world_from_camera.size() || in.pred_world_from_camera.empty(),
              "camera lists differ in length");
  PAW4D_CHECK(in.pred_track.rows() == in.gt_track.rows(), "tracks differ in length");
  PAW4D_CHECK(in.pred_joints.size() == in.gt_joints.size(), "joint lists differ in length");
  auto finish = [&](WorldAlignment a, const std::string& reason) {
    a.requested = WorldAlignName(mode);
    a.reason = reason;
    return a;
  };
  // The documented fallback after `failed` (the reasons the requested fits were refused).
  auto fallback = [&](const std::string& failed) {
    const Fit pose = FitCameraPose(in);
    if (pose.alignment) return finish(*pose.alignment, failed + "; fell back to camera_pose");
    return finish(Identity(""), failed + "; " + pose.why_not + "; no world alignment (identity)");
  };
  switch (mode) {
    case WorldAlign::kNone: return finish(Identity(""), "requested");
    case WorldAlign::kCameras: {
      const Fit f = FitCameras(in);
      return f.alignment ? finish(*f.alignment, "requested") : fallback(f.why_not);
    }
    case WorldAlign::kTrajectory: {
      const Fit f = FitTrajectory(in);
      return f.alignment ? finish(*f.alignment, "requested") : fallback(f.why_not);
    }
    case WorldAlign::kFirstFrames: {
      const Fit f = FitFirstFrames(in, align_frames);
      return f.alignment ? finish(*f.alignment, fmt::format("requested (first {} frames)", align_frames))
                         : fallback(f.why_not);
    }
    case WorldAlign::kAuto: break;
  }
  if (in_gt_world) return finish(Identity(""), "auto: the prediction is in the GT world (it used the GT cameras)");
  const Fit cameras = FitCameras(in);
  if (cameras.alignment) return finish(*cameras.alignment, "auto: camera centres well conditioned");
  const Fit trajectory = FitTrajectory(in);
  if (trajectory.alignment)
    return finish(*trajectory.alignment, "auto: " + cameras.why_not + "; track well conditioned");
  return fallback("auto: " + cameras.why_not + "; " + trajectory.why_not);
}

}  // namespace paw4d::eval
