#pragma once
// The simulated AniMer+-like pose prior of `paw4d-gen priors` (docs/generator.md, "priors", and
// docs/formats/priors.md, kind `pose_init`). A SIMULATION from the dataset's ground truth, not the
// output of AniMer+ or any other estimator:
//   1. inverse kinematics of the built-in model (model/model.h) onto the sequence's GT joints
//      through the documented joint map (model/joint_map.h): Levenberg–Marquardt on the model's
//      analytic joint Jacobian (model::Jacobian), per-frame pose and translation, one shape
//      (betas) for the sequence;
//   2. the pose moved into each frame's own GT camera frame (what a single-frame estimator gives);
//   3. seeded estimator-like errors (sizes in PriorSimParams, growing with --level): joint-angle
//      noise, root-orientation noise, a per-frame depth error along the viewing ray, occasional
//      left/right leg swaps and front/back flipped frames.
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/types.h"
#include "model/model.h"

namespace paw4d::gen {

struct PriorSimParams;

// The model fitted to GT joints, in the dataset's world (metres).
struct JointFit {
  Eigen::VectorXd betas;            // B, one shape for the sequence
  std::vector<MatX3d> pose;         // per frame J×3 axis-angle (row 0 = global orientation, world)
  std::vector<Vec3d> translation;   // per frame model translation (world, scale 1)
  std::vector<double> rms_m;        // per frame RMS distance of the mapped joints to the GT's (m)
  double RmsOverFrames() const;     // sqrt of the mean of rms_m² (m)
  double MaxFrameRms() const;       // max of rms_m (m)
};

struct JointFitOptions {
  int frame_iterations = 100;      // LM iterations per frame and round (at most: it stops when converged)
  int shape_rounds = 3;            // alternations pose ↔ betas (0: betas stay the initial ones)
  double pose_regulariser = 1e-3;  // weight (m / rad) of θ_k, k ≥ 1, pulling unconstrained
                                   //   rotations (twists, leaves such as paws and ears) to rest
  double shape_regulariser = 1e-2; // weight (m per unit) of β − β_init (1e-3 lets the betas that move no
                                   //   joint wander: up to 30 units on the dev animals for 0.4 mm less)
  void Check() const;              // ValueError naming the field
};

// Fits `model` (scale 1) to `gt_joints` (per frame, world, rows = the GT layout) on the pairs
// (model joint, GT joint) of `pairs`, starting from `initial_betas`. Frame 0 starts from the
// rigid (Kabsch) placement of the rest pose, every later frame from the previous frame's
// articulation placed rigidly the same way.
// ValueError for no pairs, fewer than 3 pairs, or non-finite joints (naming the frame).
JointFit FitModelToJoints(const model::ArticulatedModel& model, const std::vector<MatX3d>& gt_joints,
                          const std::vector<std::pair<int, int>>& pairs, const Eigen::VectorXd& initial_betas,
                          const JointFitOptions& options = {});

// A pose prior in each frame's own OpenCV camera frame, as docs/formats/priors.md `pose_init`
// stores it: vertices_in_camera = Forward(betas, pose) + transl (model scale 1, metres).
struct CameraPosePrior {
  Eigen::VectorXd betas;
  std::vector<MatX3d> pose;         // J×3, row 0 = orientation in the camera frame
  std::vector<Vec3d> transl;        // camera frame, metres
  std::vector<std::string> events;  // per frame "ok" | "legs_swapped" | "flipped" | "legs_swapped+flipped"
};

// The world fit expressed in each frame's camera (`cameras`: world_from_camera per frame).
CameraPosePrior ToCameraFrames(const model::ArticulatedModel& model, const JointFit& fit, const CameraSequence& cameras);

// Estimator-like errors (PriorSimParams pose_*): per joint k ≥ 1 θ_k ← log(exp(θ_k)·exp(ω)),
// ω ~ N(0, σ² I₃) (σ = pose_rotation_deg); the root likewise with pose_root_deg, in the camera
// frame; the root joint's camera-frame position scaled along its viewing ray by
// exp(pose_depth_error·n); with probability pose_swap_rate the left and right legs exchange
// their (mirrored) rotations; with pose_flip_rate the animal is turned by π about the model's up
// axis (a front/back confusion). Seeded draws in a fixed order per frame (determinism by seed).
CameraPosePrior SimulatePoseErrors(const model::ArticulatedModel& model, const CameraPosePrior& exact,
                                   const PriorSimParams& params, uint64_t seed);

// The left/right mirror of a joint rotation about the model's sagittal plane (y → −y):
// axis-angle (x, y, z) → (−x, y, −z).
Vec3d MirrorLeftRight(const Vec3d& axis_angle);

}  // namespace paw4d::gen
