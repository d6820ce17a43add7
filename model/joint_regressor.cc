// Sparse convex joint regressors: format, application, and learning (see joint_regressor.h).
#include "model/joint_regressor.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <set>

#include <Eigen/QR>
#include <fmt/format.h>

#include "core/errors.h"
#include "core/version.h"

namespace paw4d::model {

namespace detail {
const char* BuiltinJointRegressorJsonText();  // generated from model/data/ (model/CMakeLists.txt)
}

namespace {

constexpr double kRestVertexUnit = 1e-5;   // metres per unit of the rest-vertices hash
constexpr double kWeightSumTolerance = 1e-9;

template <typename T>
void AppendLittleEndian(T value, std::string* bytes) {
  for (size_t k = 0; k < sizeof(T); ++k) bytes->push_back(static_cast<char>((static_cast<uint64_t>(value) >> (8 * k)) & 0xff));
}

const char* kRefitHint =
    "refit the regressor for this model: paw4d-recon oracle-fit on a dev set, then paw4d-recon fit-joint-regressor "
    "(docs/reconstruction.md, \"Joints\"), or write the model's own joints with --joints map";

}  // namespace

MeshFingerprint FingerprintOf(const ArticulatedModel& model) {
  MeshFingerprint f;
  f.num_vertices = model.num_vertices();
  f.num_faces = model.num_faces();
  std::string faces, rest;
  faces.reserve(12 * model.faces.rows());
  for (int r = 0; r < model.faces.rows(); ++r)
    for (int c = 0; c < 3; ++c) AppendLittleEndian(static_cast<int32_t>(model.faces(r, c)), &faces);
  rest.reserve(24 * model.v_template.rows());
  for (int r = 0; r < model.v_template.rows(); ++r)
    for (int c = 0; c < 3; ++c) AppendLittleEndian(static_cast<int64_t>(std::llround(model.v_template(r, c) / kRestVertexUnit)), &rest);
  f.topology_sha256 = Sha256Bytes(faces);
  f.rest_vertices_sha256 = Sha256Bytes(rest);
  return f;
}

std::vector<std::string> JointRegressor::JointNames() const {
  std::vector<std::string> names;
  for (const RegressedJoint& j : joints) names.push_back(j.name);
  return names;
}

MatX3d JointRegressor::Apply(const MatX3d& vertices) const {
  if (vertices.rows() != mesh.num_vertices)
    throw ValueError("joint regressor", fmt::format("the mesh has {} vertices, the regressor was learned for {}",
                                                    vertices.rows(), mesh.num_vertices),
                     kRefitHint);
  MatX3d out = MatX3d::Zero(num_joints(), 3);
  for (int j = 0; j < num_joints(); ++j)
    for (size_t k = 0; k < joints[j].vertices.size(); ++k) out.row(j) += joints[j].weights[k] * vertices.row(joints[j].vertices[k]);
  return out;
}

void CheckJointRegressor(const JointRegressor& r, const std::string& where) {
  if (r.joints.empty()) throw ValueError(where, "the regressor has no joints", "refit it");
  if (r.mesh.num_vertices <= 0) throw ValueError(where, "the model mesh has no vertices", "refit it");
  for (int j = 0; j < r.num_joints(); ++j) {
    const RegressedJoint& joint = r.joints[j];
    const std::string key = fmt::format("joints[{}]", j);
    if (joint.name.empty()) throw ValueError(where, key + ".name is empty", "name every joint");
    if (joint.vertices.empty() || joint.vertices.size() != joint.weights.size())
      throw ValueError(where, fmt::format("{}: {} vertices and {} weights (need the same, at least one)", key,
                                          joint.vertices.size(), joint.weights.size()),
                       "refit the regressor");
    std::set<int> seen;
    double sum = 0;
    for (size_t k = 0; k < joint.vertices.size(); ++k) {
      const int v = joint.vertices[k];
      const double w = joint.weights[k];
      if (v < 0 || v >= r.mesh.num_vertices || !seen.insert(v).second)
        throw ValueError(where, fmt::format("{}.vertices[{}] = {} is out of range [0, {}) or repeated", key, k, v,
                                            r.mesh.num_vertices),
                         "refit the regressor");
      if (!std::isfinite(w) || w < 0)
        throw ValueError(where, fmt::format("{}.weights[{}] = {} (weights must be finite and >= 0)", key, k, w),
                         "refit the regressor");
      sum += w;
    }
    if (std::abs(sum - 1.0) > kWeightSumTolerance)
      throw ValueError(where, fmt::format("{}.weights sum to {:.12g}, not 1 (the regressor must be convex)", key, sum),
                       "refit the regressor");
  }
}

void RequireMatchingMesh(const JointRegressor& r, const ArticulatedModel& model, const std::string& source) {
  const MeshFingerprint now = FingerprintOf(model);
  if (now == r.mesh) return;
  std::string what;
  if (now.num_vertices != r.mesh.num_vertices || now.num_faces != r.mesh.num_faces)
    what = fmt::format("{} vertices / {} faces, the model has {} / {}", r.mesh.num_vertices, r.mesh.num_faces,
                       now.num_vertices, now.num_faces);
  else if (now.topology_sha256 != r.mesh.topology_sha256)
    what = fmt::format("faces with SHA-256 {}, the model's are {}", r.mesh.topology_sha256.substr(0, 12),
                       now.topology_sha256.substr(0, 12));
  else
    what = fmt::format("rest vertices with SHA-256 {}, the model's are {}", r.mesh.rest_vertices_sha256.substr(0, 12),
                       now.rest_vertices_sha256.substr(0, 12));
  throw FormatError(source,
                    fmt::format("the joint regressor was learned for another model mesh ({}; model '{}')", what,
                                model.source),
                    kRefitHint);
}

// ---- File format ---------------------------------------------------------------------------
Json JointRegressorToJson(const JointRegressor& r, const std::string& tool_name) {
  Json j = MakeManifest(kJointRegressorFormat, kJointRegressorFormatVersion, tool_name, r.options);
  j["target"] = r.target;
  j["model"] = {{"source", r.model_source},
                {"num_vertices", r.mesh.num_vertices},
                {"num_faces", r.mesh.num_faces},
                {"topology_sha256", r.mesh.topology_sha256},
                {"rest_vertices_sha256", r.mesh.rest_vertices_sha256},
                {"rest_vertices_unit_m", kRestVertexUnit}};
  j["training"] = r.training;
  Json joints = Json::array();
  for (const RegressedJoint& joint : r.joints)
    joints.push_back({{"name", joint.name}, {"vertices", joint.vertices}, {"weights", joint.weights}});
  j["joints"] = joints;
  return j;
}

JointRegressor JointRegressorFromJson(const Json& json, const std::string& file) {
  CheckManifest(json, kJointRegressorFormat, kJointRegressorFormatVersion, file);
  JointRegressor r;
  r.options = json.value("options", Json::object());
  r.target = JsonGet<std::string>(json, "target", file);
  r.training = json.contains("training") ? json["training"] : Json::object();
  const Json& m = json.contains("model") ? json["model"] : Json();
  if (!m.is_object()) ThrowJsonKeyError(file, "model", "missing or not an object (the mesh fingerprint)");
  r.model_source = JsonGet<std::string>(m, "source", file);
  r.mesh.num_vertices = JsonGet<int>(m, "num_vertices", file);
  r.mesh.num_faces = JsonGet<int>(m, "num_faces", file);
  r.mesh.topology_sha256 = JsonGet<std::string>(m, "topology_sha256", file);
  r.mesh.rest_vertices_sha256 = JsonGet<std::string>(m, "rest_vertices_sha256", file);
  if (JsonGet<double>(m, "rest_vertices_unit_m", file) != kRestVertexUnit)
    ThrowJsonKeyError(file, "model.rest_vertices_unit_m", fmt::format("must be {}", kRestVertexUnit));
  if (!json.contains("joints") || !json["joints"].is_array())
    ThrowJsonKeyError(file, "joints", "missing or not a list of {name, vertices, weights}");
  for (const Json& joint : json["joints"]) {
    RegressedJoint rj;
    rj.name = JsonGet<std::string>(joint, "name", file);
    rj.vertices = JsonGet<std::vector<int>>(joint, "vertices", file);
    rj.weights = JsonGet<std::vector<double>>(joint, "weights", file);
    r.joints.push_back(std::move(rj));
  }
  try {
    CheckJointRegressor(r, file);
  } catch (const ValueError& e) {
    throw FormatError(file, e.problem(), e.hint());
  }
  return r;
}

void WriteJointRegressor(const fs::path& path, const JointRegressor& r, const std::string& tool_name) {
  CheckJointRegressor(r, path.string());
  WriteJson(path, JointRegressorToJson(r, tool_name));
}

JointRegressor ReadJointRegressor(const fs::path& path) { return JointRegressorFromJson(ReadJson(path), path.string()); }

const JointRegressor& BuiltinJointRegressor() {
  static const JointRegressor r = [] {
    Json json;
    try {
      json = Json::parse(detail::BuiltinJointRegressorJsonText());
    } catch (const nlohmann::json::exception& e) {
      throw FormatError(kBuiltinJointRegressorName, e.what(), "regenerate the file (docs/reconstruction.md, \"Joints\")");
    }
    return JointRegressorFromJson(json, kBuiltinJointRegressorName);
  }();
  return r;
}

// ---- Learning ------------------------------------------------------------------------------
std::vector<int> CandidateVertices(const std::vector<JointTrainingFrame>& frames, int joint, int support) {
  PAW4D_CHECK(!frames.empty(), "no training frames");
  const int V = static_cast<int>(frames[0].vertices.rows());
  Eigen::VectorXd mean_distance = Eigen::VectorXd::Zero(V);
  for (const JointTrainingFrame& f : frames)
    mean_distance += (f.vertices.rowwise() - f.joints.row(joint)).rowwise().norm() / static_cast<double>(frames.size());
  std::vector<int> order(V);
  std::iota(order.begin(), order.end(), 0);
  const int k = std::clamp(support, 1, V);
  std::partial_sort(order.begin(), order.begin() + k, order.end(), [&](int a, int b) {
    return mean_distance[a] < mean_distance[b] || (mean_distance[a] == mean_distance[b] && a < b);
  });
  order.resize(k);
  std::sort(order.begin(), order.end());
  return order;
}

Eigen::VectorXd NonNegativeLeastSquares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, int max_iterations) {
  const int n = static_cast<int>(A.cols());
  PAW4D_CHECK(A.rows() == b.size(), "NNLS: A and b disagree in rows");
  if (max_iterations < 0) max_iterations = 3 * n + 10;
  // MATLAB lsqnonneg's tolerance: 10 eps ‖A‖₁ max(m, n).
  const double tol = 10 * std::numeric_limits<double>::epsilon() * A.cwiseAbs().colwise().sum().maxCoeff() *
                     std::max<Eigen::Index>(A.rows(), n);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  std::vector<bool> passive(n, false);
  auto solve_passive = [&](Eigen::VectorXd* s) {
    std::vector<int> ids;
    for (int i = 0; i < n; ++i)
      if (passive[i]) ids.push_back(i);
    Eigen::MatrixXd Ap(A.rows(), ids.size());
    for (size_t k = 0; k < ids.size(); ++k) Ap.col(k) = A.col(ids[k]);
    const Eigen::VectorXd sp = Ap.colPivHouseholderQr().solve(b);
    s->setZero(n);
    for (size_t k = 0; k < ids.size(); ++k) (*s)[ids[k]] = sp[k];
  };
  Eigen::VectorXd w = A.transpose() * (b - A * x), s(n);
  for (int outer = 0; outer < max_iterations; ++outer) {
    int t = -1;
    for (int i = 0; i < n; ++i)
      if (!passive[i] && w[i] > tol && (t < 0 || w[i] > w[t])) t = i;
    if (t < 0) break;  // KKT: every active gradient ≤ tol
    passive[t] = true;
    solve_passive(&s);
    for (int inner = 0; inner < 3 * n + 10; ++inner) {
      double alpha = 1.0;
      bool feasible = true;
      for (int i = 0; i < n; ++i)
        if (passive[i] && s[i] <= 0) {
          feasible = false;
          alpha = std::min(alpha, x[i] / (x[i] - s[i]));
        }
      if (feasible) break;
      x += alpha * (s - x);
      for (int i = 0; i < n; ++i)
        if (passive[i] && x[i] <= tol) passive[i] = false, x[i] = 0;
      solve_passive(&s);
    }
    x = s;
    w = A.transpose() * (b - A * x);
  }
  return x.cwiseMax(0.0);
}

std::vector<double> FitConvexWeights(const std::vector<JointTrainingFrame>& all_frames, int joint,
                                     const std::vector<int>& candidates, double ridge,
                                     const std::vector<int>& frame_ids) {
  std::vector<const JointTrainingFrame*> frames;
  if (frame_ids.empty())
    for (const JointTrainingFrame& f : all_frames) frames.push_back(&f);
  for (int f : frame_ids) frames.push_back(&all_frames.at(f));
  PAW4D_CHECK(!frames.empty() && !candidates.empty(), "convex weights need frames and candidates");
  PAW4D_CHECK(ridge >= 0, "ridge must be >= 0");
  const int K = static_cast<int>(candidates.size()), F = static_cast<int>(frames.size());
  const int residual_rows = 3 * F, ridge_rows = ridge > 0 ? K : 0;
  // Rows: D / √(3F) (the mean squared residual), √λ·I, then the row Σu = 1.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(residual_rows + ridge_rows + 1, K);
  const double norm = 1.0 / std::sqrt(static_cast<double>(residual_rows));
  for (int f = 0; f < F; ++f)
    for (int k = 0; k < K; ++k)
      A.block<3, 1>(3 * f, k) = norm * (frames[f]->vertices.row(candidates[k]) - frames[f]->joints.row(joint)).transpose();
  if (ridge > 0) A.block(residual_rows, 0, K, K).diagonal().setConstant(std::sqrt(ridge));
  A.row(residual_rows + ridge_rows).setOnes();
  Eigen::VectorXd b = Eigen::VectorXd::Zero(A.rows());
  b[A.rows() - 1] = 1.0;
  const Eigen::VectorXd u = NonNegativeLeastSquares(A, b);
  const double sum = u.sum();
  PAW4D_CHECK(sum > 0, "NNLS returned zero weights");
  std::vector<double> w(K);
  for (int k = 0; k < K; ++k) w[k] = u[k] / sum;
  return w;
}

JointRegressor FitJointRegressor(const ArticulatedModel& model, const std::vector<JointTrainingFrame>& frames,
                                 const std::vector<std::string>& joint_names, const JointRegressorFitOptions& o) {
  if (frames.empty()) throw ValueError("joint regressor", "no training frames", "give sequences with GT joints");
  const int J = static_cast<int>(joint_names.size());
  for (const JointTrainingFrame& f : frames)
    if (f.vertices.rows() != model.num_vertices() || f.joints.rows() != J)
      throw ValueError("joint regressor",
                       fmt::format("a training frame has {} vertices and {} joints; the model has {} vertices and {} "
                                   "joint names were given",
                                   f.vertices.rows(), f.joints.rows(), model.num_vertices(), J),
                       "pair every oracle mesh with its frame's GT joints");
  JointRegressor r;
  r.mesh = FingerprintOf(model);
  r.model_source = model.source;
  r.options = {{"support", o.support}, {"ridge", o.ridge}, {"keep", o.keep}, {"trim_iterations", o.trim_iterations}};
  const int F = static_cast<int>(frames.size());
  const int kept_frames = std::clamp(static_cast<int>(std::ceil(o.keep * F)), 1, F);
  for (int j = 0; j < J; ++j) {
    const std::vector<int> candidates = CandidateVertices(frames, j, o.support);
    std::vector<double> w = FitConvexWeights(frames, j, candidates, o.ridge);
    for (int it = 0; kept_frames < F && it < o.trim_iterations; ++it) {
      // Residual of joint j in every frame under the current weights; keep the smallest.
      std::vector<std::pair<double, int>> residual(F);
      for (int f = 0; f < F; ++f) {
        Vec3d p = Vec3d::Zero();
        for (size_t k = 0; k < candidates.size(); ++k) p += w[k] * frames[f].vertices.row(candidates[k]).transpose();
        residual[f] = {(p - frames[f].joints.row(j).transpose()).squaredNorm(), f};
      }
      std::nth_element(residual.begin(), residual.begin() + kept_frames, residual.end());
      std::vector<int> ids;
      for (int k = 0; k < kept_frames; ++k) ids.push_back(residual[k].second);
      std::sort(ids.begin(), ids.end());
      w = FitConvexWeights(frames, j, candidates, o.ridge, ids);
    }
    RegressedJoint rj;
    rj.name = joint_names[j];
    // The support keeps the vertices with weight > 1e-12 (NNLS leaves most at exactly 0), renormalised.
    double kept = 0;
    for (size_t k = 0; k < candidates.size(); ++k)
      if (w[k] > 1e-12) rj.vertices.push_back(candidates[k]), rj.weights.push_back(w[k]), kept += w[k];
    for (double& v : rj.weights) v /= kept;
    r.joints.push_back(std::move(rj));
  }
  CheckJointRegressor(r, "joint regressor fit");
  return r;
}

double MeanJointError(const JointRegressor& r, const std::vector<JointTrainingFrame>& frames) {
  double sum = 0;
  long count = 0;
  for (const JointTrainingFrame& f : frames) {
    const MatX3d joints = r.Apply(f.vertices);
    sum += (joints - f.joints).rowwise().norm().sum();
    count += joints.rows();
  }
  return count ? sum / count : 0.0;
}

}  // namespace paw4d::model
