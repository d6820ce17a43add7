// Initialisation of the motion stage from masks and depth (see initialisation.h).
#include "reconstruct/initialisation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

#include "core/errors.h"
#include "reconstruct/soft_raster.h"

namespace paw4d::recon {

ShapePreset ShapePreset::Parse(const std::string& text) {
  if (text.empty()) throw UsageError("--preset", "the preset must not be empty", "use auto, mean or a preset name");
  ShapePreset p;
  if (text == "auto") p.kind = Kind::kAuto;
  else if (text == "mean") p.kind = Kind::kMean;
  else p.kind = Kind::kNamed, p.name = text;
  return p;
}
std::string ShapePreset::ToString() const {
  return kind == Kind::kAuto ? "auto" : kind == Kind::kMean ? "mean" : name;
}

Eigen::VectorXd InitialBetas(const model::ArticulatedModel& model, const ShapePreset& preset, const std::string& species,
                             const Eigen::VectorXd& pose_prior_betas, std::string* source) {
  Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());
  *source = "model mean";
  if (preset.kind == ShapePreset::Kind::kAuto) {
    if (model.presets.count(species)) {
      betas = model.presets.at(species), *source = "preset " + species;
    } else if (pose_prior_betas.size() == betas.size()) {
      betas = pose_prior_betas, *source = "pose prior betas";
    }
  } else if (preset.kind == ShapePreset::Kind::kNamed) {
    betas = model.Preset(preset.name);
    *source = "preset " + preset.name;
  }
  return betas;
}

Vec3d ModelCentre(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, double scale, Vec3d* half_extent,
                  Vec3d* root) {
  FrameParams p;
  p.pose = MatX3d::Zero(model.num_joints(), 3);
  p.translation.setZero();
  const model::ModelOutput o = PoseModel(model, betas, scale, p);
  const Vec3d lo = o.vertices.colwise().minCoeff().transpose(), hi = o.vertices.colwise().maxCoeff().transpose();
  if (half_extent) *half_extent = 0.5 * (hi - lo);
  if (root) *root = o.joints.row(0).transpose();
  return 0.5 * (lo + hi);
}

namespace {
// The angle in (−π, π] (radians).
double WrapAngle(double angle) {
  const double a = std::remainder(angle, 2 * std::numbers::pi);  // [−π, π]
  return a <= -std::numbers::pi ? a + 2 * std::numbers::pi : a;
}
}  // namespace

double DepthConsistentIoU(const std::vector<uint8_t>& coverage, const std::vector<double>& rendered_depth,
                          const std::vector<uint8_t>& mask, const std::vector<double>& observed_depth,
                          double depth_tolerance) {
  const bool with_depth = !observed_depth.empty();
  if (coverage.size() != mask.size() || rendered_depth.size() != mask.size() ||
      (with_depth && observed_depth.size() != mask.size()))
    throw ValueError("", fmt::format("DepthConsistentIoU: sizes differ (coverage {}, rendered depth {}, mask {}, observed depth {})",
                                     coverage.size(), rendered_depth.size(), mask.size(), observed_depth.size()),
                     "");
  int64_t shared = 0, either = 0;
  for (size_t q = 0; q < mask.size(); ++q) {
    const bool a = coverage[q] != 0, b = mask[q] != 0;
    either += a || b;
    if (!(a && b)) continue;
    const double z_obs = with_depth ? observed_depth[q] : 0.0;
    // Unknown observed depth (0, NaN) cannot contradict the candidate.
    const bool known = z_obs > 0 && std::isfinite(z_obs);
    shared += !known || std::abs(rendered_depth[q] - z_obs) <= depth_tolerance;
  }
  return either ? static_cast<double>(shared) / static_cast<double>(either) : 0.0;
}

std::vector<FrameParams> TurnedEndToEnd(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                        double scale, const std::vector<FrameParams>& init) {
  Vec3d root;
  const Vec3d centre = ModelCentre(model, betas, scale, nullptr, &root);
  const Mat3d half_turn = model::AxisAngleToMatrix(Vec3d(0, 0, std::numbers::pi));
  std::vector<FrameParams> turned = init;
  for (FrameParams& p : turned) {
    // A rest point x sits at t + root + R (x − root): keep the centre's place under R' = Rz(π) R.
    const Mat3d r = model::AxisAngleToMatrix(p.pose.row(0).transpose());
    const Mat3d r_turned = half_turn * r;
    p.pose.row(0) = model::MatrixToAxisAngle(r_turned).transpose();  // angle in [0, π]
    p.translation += (r - r_turned) * (centre - root);
  }
  return turned;
}

TravelDirection TravelAlongHeading(const std::vector<FrameParams>& frames) {
  TravelDirection travel;
  const size_t t_count = frames.size();
  auto horizontal = [](const Vec3d& v) { return Eigen::Vector2d(v.x(), v.y()); };
  for (size_t t = 0; t + 1 < t_count; ++t)
    travel.path_length += horizontal(frames[t + 1].translation - frames[t].translation).norm();
  double along = 0, speed = 0;
  for (size_t t = 1; t + 1 < t_count; ++t) {
    const Eigen::Vector2d v = 0.5 * horizontal(frames[t + 1].translation - frames[t - 1].translation);
    const Vec3d forward = model::AxisAngleToMatrix(frames[t].pose.row(0).transpose()).col(0);
    const Eigen::Vector2d f = horizontal(forward);
    if (f.norm() > 0) along += v.dot(f.normalized());
    speed += v.norm();
  }
  travel.agreement = speed > 0 ? along / speed : 0.0;
  return travel;
}

EndChoice ChooseEnd(double loss_initial, bool diverged_initial, const TravelDirection& travel_initial,
                    double loss_turned, bool diverged_turned, const TravelDirection& travel_turned,
                    double body_length, bool travel_decides) {
  if (diverged_initial || diverged_turned) return {!diverged_turned && diverged_initial, "divergence"};
  auto decisive = [&](const TravelDirection& d) {
    return d.path_length >= kTravelMinBodyLengths * body_length && std::abs(d.agreement) >= kTravelMinAgreement;
  };
  if (travel_decides && decisive(travel_initial) && decisive(travel_turned) &&
      travel_initial.agreement * travel_turned.agreement < 0)
    return {travel_turned.agreement > 0, "direction of travel"};
  return {loss_turned < loss_initial, "loss"};
}

std::vector<FrameParams> InitialiseFromMasks(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                             const std::vector<FrameObservation>& frames, int num_yaws, double scale) {
  const int t_count = static_cast<int>(frames.size());
  num_yaws = std::max(1, num_yaws);
  Vec3d half, root;
  const Vec3d centre = ModelCentre(model, betas, scale, &half, &root);
  // Relative to the model's length, so that the choice does not depend on the fit world's scale.
  const double depth_tolerance = kHeadingDepthTolerance * 2.0 * half.maxCoeff();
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
      // In (−π, π]: an axis-angle's tilt and roll respond to a step by sin(|θ|/2)/(|θ|/2) (0.14 at
      // 315°), so a root rotation stored as 315° instead of −45° can hardly tilt.
      const double yaw = WrapAngle(2 * std::numbers::pi * y / num_yaws);
      p.pose(0, 2) = yaw;
      const Mat3d r = model::AxisAngleToMatrix(Vec3d(0, 0, yaw));
      p.translation = target - root - r * (centre - root);
      const model::ModelOutput body = PoseModel(model, betas, scale, p);
      const MatX3d vc = (body.vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
      renderer.Render(vc, &buf);
      score[t][y] = DepthConsistentIoU(buf.coverage, buf.depth, o.mask_binary, o.depth, depth_tolerance);
      cand[t][y] = p;
    }
  }
  // Viterbi: maximise Σ IoU − λ·|Δheading|/π. λ = 1 (was 0.3): with heading candidates fixed
  // relative to the view (prior_world.h) the dev set's bear switched 90° between candidates for 9
  // frames at 0.3 (per-frame silhouettes of walking legs are ambiguous) and kept one heading at 1.
  const double lambda = 1.0;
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
  // Every heading stays in (−π, π] (no unwrapping across frames): the temporal terms compare
  // rotation matrices, so a jump from π to −π between frames costs nothing there.
  return out;
}

}  // namespace paw4d::recon
