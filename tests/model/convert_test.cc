// scripts/convert_smal_pkl.py: converts a pickle with the SMAL structure (chumpy objects, a
// scipy-sparse regressor, the 2^32−1 root parent) that this test writes itself, and refuses a
// pickle that would run code.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <unistd.h>

#include "core/npy.h"
#include "model/model.h"
#include "tests/model/pickle_fixtures.h"
#include "tests/test_util.h"

namespace paw4d::model {
namespace {

// Writes model.pkl (protocol given as argv[2]), data.pkl and expected.npz into argv[1].
constexpr const char* kMakePickle = R"PY(
import os, pickle, sys, types
import numpy as np

out, protocol = sys.argv[1], int(sys.argv[2])

def module(name):
    m = types.ModuleType(name)
    sys.modules[name] = m
    return m

class Ch(object):  # like chumpy.ch.Ch: the value lives in the state dict under 'x'
    def __init__(self, x):
        self.x = x
        self.label = 'free variable'
Ch.__module__ = 'chumpy.ch'
module('chumpy').ch = module('chumpy.ch')
sys.modules['chumpy.ch'].Ch = Ch

class csc_matrix(object):  # like scipy.sparse.csc.csc_matrix: data / indices / indptr / _shape
    def __init__(self, dense):
        data, indices, indptr = [], [], [0]
        for c in range(dense.shape[1]):
            rows = np.nonzero(dense[:, c])[0]
            indices.extend(rows.tolist())
            data.extend(dense[rows, c].tolist())
            indptr.append(len(indices))
        self.data = np.array(data)
        self.indices = np.array(indices, dtype=np.int32)
        self.indptr = np.array(indptr, dtype=np.int32)
        self._shape = dense.shape
        self.maxprint = 50
csc_matrix.__module__ = 'scipy.sparse.csc'
module('scipy').sparse = module('scipy.sparse')
sys.modules['scipy.sparse'].csc = module('scipy.sparse.csc')
sys.modules['scipy.sparse.csc'].csc_matrix = csc_matrix

rng = np.random.default_rng(5)
V, J, B = 50, 35, 7
parents = [-1, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 6, 11, 12, 13, 6, 15, 0, 17, 18, 19, 0, 21, 22, 23,
           0, 25, 26, 27, 28, 29, 30, 16, 16, 16]
v = rng.normal(size=(V, 3))
f = np.array([[0, i, i + 1] for i in range(1, V - 1)], dtype=np.uint32)
shapedirs = rng.normal(size=(V, 3, B)) * 0.1
posedirs = rng.normal(size=(V, 3, 9 * (J - 1))) * 0.01
reg = np.zeros((J, V))
for k in range(J):
    idx = rng.choice(V, 4, replace=False)
    w = rng.uniform(0.2, 1.0, 4)
    reg[k, idx] = w / w.sum()
weights = rng.uniform(0, 1, (V, J)) * (rng.uniform(0, 1, (V, J)) > 0.8)
weights[:, 0] += 0.01
weights /= weights.sum(1, keepdims=True)
kintree = np.array([[2**32 - 1] + parents[1:], list(range(J))], dtype=np.uint32)
model = {'v_template': Ch(v), 'f': f, 'shapedirs': Ch(shapedirs), 'posedirs': posedirs,
         'J_regressor': csc_matrix(reg), 'weights': Ch(weights), 'kintree_table': kintree,
         'J': Ch(reg @ v), 'bs_style': 'lbs', 'bs_type': 'lrotmin'}
with open(os.path.join(out, 'model.pkl'), 'wb') as fh:
    pickle.dump(model, fh, protocol=protocol)
means = rng.normal(size=(5, 6))
with open(os.path.join(out, 'data.pkl'), 'wb') as fh:
    pickle.dump({'cluster_means': means, 'cluster_cov': [np.eye(6)] * 5}, fh, protocol=protocol)
np.savez(os.path.join(out, 'expected.npz'), v_template=v, shapedirs=shapedirs, posedirs=posedirs,
         J_regressor=reg, weights=weights, parents=np.array(parents), f=f.astype(np.int64),
         presets=means)

class Evil(object):
    def __reduce__(self):
        return (os.system, ('touch ' + os.path.join(out, 'pwned'),))
with open(os.path.join(out, 'evil.pkl'), 'wb') as fh:
    pickle.dump({'v_template': Evil()}, fh, protocol=protocol)
)PY";

std::string Script() { return paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".") + "/scripts/convert_smal_pkl.py"; }

// The modern-Python pickles of one protocol (kMakePickle saved next to them first).
const fs::path& Pickles(const std::string& python, int protocol) {
  struct Script {  // removed at exit like the pickles
    fs::path path = fs::temp_directory_path() / ("paw4d_convert_make_" + std::to_string(::getpid()) + ".py");
    Script() { std::ofstream(path) << kMakePickle; }
    ~Script() {
      std::error_code ec;
      fs::remove(path, ec);
    }
  };
  static const Script script;
  return testing::PickleFixtures(python, script.path, "convert_pickles", protocol);
}

class ConvertTest : public ::testing::TestWithParam<int> {};

TEST_P(ConvertTest, RoundTripThroughLoadModel) {
  const std::string python = paw4d::testing::SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  const fs::path& in = Pickles(python, GetParam());
  paw4d::testing::TempDir dir;
  const std::string cmd = python + " " + Script() + " --pkl " + (in / "model.pkl").string() + " --data-pkl " +
                          (in / "data.pkl").string() + " --out " + (dir / "out/model.npz").string();
  ASSERT_EQ(paw4d::testing::RunCommand(cmd), 0) << cmd;

  const ArticulatedModel m = LoadModel(dir / "out/model.npz");
  const NpzArchive expected = ReadNpz(in / "expected.npz");
  ASSERT_EQ(m.num_vertices(), 50);
  ASSERT_EQ(m.num_joints(), 35);
  ASSERT_EQ(m.num_betas(), 7);
  auto values = [&](const char* key) { return expected.at(key).ToDoubles(); };
  const auto v = values("v_template");
  for (int i = 0; i < 50; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(m.v_template(i, c), v[3 * i + c]);
  const auto sd = values("shapedirs");
  for (int r = 0; r < 150; ++r)
    for (int b = 0; b < 7; ++b) EXPECT_EQ(m.shapedirs(r, b), sd[r * 7 + b]);
  const auto pd = values("posedirs");
  ASSERT_TRUE(m.has_posedirs());
  for (int r = 0; r < 150; r += 7)
    for (int c = 0; c < 306; c += 5) EXPECT_EQ(m.posedirs(r, c), pd[r * 306 + c]);
  const auto reg = values("J_regressor");
  const MatXd dense_reg = MatXd(m.j_regressor);
  for (int k = 0; k < 35; ++k)
    for (int i = 0; i < 50; ++i) EXPECT_EQ(dense_reg(k, i), reg[k * 50 + i]);
  const auto w = values("weights");
  const MatXd dense_w = MatXd(m.weights);
  for (int i = 0; i < 50; ++i)
    for (int k = 0; k < 35; ++k) EXPECT_NEAR(dense_w(i, k), w[i * 35 + k], 1e-15);
  const auto parents = expected.at("parents").ToInt64();
  for (int k = 0; k < 35; ++k) EXPECT_EQ(m.parents[k], parents[k]);
  const auto f = expected.at("f").ToInt64();
  for (int i = 0; i < m.num_faces(); ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(m.faces(i, c), f[3 * i + c]);
  EXPECT_EQ(m.joint_names, Smal35JointNames());
  EXPECT_EQ(m.shape_names[6], "beta_6");
  // Presets from the data pickle's cluster means, zero-padded to 7 coefficients.
  ASSERT_EQ(m.presets.size(), 5u);
  const auto means = values("presets");
  EXPECT_EQ(m.Preset("dog")[2], means[6 + 2]);
  EXPECT_EQ(m.Preset("hippo")[6], 0.0);
  EXPECT_NE(m.source.find("model.pkl"), std::string::npos);
  // It behaves like any model: zero pose reproduces the template.
  EXPECT_LT((Forward(m, ModelParams::Zero(m)).vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_P(ConvertTest, RefusesPickleThatRunsCode) {
  const std::string python = paw4d::testing::SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
  const fs::path& in = Pickles(python, GetParam());
  paw4d::testing::TempDir dir;
  const std::string cmd = python + " " + Script() + " --pkl " + (in / "evil.pkl").string() + " --out " +
                          (dir / "evil.npz").string() + " 2> " + (dir / "err.txt").string();
  EXPECT_EQ(paw4d::testing::RunCommand(cmd), 1);
  EXPECT_FALSE(fs::exists(in / "pwned"));
  EXPECT_FALSE(fs::exists(dir / "evil.npz"));
  std::ifstream err(dir / "err.txt");
  const std::string message((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(message.find("refusing to load"), std::string::npos) << message;
  EXPECT_NE(message.find("system"), std::string::npos) << message;
}

INSTANTIATE_TEST_SUITE_P(PickleProtocols, ConvertTest, ::testing::Values(0, 2));

}  // namespace
}  // namespace paw4d::model
