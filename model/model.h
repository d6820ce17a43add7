#pragma once
// paw4d::model: a SMAL-format articulated model (docs/formats/model.md), linear blend skinning
// (LBS) with analytic derivatives, and the built-in procedural quadruped (docs/model.md).
//
// Model frame (built-in model and SMAL/SMAL+): x forward (towards the nose), y left, z up.
// The built-in model is in metres and stands on z = 0 at zero pose; a converted SMAL file keeps
// the units of its source (SMAL+ body length ≈ 2.5 units). Callers scale with ModelParams::scale.
//
// LBS (SMPL/SMAL convention), for betas β (B), per-joint axis-angle θ_k (J×3), translation t and
// a uniform scale s:
//   v_shaped = v_template + shapedirs·β                         (3V, row 3v+c)
//   J_rest   = j_regressor·v_shaped                              (J×3, rest joints)
//   v_posed  = v_shaped + posedirs·vec(R_k − I, k = 1..J−1)      (optional pose blendshapes;
//              element 9(k−1) + 3r + c holds (R_k − I)(r, c), row-major as in SMPL)
//              + offsets                                         (optional instance offsets)
//   G_0 = [R_0 | J_0],  G_k = G_parent(k) · [R_k | J_k − J_parent(k)]   (world_from_bone_k)
//   u_i = Σ_k w_ik · (Rg_k · (v_posed_i − J_k) + tg_k)           (skinned vertex)
//   vertices_i = s · u_i + t,    joints_k = s · tg_k + t         (posed joint = bone origin)
// θ_0 is the global orientation (about the root rest joint J_0, as in SMAL); R_k = exp([θ_k]×).
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "core/fs.h"
#include "core/types.h"

namespace paw4d::model {

using SparseRowMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// The 35-joint SMAL layout (SMAL+, my_smpl_00781_4_all, AniMer, GenZoo): names by id and
// parents (parents[0] = -1). The 33-joint SMAL v1 layout is the first 33 of these.
inline constexpr int kSmalNumJoints = 35;
const std::vector<std::string>& Smal35JointNames();
const std::vector<int>& Smal35Parents();
// Joint ids of the 35-joint layout that callers commonly need.
namespace smal {
inline constexpr int kRoot = 0, kPelvis0 = 1, kSpine = 2, kSpine0 = 3, kSpine1 = 4, kSpine2 = 5, kSpine3 = 6;
inline constexpr int kLeftFrontLeg1 = 7, kLeftFrontFoot = 10, kRightFrontLeg1 = 11, kRightFrontFoot = 14;
inline constexpr int kNeck = 15, kHead = 16;
inline constexpr int kLeftHindLeg1 = 17, kLeftHindFoot = 20, kRightHindLeg1 = 21, kRightHindFoot = 24;
inline constexpr int kTail1 = 25, kTail7 = 31, kMouth = 32, kLeftEar = 33, kRightEar = 34;
// Leg chains: {leg1, leg2, leg3, foot} for LF, RF, LH, RH.
inline constexpr int kLegChains[4][4] = {{7, 8, 9, 10}, {11, 12, 13, 14}, {17, 18, 19, 20}, {21, 22, 23, 24}};
}  // namespace smal

struct ArticulatedModel {
  MatX3d v_template;            // V×3 rest vertices, model frame
  MatX3i faces;                 // F×3, 0-based, counter-clockwise seen from outside
  MatXd shapedirs;              // 3V×B; row 3v+c, column b: d v_template(v, c) / d β_b
  MatXd posedirs;               // 3V×9(J−1) pose blendshapes, or 0×0 when the model has none
  SparseRowMat j_regressor;     // J×V; J_rest = j_regressor · v_shaped
  SparseRowMat weights;         // V×J skinning weights, rows sum to 1
  std::vector<int> parents;     // J; parents[0] = -1, parents[k] < k
  std::vector<std::string> joint_names;  // J
  std::vector<std::string> shape_names;  // B
  std::map<std::string, Eigen::VectorXd> presets;  // named shape vectors (each size B), optional
  std::string units = "metres";  // "metres" for the built-in model; converted files: as source
  std::string source;            // free text: "paw4d built-in quadruped v1", "smal_plus.pkl", ...

  int num_vertices() const { return static_cast<int>(v_template.rows()); }
  int num_faces() const { return static_cast<int>(faces.rows()); }
  int num_joints() const { return static_cast<int>(parents.size()); }
  int num_betas() const { return static_cast<int>(shapedirs.cols()); }
  bool has_posedirs() const { return posedirs.size() > 0; }
  // Index of a joint / shape direction by name, -1 when absent.
  int JointIndex(const std::string& name) const;
  int ShapeIndex(const std::string& name) const;
  // The preset's shape vector; throws ValueError listing the available presets when unknown.
  const Eigen::VectorXd& Preset(const std::string& name) const;

  // Throws ValueError (naming `context`) when sizes, indices, parents, weights or values are
  // inconsistent; LoadModel calls it (with FormatError) and SaveModel calls it before writing.
  void Validate(const std::string& context = "model") const;
};

// Reads / writes the npz format of docs/formats/model.md. LoadModel validates keys, shapes,
// finiteness, faces, parents (root -1, parent < child) and weight rows (sum 1 ± 1e-3), and throws
// FormatError naming the file otherwise. Accepts any J ≥ 1 (33, 35, 36, ...) and any B ≥ 0.
ArticulatedModel LoadModel(const fs::path& npz_path);
void SaveModel(const fs::path& npz_path, const ArticulatedModel& model);

// Pose and shape of one instance. Shorter `betas` are zero-padded to B (empty = mean shape);
// an empty `pose` means zero pose. Longer betas or a pose of the wrong row count are ValueErrors.
struct ModelParams {
  Eigen::VectorXd betas;            // ≤ B shape coefficients
  MatX3d pose;                      // J×3 axis-angle (radians); row 0 = global orientation
  Vec3d translation = Vec3d::Zero();  // model units, added after scaling
  double scale = 1.0;               // uniform scale about the model origin
  // Optional V×3 per-vertex offsets of an instance-specific shape (model units, rest frame),
  // added to v_posed after the joint regression: joints do not move, the posed offset is
  // s·Σ_k w_ik·Rg_k·offset_i. Empty = none. Fixed data, not a parameter: PackParams ignores it.
  MatX3d offsets;

  // Zero pose, mean shape for `model` (pose sized J×3, betas sized B).
  static ModelParams Zero(const ArticulatedModel& model);
};

// Axis-angle → rotation matrix (Rodrigues) and its derivatives dR/dθ_c (c = 0,1,2), accurate
// for all angles including 0.
Mat3d AxisAngleToMatrix(const Vec3d& axis_angle);
void AxisAngleToMatrixJacobian(const Vec3d& axis_angle, Mat3d* rotation, Mat3d d_rotation[3]);
// Rotation matrix → axis-angle in [0, π] (for importers that get rotation matrices).
Vec3d MatrixToAxisAngle(const Mat3d& rotation);

// Forward pass. The public members are the outputs; the rest is kept for Backward.
struct ModelOutput {
  MatX3d vertices;   // V×3 posed vertices: s·u + t
  MatX3d joints;     // J×3 posed joint positions: s·tg + t
  MatX3d rest_joints;  // J×3 J_rest for these betas (unposed, unscaled, untranslated)
  MatX3d v_shaped;     // V×3 v_template + shapedirs·β
  MatX3d v_posed;      // V×3 after pose blendshapes (== v_shaped without posedirs)
  std::vector<Mat3d> local_rotations;     // R_k
  std::vector<Mat3d> global_rotations;    // Rg_k
  std::vector<Vec3d> global_translations; // tg_k (unscaled)
  Eigen::VectorXd betas;                  // the padded betas used (size B)
  MatX3d pose;                            // J×3 the axis-angle pose used
  double scale = 1.0;
  Vec3d translation = Vec3d::Zero();
};
ModelOutput Forward(const ArticulatedModel& model, const ModelParams& params);

// Gradient of a scalar loss L with respect to the parameters (same shapes as ModelParams).
struct ModelGradient {
  Eigen::VectorXd betas;     // B
  MatX3d pose;               // J×3 (row 0 = global orientation)
  Vec3d translation = Vec3d::Zero();
  double scale = 0.0;
};
// Vector-Jacobian product: given dL/dvertices (V×3, or empty = 0) and dL/djoints (J×3, or
// empty = 0) at the output of Forward(model, params) == `forward`, returns dL/dparams.
// Cost ≈ one forward pass plus shapedirsᵀ (3V×B).
ModelGradient Backward(const ArticulatedModel& model, const ModelOutput& forward, const MatX3d& d_vertices,
                       const MatX3d& d_joints);

// Flat parameter vector for generic optimisers: [betas (B), pose (3J, row-major), translation
// (3), scale (1)], size B + 3J + 4.
int NumParams(const ArticulatedModel& model);
Eigen::VectorXd PackParams(const ArticulatedModel& model, const ModelParams& params);
ModelParams UnpackParams(const ArticulatedModel& model, const Eigen::VectorXd& flat);
Eigen::VectorXd PackGradient(const ArticulatedModel& model, const ModelGradient& gradient);

// Dense Jacobians of selected posed vertices and joints with respect to the flat parameter
// vector: rows 3·i + c for vertex_ids[i] then 3·(n_v + j) + c for joint_ids[j]; columns as
// PackParams. Computed analytically by forward-mode differentiation; cost O((n_v·4 + n_j)·J·P)
// for P = NumParams: meant for keypoints and small vertex subsets.
MatXd Jacobian(const ArticulatedModel& model, const ModelOutput& forward, const std::vector<int>& vertex_ids,
               const std::vector<int>& joint_ids);

// ---- The built-in procedural quadruped (docs/model.md) -----------------------------------
// Deterministic: bit-identical on every call (single-threaded, fixed order). 35-joint SMAL
// layout and names; metres, x forward, y left, z up, standing on z = 0 at zero pose and
// betas = 0 (a medium dog, shoulder height 0.62 m); closed 2-manifold genus-0 mesh of 4257
// vertices; top-4 skinning weights; the shape directions of kQuadrupedShapeNames (what one unit
// does: docs/model.md; presets use values in about [-5, 5]); presets "dog", "fox", "puma",
// "bear", "horse"; no posedirs. Takes ≈ 1.5 s of CPU time: build it once and share it.
inline constexpr const char* kQuadrupedShapeNames[] = {
    "body_length", "leg_length", "girth", "neck_length", "head_size",
    "snout_length", "ear_size", "tail_length", "overall_size", "chest_depth"};
ArticulatedModel BuildQuadrupedModel();
// The designed rest skeleton of the built-in model (35×3, metres, betas = 0), which the model's
// regressor reproduces: j_regressor · v_template == QuadrupedRestJoints() to 1e-9.
MatX3d QuadrupedRestJoints();

}  // namespace paw4d::model
