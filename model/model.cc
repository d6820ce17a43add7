// ArticulatedModel: joint layout, validation, and the npz file format (docs/formats/model.md).
#include <cmath>
#include <cstdint>
#include <set>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "core/json_io.h"
#include "core/npy.h"
#include "core/version.h"
#include "model/model.h"

namespace paw4d::model {

const std::vector<std::string>& Smal35JointNames() {
  static const std::vector<std::string> kNames = {
      "root",           "pelvis0",         "spine",           "spine0",          "spine1",
      "spine2",         "spine3",          "left_front_leg1", "left_front_leg2", "left_front_leg3",
      "left_front_foot", "right_front_leg1", "right_front_leg2", "right_front_leg3", "right_front_foot",
      "neck",           "head",            "left_hind_leg1",  "left_hind_leg2",  "left_hind_leg3",
      "left_hind_foot", "right_hind_leg1", "right_hind_leg2", "right_hind_leg3", "right_hind_foot",
      "tail1",          "tail2",           "tail3",           "tail4",           "tail5",
      "tail6",          "tail7",           "mouth",           "left_ear",        "right_ear"};
  return kNames;
}

const std::vector<int>& Smal35Parents() {
  static const std::vector<int> kParents = {-1, 0,  1,  2,  3,  4,  5,  6,  7,  8,  9,  6,  11, 12, 13, 6,  15, 0,
                                            17, 18, 19, 0,  21, 22, 23, 0,  25, 26, 27, 28, 29, 30, 16, 16, 16};
  return kParents;
}

int ArticulatedModel::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < joint_names.size(); ++i)
    if (joint_names[i] == name) return static_cast<int>(i);
  return -1;
}

int ArticulatedModel::ShapeIndex(const std::string& name) const {
  for (size_t i = 0; i < shape_names.size(); ++i)
    if (shape_names[i] == name) return static_cast<int>(i);
  return -1;
}

const Eigen::VectorXd& ArticulatedModel::Preset(const std::string& name) const {
  auto it = presets.find(name);
  if (it == presets.end()) {
    std::string names;
    for (const auto& [key, value] : presets) names += (names.empty() ? "" : ", ") + key;
    throw ValueError("", fmt::format("unknown shape preset '{}'", name),
                     names.empty() ? "this model has no presets" : "available: " + names);
  }
  return it->second;
}

void ArticulatedModel::Validate(const std::string& context) const {
  auto fail = [&](const std::string& problem, const std::string& hint = "") {
    throw ValueError(context, problem, hint.empty() ? "regenerate or re-convert the model file" : hint);
  };
  const int nv = num_vertices(), nj = num_joints(), nb = num_betas();
  if (nv < 1) fail("v_template has no vertices");
  if (num_faces() < 1) fail("the model has no faces");
  if (nj < 1) fail("the model has no joints");
  if (!v_template.allFinite()) fail("v_template contains NaN or infinity");
  for (int f = 0; f < num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (faces(f, c) < 0 || faces(f, c) >= nv)
        fail(fmt::format("face {} has vertex index {} outside [0, {})", f, faces(f, c), nv));
  if (shapedirs.rows() != 3 * nv)
    fail(fmt::format("shapedirs has {} rows, expected 3·V = {}", shapedirs.rows(), 3 * nv));
  if (!shapedirs.allFinite()) fail("shapedirs contains NaN or infinity");
  if (has_posedirs()) {
    if (posedirs.rows() != 3 * nv || posedirs.cols() != 9 * (nj - 1))
      fail(fmt::format("posedirs is {}×{}, expected {}×{} (3·V × 9·(J−1))", posedirs.rows(), posedirs.cols(), 3 * nv,
                       9 * (nj - 1)));
    if (!posedirs.allFinite()) fail("posedirs contains NaN or infinity");
  }
  if (j_regressor.rows() != nj || j_regressor.cols() != nv)
    fail(fmt::format("J_regressor is {}×{}, expected J×V = {}×{}", j_regressor.rows(), j_regressor.cols(), nj, nv));
  for (int k = 0; k < j_regressor.outerSize(); ++k)
    for (SparseRowMat::InnerIterator it(j_regressor, k); it; ++it)
      if (!std::isfinite(it.value())) fail("J_regressor contains NaN or infinity");
  if (weights.rows() != nv || weights.cols() != nj)
    fail(fmt::format("weights is {}×{}, expected V×J = {}×{}", weights.rows(), weights.cols(), nv, nj));
  for (int i = 0; i < nv; ++i) {
    double sum = 0;
    for (SparseRowMat::InnerIterator it(weights, i); it; ++it) {
      if (!std::isfinite(it.value())) fail(fmt::format("weights of vertex {} contain NaN or infinity", i));
      sum += it.value();
    }
    if (std::abs(sum - 1) > 1e-3) fail(fmt::format("weights of vertex {} sum to {:.6g}, expected 1", i, sum));
  }
  if (parents[0] != -1) fail(fmt::format("joint 0 must be the root (parent -1), has parent {}", parents[0]));
  for (int k = 1; k < nj; ++k)
    if (parents[k] < 0 || parents[k] >= k)
      fail(fmt::format("joint {} has parent {}, expected a parent id in [0, {})", k, parents[k], k),
           "joints must be ordered parents first, with a single root");
  if (static_cast<int>(joint_names.size()) != nj)
    fail(fmt::format("{} joint names for {} joints", joint_names.size(), nj));
  if (static_cast<int>(shape_names.size()) != nb)
    fail(fmt::format("{} shape names for {} shape directions", shape_names.size(), nb));
  for (const auto& [name, betas] : presets) {
    if (betas.size() != nb) fail(fmt::format("preset '{}' has {} coefficients, expected {}", name, betas.size(), nb));
    if (!betas.allFinite()) fail(fmt::format("preset '{}' contains NaN or infinity", name));
  }
}

namespace {

// Strings are stored as uint8 arrays holding UTF-8 JSON (readable by numpy without pickle:
// json.loads(bytes(a))).
NpyArray JsonToNpy(const Json& value) {
  const std::string text = value.dump();
  NpyArray a;
  a.dtype = DType::kUInt8;
  a.shape = {static_cast<int64_t>(text.size())};
  a.bytes.assign(text.begin(), text.end());
  return a;
}

class NpzReader {
 public:
  NpzReader(const fs::path& path, NpzArchive archive) : file_(path.string()), archive_(std::move(archive)) {}

  [[noreturn]] void Fail(const std::string& problem, const std::string& hint = "") const {
    throw FormatError(file_, problem,
                      hint.empty() ? "see docs/formats/model.md; convert SMAL pickles with scripts/convert_smal_pkl.py"
                                   : hint);
  }
  bool Has(const std::string& key) const { return archive_.count(key) > 0; }
  const NpyArray& Get(const std::string& key) const {
    auto it = archive_.find(key);
    if (it == archive_.end()) Fail(fmt::format("missing array '{}'", key));
    return it->second;
  }
  void ExpectShape(const std::string& key, const std::vector<int64_t>& shape) const {
    const NpyArray& a = Get(key);
    bool ok = a.shape.size() == shape.size();
    for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape[i] == shape[i];
    if (!ok) Fail(fmt::format("array '{}' has shape {}, expected {}", key, ShapeText(a.shape), ShapeText(shape)));
  }
  std::vector<double> Doubles(const std::string& key) const {
    const NpyArray& a = Get(key);
    if (a.dtype == DType::kBool) Fail(fmt::format("array '{}' is boolean, expected numbers", key));
    std::vector<double> v = a.ToDoubles();
    for (size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i])) Fail(fmt::format("array '{}' contains NaN or infinity (element {})", key, i));
    return v;
  }
  std::vector<int64_t> Ints(const std::string& key) const {
    const NpyArray& a = Get(key);
    if (a.dtype == DType::kFloat32 || a.dtype == DType::kFloat64) {
      std::vector<double> d = Doubles(key);
      std::vector<int64_t> out(d.size());
      for (size_t i = 0; i < d.size(); ++i) {
        // |d| <= 2^53: exact integers only (a larger float would convert out of range).
        if (d[i] != std::floor(d[i]) || std::abs(d[i]) > 9007199254740992.0)
          Fail(fmt::format("array '{}' must hold integers, found {}", key, d[i]));
        out[i] = static_cast<int64_t>(d[i]);
      }
      return out;
    }
    return a.ToInt64();
  }
  Json JsonValue(const std::string& key) const {
    const NpyArray& a = Get(key);
    if (a.dtype != DType::kUInt8 || a.ndim() != 1)
      Fail(fmt::format("array '{}' must be a 1-D uint8 array of UTF-8 JSON", key));
    try {
      return Json::parse(std::string(a.bytes.begin(), a.bytes.end()));
    } catch (const std::exception& e) {
      Fail(fmt::format("array '{}' is not valid UTF-8 JSON: {}", key, e.what()));
    }
  }
  std::vector<std::string> StringList(const std::string& key, int expected) const {
    Json j = JsonValue(key);
    if (!j.is_array()) Fail(fmt::format("'{}' must be a JSON list of strings", key));
    std::vector<std::string> out;
    for (const auto& e : j) {
      if (!e.is_string()) Fail(fmt::format("'{}' must be a JSON list of strings", key));
      out.push_back(e.get<std::string>());
    }
    if (static_cast<int>(out.size()) != expected)
      Fail(fmt::format("'{}' has {} names, expected {}", key, out.size(), expected));
    return out;
  }
  const std::string& file() const { return file_; }

  static std::string ShapeText(const std::vector<int64_t>& shape) {
    std::string s = "(";
    for (size_t i = 0; i < shape.size(); ++i)
      s += (i ? ", " : "") + (shape[i] < 0 ? std::string("*") : std::to_string(shape[i]));
    return s + (shape.size() == 1 ? ",)" : ")");
  }

 private:
  std::string file_;
  NpzArchive archive_;
};

SparseRowMat DenseToSparse(const std::vector<double>& values, int rows, int cols) {
  std::vector<Eigen::Triplet<double>> t;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const double v = values[static_cast<size_t>(r) * cols + c];
      if (v != 0.0) t.emplace_back(r, c, v);
    }
  SparseRowMat m(rows, cols);
  m.setFromTriplets(t.begin(), t.end());
  return m;
}

std::vector<double> SparseToDense(const SparseRowMat& m) {
  std::vector<double> out(static_cast<size_t>(m.rows()) * m.cols(), 0.0);
  for (int r = 0; r < m.outerSize(); ++r)
    for (SparseRowMat::InnerIterator it(m, r); it; ++it) out[static_cast<size_t>(r) * m.cols() + it.col()] = it.value();
  return out;
}

}  // namespace

ArticulatedModel LoadModel(const fs::path& path) {
  const NpzReader in(path, ReadNpz(path));
  ArticulatedModel m;

  if (in.Has("info")) {
    const Json info = in.JsonValue("info");
    if (!info.is_object()) in.Fail("'info' must be a JSON object");
    if (info.contains("format_version")) CheckManifest(info, kModelFormat, kModelFormatVersion, in.file());
    if (info.contains("units") && info["units"].is_string()) m.units = info["units"].get<std::string>();
    if (info.contains("source") && info["source"].is_string()) m.source = info["source"].get<std::string>();
  } else {
    m.units = "unknown";
  }

  // Vertices and faces.
  in.ExpectShape("v_template", {-1, 3});
  const int nv = static_cast<int>(in.Get("v_template").shape[0]);
  if (nv < 3) in.Fail(fmt::format("v_template has {} vertices", nv));
  {
    const auto v = in.Doubles("v_template");
    m.v_template = Eigen::Map<const MatX3d>(v.data(), nv, 3);
  }
  in.ExpectShape("f", {-1, 3});
  {
    const auto f = in.Ints("f");
    const int nf = static_cast<int>(f.size() / 3);
    if (nf < 1) in.Fail("'f' has no faces");
    m.faces.resize(nf, 3);
    for (int i = 0; i < nf * 3; ++i) {
      if (f[i] < 0 || f[i] >= nv)
        in.Fail(fmt::format("face {} has vertex index {} outside [0, {})", i / 3, f[i], nv));
      m.faces(i / 3, i % 3) = static_cast<int32_t>(f[i]);
    }
  }

  // Kinematic tree: row 0 = parents (root: -1 or 2^32−1 as in SMPL pickles), row 1 = ids.
  in.ExpectShape("kintree_table", {2, -1});
  const int nj = static_cast<int>(in.Get("kintree_table").shape[1]);
  if (nj < 1) in.Fail("kintree_table has no joints");
  {
    const auto t = in.Ints("kintree_table");
    m.parents.resize(nj);
    for (int k = 0; k < nj; ++k) {
      int64_t p = t[k];
      if (p == 4294967295LL || p == -1) p = -1;
      if (k == 0 && p != -1)
        in.Fail(fmt::format("kintree_table: joint 0 must be the root (parent -1), has parent {}", p));
      if (k > 0 && (p < 0 || p >= k))
        in.Fail(fmt::format("kintree_table: joint {} has parent {}, expected a parent id in [0, {})", k, p, k),
                "joints must be ordered parents first with a single root");
      m.parents[k] = static_cast<int>(p);
      if (t[nj + k] != k)
        in.Fail(fmt::format("kintree_table row 1 must list joint ids 0..J-1, found {} at {}", t[nj + k], k));
    }
  }

  // Shape directions (V,3,B).
  in.ExpectShape("shapedirs", {nv, 3, -1});
  const int nb = static_cast<int>(in.Get("shapedirs").shape[2]);
  {
    const auto s = in.Doubles("shapedirs");
    m.shapedirs = Eigen::Map<const MatXd>(s.data(), 3 * nv, nb);
  }
  if (in.Has("posedirs")) {
    in.ExpectShape("posedirs", {nv, 3, 9 * (nj - 1)});
    const auto p = in.Doubles("posedirs");
    if (nj > 1) m.posedirs = Eigen::Map<const MatXd>(p.data(), 3 * nv, 9 * (nj - 1));
  }

  in.ExpectShape("J_regressor", {nj, nv});
  m.j_regressor = DenseToSparse(in.Doubles("J_regressor"), nj, nv);
  in.ExpectShape("weights", {nv, nj});
  m.weights = DenseToSparse(in.Doubles("weights"), nv, nj);

  // Names: optional in the file (defaults: SMAL names for 33/35 joints, "joint_k", "shape_b").
  if (in.Has("joint_names")) {
    m.joint_names = in.StringList("joint_names", nj);
  } else {
    for (int k = 0; k < nj; ++k)
      m.joint_names.push_back(nj <= kSmalNumJoints && nj >= 33 ? Smal35JointNames()[k] : fmt::format("joint_{}", k));
  }
  if (in.Has("shape_names")) {
    m.shape_names = in.StringList("shape_names", nb);
  } else {
    for (int b = 0; b < nb; ++b) m.shape_names.push_back(fmt::format("shape_{}", b));
  }
  if (in.Has("presets") || in.Has("preset_names")) {
    const auto& arr = in.Get("presets");
    if (arr.ndim() != 2 || arr.shape[1] != nb)
      in.Fail(fmt::format("array 'presets' has shape {}, expected (P, {})", NpzReader::ShapeText(arr.shape), nb));
    const auto names = in.StringList("preset_names", static_cast<int>(arr.shape[0]));
    const auto values = in.Doubles("presets");
    for (size_t p = 0; p < names.size(); ++p)
      m.presets[names[p]] = Eigen::Map<const Eigen::VectorXd>(values.data() + p * nb, nb);
  }

  try {
    m.Validate(in.file());
  } catch (const ValueError& e) {
    throw FormatError(in.file(), e.problem(), e.hint());
  }
  return m;
}

void SaveModel(const fs::path& path, const ArticulatedModel& m) {
  m.Validate(path.string());
  const int nv = m.num_vertices(), nj = m.num_joints(), nb = m.num_betas();
  NpzArchive a;
  Json info = Json::object();
  info["format"] = kModelFormat;
  info["format_version"] = kModelFormatVersion;
  info["units"] = m.units;
  info["source"] = m.source;
  info["frame"] = "x forward, y left, z up";
  a["info"] = JsonToNpy(info);
  a["v_template"] = NpyArray::FromMatrix(m.v_template);
  a["f"] = NpyArray::FromMatrix(m.faces);
  {
    std::vector<double> s(m.shapedirs.data(), m.shapedirs.data() + m.shapedirs.size());
    a["shapedirs"] = NpyArray::FromDoubles(s, {nv, 3, nb});
  }
  if (m.has_posedirs()) {
    std::vector<double> p(m.posedirs.data(), m.posedirs.data() + m.posedirs.size());
    a["posedirs"] = NpyArray::FromDoubles(p, {nv, 3, 9 * (nj - 1)});
  }
  a["J_regressor"] = NpyArray::FromDoubles(SparseToDense(m.j_regressor), {nj, nv});
  a["weights"] = NpyArray::FromDoubles(SparseToDense(m.weights), {nv, nj});
  {
    std::vector<int64_t> t(2 * nj);
    for (int k = 0; k < nj; ++k) {
      t[k] = m.parents[k];
      t[nj + k] = k;
    }
    a["kintree_table"] = NpyArray::FromInt64(t, {2, nj});
  }
  a["joint_names"] = JsonToNpy(Json(m.joint_names));
  a["shape_names"] = JsonToNpy(Json(m.shape_names));
  if (!m.presets.empty()) {
    std::vector<std::string> names;
    std::vector<double> values;
    for (const auto& [name, betas] : m.presets) {
      names.push_back(name);
      values.insert(values.end(), betas.data(), betas.data() + betas.size());
    }
    a["preset_names"] = JsonToNpy(Json(names));
    a["presets"] = NpyArray::FromDoubles(values, {static_cast<int64_t>(names.size()), nb});
  }
  WriteNpz(path, a);
}

}  // namespace paw4d::model
