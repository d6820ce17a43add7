// The simulated pose prior (see prior_pose.h and docs/generator.md, section "priors").
#include "dataset_gen/prior_pose.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Cholesky>

#include "core/errors.h"
#include "core/option_checks.h"
#include "core/random.h"
#include "dataset_gen/prior_sim.h"
#include "geometry/similarity.h"

namespace paw4d::gen {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Normal draws from the toolkit's portable SplitMix64 stream (Box–Muller; 1 − U avoids log 0).
class NormalStream {
 public:
  explicit NormalStream(uint64_t seed) : stream_(seed) {}
  double Uniform() { return stream_.Uniform(); }
  double Normal() {
    const double u1 = 1.0 - stream_.Uniform(), u2 = stream_.Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  Vec3d Normal3() {
    const double x = Normal(), y = Normal();
    return Vec3d(x, y, Normal());
  }

 private:
  SplitMix64 stream_;
};

// Joint rows of the mapped pairs: model side and GT side.
struct MappedRows {
  std::vector<int> model_ids, gt_ids;
};

MappedRows SplitPairs(const std::vector<std::pair<int, int>>& pairs) {
  MappedRows m;
  for (auto [p, g] : pairs) m.model_ids.push_back(p), m.gt_ids.push_back(g);
  return m;
}

model::ModelOutput Pose(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const MatX3d& pose,
                        const Vec3d& translation) {
  model::ModelParams p = model::ModelParams::Zero(model);
  p.betas = betas;
  p.pose = pose;
  p.translation = translation;
  return model::Forward(model, p);
}

// Mapped-joint residuals (model − GT), 3N, row 3i + c.
Eigen::VectorXd JointResiduals(const model::ModelOutput& out, const MatX3d& gt, const MappedRows& rows) {
  Eigen::VectorXd r(3 * rows.model_ids.size());
  for (size_t i = 0; i < rows.model_ids.size(); ++i)
    r.segment<3>(3 * static_cast<Eigen::Index>(i)) =
        (out.joints.row(rows.model_ids[i]) - gt.row(rows.gt_ids[i])).transpose();
  return r;
}

double Rms(const Eigen::VectorXd& joint_residuals) {
  return std::sqrt(joint_residuals.squaredNorm() / std::max<Eigen::Index>(1, joint_residuals.size() / 3));
}

// Regularised cost of one frame: ‖r‖² + λ² Σ_{k≥1} ‖θ_k‖².
double FrameCost(const Eigen::VectorXd& r, const MatX3d& pose, double lambda) {
  return r.squaredNorm() + lambda * lambda * pose.bottomRows(pose.rows() - 1).squaredNorm();
}

// Levenberg–Marquardt on one frame's pose (3J) and translation (3), betas fixed.
void FitFrame(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const MatX3d& gt,
              const MappedRows& rows, int iterations, double lambda, MatX3d* pose, Vec3d* translation) {
  const int nj = model.num_joints(), nb = model.num_betas(), n = 3 * nj + 3;
  model::ModelOutput out = Pose(model, betas, *pose, *translation);
  Eigen::VectorXd r = JointResiduals(out, gt, rows);
  double cost = FrameCost(r, *pose, lambda), mu = 1e-3;
  for (int it = 0; it < iterations; ++it) {
    const MatXd jac = model::Jacobian(model, out, {}, rows.model_ids).middleCols(nb, n);  // [pose | translation]
    MatXd a = jac.transpose() * jac;
    Eigen::VectorXd g = jac.transpose() * r;
    for (int k = 3; k < 3 * nj; ++k) {  // θ_k, k ≥ 1 (row-major pose: joint k at 3k..3k+2)
      a(k, k) += lambda * lambda;
      g(k) += lambda * lambda * (*pose)(k / 3, k % 3);
    }
    bool improved = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      MatXd damped = a;
      damped.diagonal() += mu * (a.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd step = damped.ldlt().solve(-g);
      MatX3d trial_pose = *pose;
      for (int k = 0; k < 3 * nj; ++k) trial_pose(k / 3, k % 3) += step(k);
      const Vec3d trial_translation = *translation + step.tail<3>();
      const model::ModelOutput trial = Pose(model, betas, trial_pose, trial_translation);
      const Eigen::VectorXd trial_r = JointResiduals(trial, gt, rows);
      const double trial_cost = FrameCost(trial_r, trial_pose, lambda);
      if (trial_cost < cost) {
        improved = true;
        const double gain = cost - trial_cost;
        *pose = trial_pose, *translation = trial_translation, out = trial, r = trial_r;
        cost = trial_cost;
        mu = std::max(mu / 3, 1e-9);
        if (gain < 1e-14 * std::max(cost, 1e-12)) return;
      } else {
        mu *= 4;
      }
    }
    if (!improved) return;  // converged: no damping gives a decrease
  }
}

// Levenberg–Marquardt on the sequence's betas, every frame's pose and translation fixed.
void FitBetas(const model::ArticulatedModel& model, const std::vector<MatX3d>& gt, const MappedRows& rows,
              const JointFit& fit, const Eigen::VectorXd& initial_betas, double lambda, int iterations,
              Eigen::VectorXd* betas) {
  const int nb = model.num_betas();
  if (nb == 0) return;
  auto evaluate = [&](const Eigen::VectorXd& b, MatXd* jtj, Eigen::VectorXd* jtr) {
    double cost = lambda * lambda * (b - initial_betas).squaredNorm();
    if (jtj) *jtj = lambda * lambda * MatXd::Identity(nb, nb), *jtr = lambda * lambda * (b - initial_betas);
    for (size_t t = 0; t < gt.size(); ++t) {
      const model::ModelOutput out = Pose(model, b, fit.pose[t], fit.translation[t]);
      const Eigen::VectorXd r = JointResiduals(out, gt[t], rows);
      cost += r.squaredNorm();
      if (jtj) {
        const MatXd jac = model::Jacobian(model, out, {}, rows.model_ids).leftCols(nb);
        *jtj += jac.transpose() * jac;
        *jtr += jac.transpose() * r;
      }
    }
    return cost;
  };
  double mu = 1e-3;
  MatXd a;
  Eigen::VectorXd g;
  double cost = evaluate(*betas, &a, &g);
  for (int it = 0; it < iterations; ++it) {
    bool improved = false;
    for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
      MatXd damped = a;
      damped.diagonal() += mu * (a.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd trial = *betas + damped.ldlt().solve(-g);
      const double trial_cost = evaluate(trial, nullptr, nullptr);
      if (trial_cost < cost) {
        improved = true, *betas = trial, mu = std::max(mu / 3, 1e-9);
        cost = evaluate(*betas, &a, &g);
      } else {
        mu *= 4;
      }
    }
    if (!improved) return;
  }
}

// The articulation `pose` (rows k ≥ 1) placed rigidly (Kabsch, no scale) on the GT joints: its
// root orientation and translation replaced by the best rigid fit of its posed joints. The start
// of every frame: frame 0 with the rest articulation, later frames with the previous frame's.
void RigidStart(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const MatX3d& gt,
                const MappedRows& rows, MatX3d* pose, Vec3d* translation) {
  const model::ModelOutput posed = Pose(model, betas, *pose, *translation);
  MatX3d src(rows.model_ids.size(), 3), dst(rows.model_ids.size(), 3);
  for (size_t i = 0; i < rows.model_ids.size(); ++i) {
    src.row(static_cast<Eigen::Index>(i)) = posed.joints.row(rows.model_ids[i]);
    dst.row(static_cast<Eigen::Index>(i)) = gt.row(rows.gt_ids[i]);
  }
  const geometry::Similarity s = geometry::Umeyama(src, dst, geometry::AlignMode::kSe3);
  // joints = R0 (x − J0) + J0 + t about the rest root J0; after x' = R_s x + t_s: R0' = R_s R0 and
  // t' = R_s (J0 + t) + t_s − J0 (J0 = the posed root joint minus t).
  const Vec3d root = posed.joints.row(0).transpose() - *translation;
  pose->row(0) = model::MatrixToAxisAngle(s.rotation * model::AxisAngleToMatrix(pose->row(0).transpose())).transpose();
  *translation = s.rotation * (root + *translation) + s.translation - root;
}

void CheckJoints(const std::vector<MatX3d>& gt, const MappedRows& rows) {
  for (size_t t = 0; t < gt.size(); ++t) {
    for (int g : rows.gt_ids)
      if (g >= gt[t].rows())
        throw ValueError("", fmt::format("frame {}: GT joint {} requested, the frame has {}", t, g, gt[t].rows()), "");
    if (!gt[t].allFinite()) throw ValueError("", fmt::format("frame {}: non-finite GT joint position", t), "");
  }
}

}  // namespace

double JointFit::RmsOverFrames() const {
  double sum = 0;
  for (double r : rms_m) sum += r * r;
  return rms_m.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(rms_m.size()));
}

double JointFit::MaxFrameRms() const { return rms_m.empty() ? 0.0 : *std::max_element(rms_m.begin(), rms_m.end()); }

JointFit FitModelToJoints(const model::ArticulatedModel& model, const std::vector<MatX3d>& gt_joints,
                          const std::vector<std::pair<int, int>>& pairs, const Eigen::VectorXd& initial_betas,
                          const JointFitOptions& options) {
  options.Check();
  if (pairs.size() < 3)
    throw ValueError("", fmt::format("{} mapped joint(s): fitting the model needs at least 3", pairs.size()),
                     "the dataset's joints must use the SMAL-35 names of the built-in animals");
  if (gt_joints.empty()) throw ValueError("", "no frames to fit", "");
  const MappedRows rows = SplitPairs(pairs);
  CheckJoints(gt_joints, rows);
  const size_t frames = gt_joints.size();
  JointFit fit;
  fit.betas = Eigen::VectorXd::Zero(model.num_betas());
  fit.betas.head(std::min<Eigen::Index>(initial_betas.size(), fit.betas.size())) =
      initial_betas.head(std::min<Eigen::Index>(initial_betas.size(), fit.betas.size()));
  const Eigen::VectorXd betas0 = fit.betas;
  fit.pose.assign(frames, MatX3d::Zero(model.num_joints(), 3));
  fit.translation.assign(frames, Vec3d::Zero());
  for (int round = 0; round <= options.shape_rounds; ++round) {
    for (size_t t = 0; t < frames; ++t) {
      int iterations = options.frame_iterations;
      if (round == 0) {  // first pass: the previous frame's articulation (frame 0: rest), placed rigidly
        if (t > 0) fit.pose[t] = fit.pose[t - 1], fit.translation[t] = fit.translation[t - 1];
        RigidStart(model, fit.betas, gt_joints[t], rows, &fit.pose[t], &fit.translation[t]);
        if (t == 0) iterations *= 3;
      }
      FitFrame(model, fit.betas, gt_joints[t], rows, iterations, options.pose_regulariser, &fit.pose[t],
               &fit.translation[t]);
    }
    if (round < options.shape_rounds)
      FitBetas(model, gt_joints, rows, fit, betas0, options.shape_regulariser, 10, &fit.betas);
  }
  fit.rms_m.resize(frames);
  for (size_t t = 0; t < frames; ++t)
    fit.rms_m[t] = Rms(JointResiduals(Pose(model, fit.betas, fit.pose[t], fit.translation[t]), gt_joints[t], rows));
  return fit;
}

CameraPosePrior ToCameraFrames(const model::ArticulatedModel& model, const JointFit& fit, const CameraSequence& cameras) {
  PAW4D_CHECK(cameras.frames.size() == fit.pose.size(), "{} cameras for {} fitted frames", cameras.frames.size(),
              fit.pose.size());
  // Forward rotates about the rest root joint J0 (scale 1): joints_0 = J0 + translation.
  const Vec3d root = Pose(model, fit.betas, MatX3d::Zero(model.num_joints(), 3), Vec3d::Zero()).joints.row(0).transpose();
  CameraPosePrior prior;
  prior.betas = fit.betas;
  for (size_t t = 0; t < fit.pose.size(); ++t) {
    const Isometry3d camera_from_world = cameras.frames[t].world_from_camera.inverse();
    MatX3d pose = fit.pose[t];
    pose.row(0) = model::MatrixToAxisAngle(camera_from_world.linear() *
                                           model::AxisAngleToMatrix(fit.pose[t].row(0).transpose()))
                      .transpose();
    prior.pose.push_back(pose);
    prior.transl.push_back(camera_from_world * Vec3d(root + fit.translation[t]) - root);
    prior.events.push_back("ok");
  }
  return prior;
}

Vec3d MirrorLeftRight(const Vec3d& a) { return Vec3d(-a.x(), a.y(), -a.z()); }

CameraPosePrior SimulatePoseErrors(const model::ArticulatedModel& model, const CameraPosePrior& exact,
                                   const PriorSimParams& p, uint64_t seed) {
  NormalStream rng(seed);
  const Vec3d root = Pose(model, exact.betas, MatX3d::Zero(model.num_joints(), 3), Vec3d::Zero()).joints.row(0).transpose();
  CameraPosePrior out = exact;
  const int nj = model.num_joints();
  const bool smal_legs = nj >= model::kSmalNumJoints;
  for (size_t t = 0; t < exact.pose.size(); ++t) {
    // Draws in a fixed order whatever the sizes (determinism by seed, independent of the parameters).
    const double swap = rng.Uniform(), flip = rng.Uniform(), depth = rng.Normal();
    const Vec3d root_noise = rng.Normal3();
    MatX3d pose = exact.pose[t];
    for (int k = 1; k < nj; ++k) {
      const Vec3d w = p.pose_rotation_deg * kDegToRad * rng.Normal3();
      pose.row(k) = model::MatrixToAxisAngle(model::AxisAngleToMatrix(pose.row(k).transpose()) *
                                             model::AxisAngleToMatrix(w))
                        .transpose();
    }
    std::string event;
    if (smal_legs && swap < p.pose_swap_rate) {  // left ↔ right legs, each rotation mirrored
      for (int pair = 0; pair < 2; ++pair) {
        const int* left = model::smal::kLegChains[2 * pair];
        const int* right = model::smal::kLegChains[2 * pair + 1];
        for (int i = 0; i < 4; ++i) {
          const Vec3d l = pose.row(left[i]).transpose(), r = pose.row(right[i]).transpose();
          pose.row(left[i]) = MirrorLeftRight(r).transpose();
          pose.row(right[i]) = MirrorLeftRight(l).transpose();
        }
      }
      event = "legs_swapped";
    }
    Mat3d r0 = model::AxisAngleToMatrix(pose.row(0).transpose());
    if (flip < p.pose_flip_rate) {  // front/back confusion: turned by π about the model's up axis
      r0 = r0 * Eigen::AngleAxisd(std::numbers::pi, Vec3d::UnitZ()).toRotationMatrix();
      event = event.empty() ? "flipped" : event + "+flipped";
    }
    r0 = model::AxisAngleToMatrix(p.pose_root_deg * kDegToRad * root_noise) * r0;  // camera frame
    pose.row(0) = model::MatrixToAxisAngle(r0).transpose();
    // Depth error: the root joint slides along its viewing ray (the image position is kept).
    const Vec3d root_in_camera = (root + exact.transl[t]) * std::exp(p.pose_depth_error * depth);
    out.pose[t] = pose;
    out.transl[t] = root_in_camera - root;
    out.events[t] = event.empty() ? "ok" : event;
  }
  return out;
}

void JointFitOptions::Check() const {
  RequireAtLeast("JointFitOptions.frame_iterations", frame_iterations, 0);
  RequireAtLeast("JointFitOptions.shape_rounds", shape_rounds, 0);
  RequireAtLeast("JointFitOptions.pose_regulariser", pose_regulariser, 0.0);
  RequireAtLeast("JointFitOptions.shape_regulariser", shape_regulariser, 0.0);
}

}  // namespace paw4d::gen
