// Fit world of non-metric priors (see prior_world.h).
#include "reconstruct/prior_world.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/log.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {
namespace {

// Background pixels of one frame usable as static scene: off the animal by 2 px, with a depth
// below 98 % of the frame's largest one (the far value of a prior, sky filled in).
std::vector<int> BackgroundPixels(const FrameObservation& obs, int max_count) {
  const Intrinsics& k = obs.camera.intrinsics;
  const int w = k.width, h = k.height;
  double far = 0;
  for (double z : obs.depth) far = std::max(far, z);
  std::vector<int> out;
  if (far <= 0) return out;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const int q = v * w + u;
      const double z = obs.depth[q];
      if (!(z > 0) || z >= 0.98 * far) continue;
      bool near_animal = false;
      for (int dv = -2; dv <= 2 && !near_animal; ++dv)
        for (int du = -2; du <= 2 && !near_animal; ++du) {
          const int uu = std::clamp(u + du, 0, w - 1), vv = std::clamp(v + dv, 0, h - 1);
          near_animal = obs.mask_binary[vv * w + uu] != 0;
        }
      if (!near_animal) out.push_back(q);
    }
  if (static_cast<int>(out.size()) > max_count) {  // evenly strided subsample
    std::vector<int> sub(max_count);
    for (int i = 0; i < max_count; ++i) sub[i] = out[static_cast<size_t>(i) * out.size() / max_count];
    out.swap(sub);
  }
  return out;
}

Vec3d PixelPoint(const FrameObservation& obs, int q, double depth_factor) {
  const int w = obs.camera.intrinsics.width;
  return obs.camera.Unproject(Vec2d(q % w, q / w), depth_factor * obs.depth[q]);
}

// Median relative disagreement of frame pairs' background under depth factor c (1 when fewer
// than a third of the samples land on usable pixels of the partner frame).
double ReprojectionCost(const SequenceInputs& in, const std::vector<std::pair<int, int>>& pairs,
                        const std::vector<std::vector<int>>& samples, double c) {
  std::vector<double> r;
  size_t tried = 0;
  for (size_t i = 0; i < pairs.size(); ++i) {
    const FrameObservation& a = in.frames[pairs[i].first];
    const FrameObservation& b = in.frames[pairs[i].second];
    const Intrinsics& kb = b.camera.intrinsics;
    double far_b = 0;
    for (double z : b.depth) far_b = std::max(far_b, z);
    for (int q : samples[i]) {
      ++tried;
      const Vec3d xb = b.camera.CameraFromWorld(PixelPoint(a, q, c));
      if (xb.z() <= 0) continue;
      const Vec2d p = b.camera.ProjectFromCamera(xb);
      const int u = static_cast<int>(std::lround(p.x())), v = static_cast<int>(std::lround(p.y()));
      if (u < 0 || v < 0 || u >= kb.width || v >= kb.height) continue;
      const int qb = v * kb.width + u;
      const double zb = b.depth[qb];
      if (!(zb > 0) || zb >= 0.98 * far_b || b.mask_binary[qb]) continue;
      r.push_back(std::abs(xb.z() - c * zb) / (c * zb));
    }
  }
  if (tried == 0 || r.size() * 3 < tried) return 1.0;
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  return std::min(1.0, r[r.size() / 2]);
}

// The animal's back-projected depth for the size alignment, robust to estimated depth: only
// depths within [0.75, 1.33] × the median under the mask (a dilated mask or blurred edges put
// background or far depth on the animal).
MatX3d AnimalPoints(const FrameObservation& obs) {
  const cv::Mat mask = ObservedMask(obs);
  cv::Mat depth = ObservedDepth(obs);
  std::vector<float> zs;
  for (int q = 0; q < depth.rows * depth.cols; ++q)
    if (mask.data[q] && depth.ptr<float>()[q] > 0) zs.push_back(depth.ptr<float>()[q]);
  if (zs.empty()) return MatX3d();
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const float median = zs[zs.size() / 2];
  for (int q = 0; q < depth.rows * depth.cols; ++q) {
    float& z = depth.ptr<float>()[q];
    if (z < 0.75f * median || z > 1.33f * median) z = 0;
  }
  return BackProjectDepth(depth, mask, obs.camera, 1);
}

// RMS distance of the model's vertices (mean pose, no offsets) from their centroid, metres.
double RmsRadius(const model::ArticulatedModel& model, const Eigen::VectorXd& betas) {
  model::ModelParams rest = model::ModelParams::Zero(model);
  rest.betas = betas;
  const MatX3d v = model::Forward(model, rest).vertices;
  return std::sqrt((v.rowwise() - v.colwise().mean()).rowwise().squaredNorm().mean());
}

// Rotation taking +Z onto `up` by the shortest arc.
Mat3d RotationFromZTo(const Vec3d& up) {
  return Eigen::Quaterniond::FromTwoVectors(Vec3d::UnitZ(), up.normalized()).toRotationMatrix();
}

// The fit world's heading: the reference camera's optical axis, projected on the ground, along
// +y (CanonicalHeading). The initialisation's heading candidates and the shape stage's starting
// rotations are fixed in the fit world's axes, so this puts them at the same place relative to
// the view in every world: without it the dataset's metric world (the generator's animals walk
// along +x) offers a candidate at the true heading that a moved world lacks, and the two fits
// differ (docs/reconstruction.md, "Estimated priors").
constexpr double kCanonicalViewYaw = std::numbers::pi / 2;

// Cameras and depth of in->frames from the input world into the fit world
// x_fit = Rᵀ·x_input / s, depth × depth_factor / s.
void ApplyFitWorld(SequenceInputs* in, double depth_factor) {
  const InputWorld& w = in->world;
  for (FrameObservation& obs : in->frames) {
    Isometry3d& wc = obs.camera.world_from_camera;
    const Vec3d t = w.rotation.transpose() * wc.translation() / w.scale;
    wc.linear() = w.rotation.transpose() * wc.linear();
    wc.translation() = t;
    const double f = depth_factor / w.scale;
    if (f != 1.0)
      for (double& z : obs.depth) z *= f;
  }
}

}  // namespace

Mat3d CanonicalHeading(const SequenceInputs& in, int frame, const Mat3d& up_rotation, Json* report) {
  const Vec3d axis = up_rotation.transpose() * in.frames[frame].camera.world_from_camera.linear().col(2);
  const double horizontal = std::hypot(axis.x(), axis.y());
  (*report)["reference_frame"] = frame;
  if (horizontal < 1e-6) {  // looking straight down: no heading to tell
    (*report)["yaw_rad"] = 0.0;
    (*report)["method"] = "none: the reference camera looks along the vertical";
    return Mat3d::Identity();
  }
  const double yaw = std::atan2(axis.y(), axis.x()) - kCanonicalViewYaw;
  (*report)["yaw_rad"] = yaw;
  (*report)["method"] = "reference camera's optical axis, projected on the ground, along +y of the fit world";
  return model::AxisAngleToMatrix(Vec3d(0, 0, yaw));
}

std::optional<Vec3d> EstimateGroundUp(const SequenceInputs& in, Json* report) {
  const int t_count = static_cast<int>(in.frames.size());
  const int per_frame = std::max(50, 20000 / std::max(1, t_count));
  std::vector<Vec3d> pts;
  Vec3d cam_mean = Vec3d::Zero();
  for (const FrameObservation& obs : in.frames) {
    cam_mean += obs.camera.center_in_world() / t_count;
    if (obs.depth.empty()) continue;
    for (int q : BackgroundPixels(obs, per_frame)) pts.push_back(PixelPoint(obs, q, 1.0));
  }
  (*report)["ground_points"] = pts.size();
  if (pts.size() < 300) {
    (*report)["ground"] = "too few background points";
    return std::nullopt;
  }
  // Trimmed plane fit: least squares (smallest eigenvector of the covariance), then refits on the
  // 70 % of points closest to the plane (terrain relief, bushes, the far value).
  std::vector<int> keep(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) keep[i] = static_cast<int>(i);
  Vec3d centre = Vec3d::Zero(), normal = Vec3d::UnitZ();
  double eig_ratio = 0;
  for (int round = 0; round < 4; ++round) {
    centre.setZero();
    for (int i : keep) centre += pts[i];
    centre /= static_cast<double>(keep.size());
    Mat3d cov = Mat3d::Zero();
    for (int i : keep) cov += (pts[i] - centre) * (pts[i] - centre).transpose();
    Eigen::SelfAdjointEigenSolver<Mat3d> es(cov);
    normal = es.eigenvectors().col(0);
    eig_ratio = es.eigenvalues()[0] / std::max(1e-300, es.eigenvalues()[1]);
    std::vector<std::pair<double, int>> d;
    for (size_t i = 0; i < pts.size(); ++i) d.push_back({std::abs(normal.dot(pts[i] - centre)), static_cast<int>(i)});
    std::sort(d.begin(), d.end());
    keep.clear();
    for (size_t i = 0; i < d.size() * 7 / 10; ++i) keep.push_back(d[i].second);
  }
  if (normal.dot(cam_mean - centre) < 0) normal = -normal;
  (*report)["ground_normal"] = {normal.x(), normal.y(), normal.z()};
  (*report)["ground_flatness"] = eig_ratio;  // smallest / middle eigenvalue of the inliers' covariance
  if (eig_ratio > 0.2) {
    (*report)["ground"] = "no dominant plane";
    return std::nullopt;
  }
  return normal;
}

std::optional<double> CalibrateDepthScale(const SequenceInputs& in, Json* report) {
  const int t_count = static_cast<int>(in.frames.size());
  if (t_count < 2 || !in.has_depth()) {
    (*report)["multi_view"] = "needs two frames with depth";
    return std::nullopt;
  }
  // Up to 8 pairs (t, t + T/3): the widest baselines a short clip offers.
  const int gap = std::max(1, t_count / 3);
  std::vector<std::pair<int, int>> pairs;
  std::vector<std::vector<int>> samples;
  const int step = std::max(1, (t_count - gap) / 8);
  for (int t = 0; t + gap < t_count && pairs.size() < 8; t += step) {
    pairs.push_back({t, t + gap});
    samples.push_back(BackgroundPixels(in.frames[t], 1500));
  }
  // Log grid over six decades around 1, then a golden-section refinement of the best cell.
  const int steps = 121;
  std::vector<double> costs(steps);
  int best = 0;
  for (int i = 0; i < steps; ++i) {
    costs[i] = ReprojectionCost(in, pairs, samples, std::pow(10.0, -3.0 + 6.0 * i / (steps - 1)));
    if (costs[i] < costs[best]) best = i;
  }
  std::vector<double> sorted = costs;
  std::sort(sorted.begin(), sorted.end());
  const double median_cost = sorted[steps / 2];
  double lo = std::log10(std::pow(10.0, -3.0 + 6.0 * std::max(0, best - 1) / (steps - 1)));
  double hi = std::log10(std::pow(10.0, -3.0 + 6.0 * std::min(steps - 1, best + 1) / (steps - 1)));
  const double g = (std::sqrt(5.0) - 1) / 2;
  for (int it = 0; it < 40; ++it) {
    const double a = hi - g * (hi - lo), b = lo + g * (hi - lo);
    if (ReprojectionCost(in, pairs, samples, std::pow(10.0, a)) < ReprojectionCost(in, pairs, samples, std::pow(10.0, b)))
      hi = b;
    else
      lo = a;
  }
  const double c = std::pow(10.0, 0.5 * (lo + hi));
  const double cost = ReprojectionCost(in, pairs, samples, c);
  // The minimum must be sharp: the cost ×/÷ 1.26 away (two grid steps) at least twice the best
  // one. A flat minimum cannot tell the scale: cameras at one height over a flat ground (an orbit,
  // a level follow) see one horizontal plane for every factor (the plane scaled about each
  // camera centre is the same plane), and the measured minimum is then anywhere on the flat part.
  constexpr int kSharpSteps = 2;
  const double flank = std::min(costs[std::max(0, best - kSharpSteps)], costs[std::min(steps - 1, best + kSharpSteps)]);
  (*report)["multi_view"] = {{"pairs", pairs.size()}, {"factor", c}, {"median_relative_disagreement", cost},
                             {"median_over_grid", median_cost}, {"flank_over_best", flank / std::max(1e-12, costs[best])}};
  if (best == 0 || best == steps - 1 || !(cost < 0.5 * median_cost) || cost > 0.2 || !(flank >= 2 * costs[best])) {
    (*report)["multi_view"]["accepted"] = false;
    return std::nullopt;
  }
  (*report)["multi_view"]["accepted"] = true;
  return c;
}

double ModelSizeScale(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const SequenceInputs& in,
                      int frame, const Mat3d& rotation, Json* report) {
  const FrameObservation& ref = in.frames[frame];
  const MatX3d points = AnimalPoints(ref);
  CheckReferenceGeometry(points, fmt::format("{} reference frame {} depth", in.name, frame), 50, 0);
  model::ModelParams rest = model::ModelParams::Zero(model);
  rest.betas = betas;
  const MatX3d v = model::Forward(model, rest).vertices;
  // The depth in the axes of the fit world (x_fit_axes = rotationᵀ·x): the multi-start
  // alignment's starting rotations are then the same relative to the scene in every world.
  const MatX3d points_f = points * rotation;
  // 1. Multi-start similarity ICP (both directions, all vertices): a rough scale s0.
  const RigidAlignment a = AlignMultiStart(v, points_f, true);
  // 2. In units of s0 (the data then has about the model's metric size, so the fit's step sizes
  //    hold), global pose and scale refined on the camera-facing vertices only, as the shape stage
  //    does for one partial view: both-direction Chamfer on all vertices shrinks the model into the
  //    seen side.
  const MatX3d points_n = points_f / a.scale;
  const model::ModelParams init = ApplySimilarityToParams(model, rest, 1.0, a.rotation, a.translation / a.scale);
  ShapeFitOptions fo;
  fo.iterations = 150;
  fo.fit_betas = fo.fit_pose = false;
  fo.use_view = true;
  fo.view_center = rotation.transpose() * ref.camera.center_in_world() / a.scale;
  const ShapeFitResult fit = FitModelToPoints(model, init, points_n, fo);
  const double scale = a.scale * fit.params.scale;
  (*report)["model_size"] = {{"frame", frame}, {"points", points.rows()}, {"icp_scale", a.scale},
                             {"icp_trimmed_chamfer", a.trimmed_chamfer}, {"scale", scale},
                             {"refined_chamfer_in_icp_units", fit.chamfer_after}};
  return scale;
}

double EstimateWorldScale(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const SequenceInputs& in,
                          int frame, const Mat3d& rotation, double animal_size, Json* report) {
  // 1. The preset model's size on the depth (mean pose, rigid + scale).
  const double s0 = ModelSizeScale(model, betas, in, frame, rotation, report);
  // 2. In the world of s0, the shape stage of the reference stage (betas, metric scale fixed)
  //    absorbs the pose and partial-view misfit that s0 left in the size: the RMS radius of its
  //    shape over the preset's corrects s0. The same stage on the dataset's metric depth gives the
  //    animal's true size over the preset's, so at level 0 the product is s · that ratio.
  SequenceInputs trial = in;
  trial.world.scale = s0;
  trial.world.rotation = rotation;
  ApplyFitWorld(&trial, 1.0);
  const FrameObservation& ref = trial.frames[frame];
  const ShapeResult shape = RunShapeStageOnDepth(model, betas, ObservedDepth(ref), ObservedMask(ref), ref.camera, 1,
                                                 ShapeStageOptions{}, fmt::format("{} reference frame {} depth", in.name, frame));
  const double rho = RmsRadius(model, shape.betas) / RmsRadius(model, betas);
  // 3. The animal is assumed `animal_size` times its preset.
  const double scale = s0 * rho / animal_size;
  (*report)["model_size_scale"] = s0;
  (*report)["shape_size_ratio"] = rho;
  (*report)["animal_size"] = animal_size;
  (*report)["scale"] = scale;
  return scale;
}

Json PrepareFitWorld(SequenceInputs* in, const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                     int reference_frame, double animal_size, bool equivariant) {
  Json rep = Json::object();
  double depth_factor = 1.0;
  // 1. Depth that does not share the cameras' scale: one factor per sequence.
  if (in->has_depth() && !in->depth_consistent) {
    Json cal = Json::object();
    if (const auto c = CalibrateDepthScale(*in, &cal)) {
      depth_factor = *c;
      cal["method"] = "multi-view background consistency under the cameras";
    } else if (in->cameras_metric) {
      Json unused;
      const Mat3d heading = CanonicalHeading(*in, reference_frame, Mat3d::Identity(), &unused);
      // The same size estimate as the world scale of priors (the preset's similarity refined by the
      // shape stage, over the assumed animal size): the similarity alone is 0.65–0.83 × the scale.
      depth_factor = 1.0 / EstimateWorldScale(model, betas, *in, reference_frame, heading, animal_size, &cal);
      cal["method"] = "size of the model on the reference frame, refined by the shape stage, over the assumed animal "
                      "size (the cameras cannot tell the scale)";
    } else {
      cal["method"] = "none: neither the cameras nor a metric model can tell it; the depth terms are off";
      for (FrameObservation& obs : in->frames) obs.depth.clear();
      in->uses_gt_depth = false;
      LogWarning("{}: depth and cameras of unknown relative scale: the depth is not used", in->name);
    }
    cal["factor"] = depth_factor;
    rep["depth_calibration"] = cal;
    in->sources["depth"]["calibration"] = cal;
    LogInfo("{}: depth calibrated to the cameras: x {:.5g} ({})", in->name, depth_factor, cal["method"].get<std::string>());
  }
  // 2. The fit world's up: the ground plane's normal in the (calibrated) depth. Prior cameras in
  //    their source's world need it; the dataset's Z-up cameras get it too when `equivariant`, so
  //    that a run on the same scene in a moved world sees the same fit world (with no ground plane
  //    found they keep their +Z, the prior cameras fall back to the mean image-up direction).
  if (!in->cameras_z_up || equivariant) {
    for (FrameObservation& obs : in->frames)  // the ground fit needs the calibrated depth
      for (double& z : obs.depth) z *= depth_factor;
    Json up_rep = Json::object();
    std::optional<Vec3d> up = in->has_depth() ? EstimateGroundUp(*in, &up_rep) : std::nullopt;
    if (up) {
      up_rep["method"] = "normal of the background depth's ground plane";
    } else if (in->cameras_z_up) {
      up = Vec3d::UnitZ();
      up_rep["method"] = "the cameras' +Z (no ground plane in the depth)";
    } else {  // the cameras' mean image-up direction (−y of the OpenCV camera)
      Vec3d m = Vec3d::Zero();
      for (const FrameObservation& obs : in->frames) m -= obs.camera.world_from_camera.linear().col(1);
      up = m.normalized();
      up_rep["method"] = "mean image-up direction of the cameras (no ground plane)";
    }
    in->world.rotation = RotationFromZTo(*up);
    rep["up"] = up_rep;
    for (FrameObservation& obs : in->frames)
      for (double& z : obs.depth) z /= depth_factor;
  }
  // 3. Every run (the dataset's cameras too): the heading of the fit world is the reference camera's.
  Json heading = Json::object();
  in->world.rotation = in->world.rotation * CanonicalHeading(*in, reference_frame, in->world.rotation, &heading);
  rep["heading"] = heading;
  // 4. The world scale: needed by prior cameras without a metric scale; estimated the same way for
  //    metric cameras when `equivariant` (the fit world is then the same for the scene in any world;
  //    the outputs go back into the input world, so a metric prediction stays metric).
  if (!in->cameras_metric || equivariant) {
    Json sc = Json::object();
    if (in->has_depth()) {
      // ModelSizeScale aligns in the input world: depth as calibrated.
      SequenceInputs scaled = *in;
      for (FrameObservation& obs : scaled.frames)
        for (double& z : obs.depth) z *= depth_factor;
      try {
        in->world.scale = EstimateWorldScale(model, betas, scaled, reference_frame, in->world.rotation, animal_size, &sc);
        sc["method"] = "size of the model on the reference frame's depth, refined by the shape stage, over the assumed animal size";
      } catch (const ValueError& e) {
        if (!in->cameras_metric) throw;
        in->world.scale = 1.0;  // metric cameras: the metres stay (the reference stage reports the depth's fault)
        sc["method"] = fmt::format("none: {} ({}); metric cameras keep metres", e.problem(), e.file());
      }
    } else if (!in->cameras_metric) {
      sc["method"] = "none (no depth): the prior's unit is taken as metres";
      LogWarning("{}: prior cameras of unknown scale and no depth: the world scale cannot be estimated", in->name);
    } else {
      sc["method"] = "none (no depth): metric cameras keep metres";
    }
    rep["world_scale"] = sc;
  }
  ApplyFitWorld(in, depth_factor);
  rep["input_world"] = in->world.ToJson();
  rep["depth_factor"] = depth_factor;
  rep["equivariant"] = equivariant;
  if (in->world.scale != 1.0 || !in->cameras_z_up)
    LogInfo("{}: fit world = input world / {:.5g}, rotated to the estimated ground normal", in->name, in->world.scale);
  PlacePoseInit(in, model);
  return rep;
}

}  // namespace paw4d::recon
