#pragma once
// A joint regressor learned from data: each target joint is a fixed sparse convex combination of
// a model's mesh vertices, J_j = Σ_i w_ji v_i with w_ji ≥ 0 and Σ_i w_ji = 1 (SMPL's
// J_regressor_h36m, SMAL/AniMer keypoint regressors). Used to write the built-in model's joints
// in the built-in animals' rig layout (docs/reconstruction.md, "Joints"; docs/metrics.md).
//
// Convexity matters: for any similarity x → s R x + t of the mesh, Σ_i w_i (s R v_i + t) =
// s R (Σ_i w_i v_i) + t exactly because Σ_i w_i = 1, so regressed joints move with the mesh
// (world alignment and PA-MPJPE see the same joints in any world); w ≥ 0 keeps every joint inside
// the convex hull of its support vertices.
//
// File format `paw4d.joint_regressor` (docs/formats/joint_regressor.md): JSON with the joints
// (name, vertex indices, weights), the fingerprint of the model mesh the weights were learned
// for, the training provenance and its errors. The regressor of the built-in quadruped is
// shipped in the repository (model/data/quadruped_joint_regressor.json) and compiled in.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/types.h"
#include "model/model.h"

namespace paw4d::model {

// What identifies the model mesh a regressor's vertex indices refer to.
struct MeshFingerprint {
  int num_vertices = 0;
  int num_faces = 0;
  std::string topology_sha256;       // SHA-256 of the faces (F×3 int32 little-endian, row-major)
  std::string rest_vertices_sha256;  // SHA-256 of the rest vertices (v_template) in units of 10 µm,
                                     // rounded to int64 (row-major): robust to last-bit noise
  bool operator==(const MeshFingerprint&) const = default;
};

MeshFingerprint FingerprintOf(const ArticulatedModel& model);

struct RegressedJoint {
  std::string name;
  std::vector<int> vertices;    // support: model vertex indices, unique, ascending
  std::vector<double> weights;  // same size, each ≥ 0, sum 1
};

struct JointRegressor {
  std::vector<RegressedJoint> joints;  // in the target layout's order
  MeshFingerprint mesh;                // of the model the weights were learned for
  std::string model_source;            // ArticulatedModel::source of that model (documentation)
  std::string target;                  // what the joints are (documentation)
  Json options = Json::object();       // the fit's options (support size, ridge, selection)
  Json training = Json::object();      // provenance: dataset, seed, sequences, frames, oracle, errors

  int num_joints() const { return static_cast<int>(joints.size()); }
  std::vector<std::string> JointNames() const;
  // J×3 joints of `vertices` (V×3, same frame as the result). ValueError when V differs from the
  // fingerprint's vertex count.
  MatX3d Apply(const MatX3d& vertices) const;
};

// Throws ValueError (naming `where`) unless every joint has a non-empty support of unique
// in-range indices, finite weights ≥ 0 summing to 1 within 1e-9, and a name.
void CheckJointRegressor(const JointRegressor& regressor, const std::string& where);

// Refuses (FormatError naming `source`) a regressor learned for another mesh than `model`'s: the
// vertex indices would point at other vertices. The message says to refit the regressor.
void RequireMatchingMesh(const JointRegressor& regressor, const ArticulatedModel& model, const std::string& source);

Json JointRegressorToJson(const JointRegressor& regressor, const std::string& tool_name);
// Parses and checks (format, version, every key; FormatError naming `file` and the key).
JointRegressor JointRegressorFromJson(const Json& json, const std::string& file);
void WriteJointRegressor(const fs::path& path, const JointRegressor& regressor, const std::string& tool_name);  // atomic
JointRegressor ReadJointRegressor(const fs::path& path);

// The regressor shipped for the built-in quadruped (BuildQuadrupedModel), from the JSON compiled
// into the library; kBuiltinJointRegressorName names it in messages and manifests.
inline constexpr const char* kBuiltinJointRegressorName = "model/data/quadruped_joint_regressor.json";
const JointRegressor& BuiltinJointRegressor();

// ---- Learning the weights -----------------------------------------------------------------
// One training frame: the model's posed vertices (V×3) and the target joints (J×3), same world.
struct JointTrainingFrame {
  MatX3d vertices;
  MatX3d joints;
};

struct JointRegressorFitOptions {
  int support = 32;    // K: candidate vertices per joint (smallest mean distance to the joint)
  double ridge = 0.0;  // λ: penalty λ‖w‖² added to the mean squared residual (m²)
  // Trimmed least squares against frames where the model does not cover the joint (an oracle
  // fit with a leg in the wrong place): after a fit on all frames, refit on the `keep` fraction
  // of frames with the smallest residual for that joint, `trim_iterations` times. 1 = plain LS.
  double keep = 1.0;
  int trim_iterations = 3;
};

// The K vertices with the smallest mean distance (over the frames) to joint j: the candidates of
// joint j, ascending indices.
std::vector<int> CandidateVertices(const std::vector<JointTrainingFrame>& frames, int joint, int support);

// Convex weights minimising (1/3F) Σ_f ‖Σ_i w_i v_fi − g_f‖² + λ‖w‖² over w ≥ 0, Σ w = 1 (the
// vertices are `candidates`, the target joint `joint`). Method: with Σw = 1 the residual is
// D w, D's column i = (v_fi − g_f) stacked over frames and axes, so the problem is the minimum
// norm point of the convex hull of D's columns (ridge: D augmented by √λ·I); its solution is
// w = u/Σu for u = argmin_{u ≥ 0} ‖D u‖² + (Σu − 1)², a non-negative least-squares problem
// solved exactly by Lawson–Hanson's active set method (NonNegativeLeastSquares).
// `frame_ids`: the frames used (all when empty).
std::vector<double> FitConvexWeights(const std::vector<JointTrainingFrame>& frames, int joint,
                                     const std::vector<int>& candidates, double ridge,
                                     const std::vector<int>& frame_ids = {});

// argmin_{x ≥ 0} ‖A x − b‖ (Lawson & Hanson 1974, chapter 23): active set, each passive-set
// least-squares problem by column-pivoting Householder QR. Exact (up to rounding) after
// finitely many steps; `max_iterations` (default 3·cols) bounds the outer loop.
Eigen::VectorXd NonNegativeLeastSquares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iterations = -1);

// Fits every joint (names `joint_names`, the frames' joint order) on `frames`. The fingerprint
// and source are `model`'s; options are recorded.
JointRegressor FitJointRegressor(const ArticulatedModel& model, const std::vector<JointTrainingFrame>& frames,
                                 const std::vector<std::string>& joint_names, const JointRegressorFitOptions& options);

// Mean Euclidean distance (metres) between the regressed and the target joints over frames and
// joints (no alignment: same world).
double MeanJointError(const JointRegressor& regressor, const std::vector<JointTrainingFrame>& frames);

}  // namespace paw4d::model
