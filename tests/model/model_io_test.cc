// The model npz format: round trips, numpy readability, 33/35/36-joint layouts, and a clear
// FormatError naming the file for each kind of bad file.
#include <gtest/gtest.h>

#include <fstream>

#include "core/errors.h"
#include "core/npy.h"
#include "model/model.h"
#include "tests/model/random_model.h"
#include "tests/test_util.h"

namespace paw4d::model {
namespace {

using testing::RandomModel;

void ExpectSameModel(const ArticulatedModel& a, const ArticulatedModel& b) {
  EXPECT_EQ(a.v_template, b.v_template);
  EXPECT_EQ(a.faces, b.faces);
  EXPECT_EQ(a.shapedirs, b.shapedirs);
  EXPECT_EQ(a.posedirs, b.posedirs);
  EXPECT_EQ(MatXd(a.j_regressor), MatXd(b.j_regressor));
  EXPECT_EQ(MatXd(a.weights), MatXd(b.weights));
  EXPECT_EQ(a.parents, b.parents);
  EXPECT_EQ(a.joint_names, b.joint_names);
  EXPECT_EQ(a.shape_names, b.shape_names);
  ASSERT_EQ(a.presets.size(), b.presets.size());
  for (const auto& [name, betas] : a.presets) EXPECT_EQ(betas, b.presets.at(name)) << name;
  EXPECT_EQ(a.units, b.units);
  EXPECT_EQ(a.source, b.source);
}

TEST(ModelIo, RoundTrip) {
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = RandomModel();
  SaveModel(dir / "m.npz", m);
  ExpectSameModel(m, LoadModel(dir / "m.npz"));
  // Without posedirs and presets.
  ArticulatedModel n = RandomModel(30, 0, false);
  n.presets.clear();
  SaveModel(dir / "n.npz", n);
  const ArticulatedModel back = LoadModel(dir / "n.npz");
  ExpectSameModel(n, back);
  EXPECT_FALSE(back.has_posedirs());
  EXPECT_EQ(back.num_betas(), 0);
}

// SMAL v1 (33 joints) and hSMAL (36 joints) layouts load, with default names when absent.
TEST(ModelIo, JointCountsAndDefaultNames) {
  paw4d::testing::TempDir dir;
  for (int nj : {33, 35, 36}) {
    ArticulatedModel m = RandomModel(60, 4, true);
    m.parents.resize(nj);
    for (int k = 1; k < nj; ++k) m.parents[k] = (k - 1) / 2;
    m.joint_names.clear();
    for (int k = 0; k < nj; ++k) m.joint_names.push_back("j" + std::to_string(k));
    std::vector<Eigen::Triplet<double>> jt, wt;
    for (int k = 0; k < nj; ++k) jt.emplace_back(k, k % 60, 1.0);
    for (int v = 0; v < 60; ++v) wt.emplace_back(v, v % nj, 1.0);
    m.j_regressor.resize(nj, 60);
    m.j_regressor.setFromTriplets(jt.begin(), jt.end());
    m.weights.resize(60, nj);
    m.weights.setFromTriplets(wt.begin(), wt.end());
    m.posedirs = MatXd::Constant(180, 9 * (nj - 1), 0.01);
    const fs::path path = dir / ("m" + std::to_string(nj) + ".npz");
    SaveModel(path, m);
    NpzArchive a = ReadNpz(path);
    a.erase("joint_names");
    a.erase("shape_names");
    a.erase("info");
    WriteNpz(path, a);
    const ArticulatedModel back = LoadModel(path);
    EXPECT_EQ(back.num_joints(), nj);
    EXPECT_EQ(back.units, "unknown");
    EXPECT_EQ(back.shape_names[0], "shape_0");
    if (nj <= 35) {
      EXPECT_EQ(back.joint_names[32], "mouth");
    } else {
      EXPECT_EQ(back.joint_names[35], "joint_35");
    }
    const ModelOutput out = Forward(back, ModelParams::Zero(back));
    EXPECT_LT((out.vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-12);
  }
}

// SMPL pickles store the root's parent as 2^32 − 1 and arrays as float32: both load.
TEST(ModelIo, AcceptsUint32RootAndFloat32) {
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = RandomModel();
  SaveModel(dir / "m.npz", m);
  NpzArchive a = ReadNpz(dir / "m.npz");
  std::vector<int64_t> kt = a["kintree_table"].ToInt64();
  kt[0] = 4294967295LL;
  a["kintree_table"] = NpyArray::FromInt64(kt, a["kintree_table"].shape, DType::kInt64);
  a["v_template"] = NpyArray::FromDoubles(a["v_template"].ToDoubles(), a["v_template"].shape, DType::kFloat32);
  WriteNpz(dir / "m.npz", a);
  const ArticulatedModel back = LoadModel(dir / "m.npz");
  EXPECT_EQ(back.parents[0], -1);
  EXPECT_LT((back.v_template - m.v_template).cwiseAbs().maxCoeff(), 1e-6);
}

// Each corruption gives a FormatError whose message names the file and the problem.
TEST(ModelIo, BadFilesGiveClearErrors) {
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = RandomModel();
  SaveModel(dir / "good.npz", m);
  const NpzArchive good = ReadNpz(dir / "good.npz");
  const int nv = m.num_vertices(), nj = m.num_joints();
  struct Case {
    std::string name, expect;
    std::function<void(NpzArchive&)> corrupt;
  };
  const std::vector<Case> cases = {
      {"missing_weights", "missing array 'weights'", [](NpzArchive& a) { a.erase("weights"); }},
      {"missing_f", "missing array 'f'", [](NpzArchive& a) { a.erase("f"); }},
      {"v_template_2d", "'v_template' has shape", [&](NpzArchive& a) {
         a["v_template"] = NpyArray::FromDoubles(std::vector<double>(nv * 2, 0.0), {nv, 2});
       }},
      {"shapedirs_wrong_v", "'shapedirs' has shape", [&](NpzArchive& a) {
         a["shapedirs"] = NpyArray::FromDoubles(std::vector<double>((nv - 1) * 3 * 2, 0.0), {nv - 1, 3, 2});
       }},
      {"regressor_wrong", "'J_regressor' has shape", [&](NpzArchive& a) {
         a["J_regressor"] = NpyArray::FromDoubles(std::vector<double>(nj * (nv + 1), 0.0), {nj, nv + 1});
       }},
      {"posedirs_wrong", "'posedirs' has shape", [&](NpzArchive& a) {
         a["posedirs"] = NpyArray::FromDoubles(std::vector<double>(nv * 3 * 9, 0.0), {nv, 3, 9});
       }},
      {"nan_vertex", "contains NaN", [&](NpzArchive& a) {
         std::vector<double> v = a["v_template"].ToDoubles();
         v[7] = std::nan("");
         a["v_template"] = NpyArray::FromDoubles(v, {nv, 3});
       }},
      {"inf_weights", "contains NaN or infinity", [&](NpzArchive& a) {
         std::vector<double> v = a["weights"].ToDoubles();
         v[3] = INFINITY;
         a["weights"] = NpyArray::FromDoubles(v, {nv, nj});
       }},
      {"parent_out_of_range", "joint 3 has parent 5", [&](NpzArchive& a) {
         std::vector<int64_t> t = a["kintree_table"].ToInt64();
         t[3] = 5;
         a["kintree_table"] = NpyArray::FromInt64(t, {2, nj});
       }},
      {"root_not_first", "joint 0 must be the root", [&](NpzArchive& a) {
         std::vector<int64_t> t = a["kintree_table"].ToInt64();
         t[0] = 1;
         a["kintree_table"] = NpyArray::FromInt64(t, {2, nj});
       }},
      {"weights_sum", "sum to", [&](NpzArchive& a) {
         std::vector<double> v = a["weights"].ToDoubles();
         v[0] += 0.5;
         a["weights"] = NpyArray::FromDoubles(v, {nv, nj});
       }},
      {"face_index", "outside [0,", [&](NpzArchive& a) {
         std::vector<int64_t> f = a["f"].ToInt64();
         f[4] = nv;
         a["f"] = NpyArray::FromInt64(f, a["f"].shape, DType::kInt32);
       }},
      {"names_count", "'joint_names' has", [&](NpzArchive& a) { a["joint_names"] = a["shape_names"]; }},
      {"names_not_json", "not valid UTF-8 JSON", [&](NpzArchive& a) {
         a["joint_names"].bytes[0] = '{';
       }},
      {"preset_size", "'presets' has shape", [&](NpzArchive& a) {
         a["presets"] = NpyArray::FromDoubles({1.0, 2.0}, {1, 2});
       }},
      {"major_version", "format version 2.0.0", [&](NpzArchive& a) {
         const std::string text = R"({"format":"paw4d.model","format_version":"2.0.0"})";
         a["info"].bytes.assign(text.begin(), text.end());
         a["info"].shape = {static_cast<int64_t>(text.size())};
       }},
  };
  for (const Case& c : cases) {
    NpzArchive a = good;
    c.corrupt(a);
    const fs::path path = dir / (c.name + ".npz");
    WriteNpz(path, a);
    try {
      LoadModel(path);
      ADD_FAILURE() << c.name << ": loaded without error";
    } catch (const FormatError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path.string()), std::string::npos) << c.name << ": " << what;
      EXPECT_NE(what.find(c.expect), std::string::npos) << c.name << ": " << what;
    } catch (const std::exception& e) {
      ADD_FAILURE() << c.name << ": wrong exception type: " << e.what();
    }
  }
  // Not an npz at all / missing file.
  {
    std::ofstream(dir / "junk.npz") << "not a zip file";
    EXPECT_THROW(LoadModel(dir / "junk.npz"), Error);
    EXPECT_THROW(LoadModel(dir / "absent.npz"), Error);
  }
}

TEST(ModelIo, SaveRefusesInvalidModel) {
  paw4d::testing::TempDir dir;
  ArticulatedModel m = RandomModel();
  m.parents[2] = 4;
  EXPECT_THROW(SaveModel(dir / "bad.npz", m), ValueError);
  EXPECT_FALSE(fs::exists(dir / "bad.npz"));
}

// numpy reads the file without pickle: shapes, and names decoded from the UTF-8 JSON bytes.
TEST(ModelIo, ReadableByNumpy) {
  const std::string python = paw4d::testing::SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "numpy not available";
  paw4d::testing::TempDir dir;
  const ArticulatedModel m = RandomModel();
  SaveModel(dir / "m.npz", m);
  const std::string script = R"(
import json, sys, numpy as np
d = np.load(sys.argv[1], allow_pickle=False)
assert d['v_template'].shape == (40, 3), d['v_template'].shape
assert d['shapedirs'].shape == (40, 3, 5)
assert d['posedirs'].shape == (40, 3, 63)
assert d['J_regressor'].shape == (8, 40) and d['weights'].shape == (40, 8)
assert d['kintree_table'][0, 0] == -1 and list(d['kintree_table'][1]) == list(range(8))
names = json.loads(bytes(d['joint_names']).decode('utf-8'))
assert names[3] == 'j3', names
assert json.loads(bytes(d['info']))['format'] == 'paw4d.model'
assert np.allclose(d['weights'].sum(1), 1)
)";
  std::ofstream(dir / "check.py") << script;
  EXPECT_EQ(paw4d::testing::RunCommand(python + " " + (dir / "check.py").string() + " " + (dir / "m.npz").string()), 0);
}

}  // namespace
}  // namespace paw4d::model
