// scripts/convert_smal_pkl.py on pickles in the exact opcode dialect of the real SMAL-family
// files (Python 2, protocols 0 and 2, chumpy Ch with a _dirty_vars set, scipy.sparse.csc
// J_regressor; written by tests/model/py2_pickle.py, whose protocol-0 output matches the real
// files byte for byte on their first objects): the SMAL kinds are recognised and named, data files
// become presets, pose priors an optional prior, fits a pose-parameter npz, every other kind of
// SMAL pickle is refused with a message naming it, and hostile pickles run nothing.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <map>
#include <unistd.h>

#include "core/npy.h"
#include "model/model.h"
#include "tests/model/pickle_fixtures.h"
#include "tests/test_util.h"

namespace paw4d::model {
namespace {

std::string SourceDir() { return paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", "."); }
std::string Script() { return SourceDir() + "/scripts/convert_smal_pkl.py"; }

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

const fs::path& Fixtures(const std::string& python, int protocol) {
  return testing::PickleFixtures(python, SourceDir() + "/tests/model/make_smal_py2_fixtures.py", "py2_pickles",
                                 protocol);
}

struct ScriptRun {
  int rc;
  std::string out;  // stdout + stderr
};

class ConvertPy2Test : public ::testing::TestWithParam<int> {
 protected:
  void SetUp() override {
    python_ = paw4d::testing::SystemPythonWith("numpy");
    if (python_.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
    in_ = Fixtures(python_, GetParam());
  }
  ScriptRun Convert(const std::string& args) {
    const fs::path log = dir_ / "log.txt";
    const int rc = paw4d::testing::RunCommand(python_ + " " + Script() + " " + args + " > " + log.string() + " 2>&1");
    return {rc, ReadText(log)};
  }
  std::string In(const std::string& name) const { return (in_ / name).string(); }
  std::string Out(const std::string& name) const { return (dir_ / name).string(); }

  std::string python_;
  fs::path in_;
  paw4d::testing::TempDir dir_;
};

TEST_P(ConvertPy2Test, ModelWithDataFileAndPosePriorLoadsWithTheRealValues) {
  const ScriptRun run = Convert("--pkl " + In("model35.pkl") + " --data-pkl " + In("data_cvpr.pkl") + " --pose-prior-pkl " +
                          In("prior102.pkl") + " --out " + Out("m.npz"));
  ASSERT_EQ(run.rc, 0) << run.out;
  EXPECT_NE(run.out.find("found 35-joint SMAL (my_smpl_00781_4_all"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("presets cat, dog, horse, cow, hippo from the CVPR 2017 data"), std::string::npos) << run.out;

  const ArticulatedModel m = LoadModel(dir_ / "m.npz");
  const NpzArchive expected = ReadNpz(in_ / "expected.npz");
  auto values = [&](const char* key) { return expected.at(key).ToDoubles(); };
  ASSERT_EQ(m.num_vertices(), 50);
  ASSERT_EQ(m.num_joints(), 35);
  ASSERT_EQ(m.num_betas(), 7);
  // v_template and shapedirs came out of chumpy Ch states, posedirs from a Fortran-ordered array,
  // J_regressor from a csc matrix: all bit-exact.
  const auto v = values("v_template");
  for (int i = 0; i < 50; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(m.v_template(i, c), v[3 * i + c]);
  const auto sd = values("shapedirs");
  for (int r = 0; r < 150; ++r)
    for (int b = 0; b < 7; ++b) EXPECT_EQ(m.shapedirs(r, b), sd[r * 7 + b]);
  ASSERT_TRUE(m.has_posedirs());
  const auto pd = values("posedirs");
  for (int r = 0; r < 150; r += 7)
    for (int c = 0; c < 306; c += 5) EXPECT_EQ(m.posedirs(r, c), pd[r * 306 + c]);
  const MatXd reg = MatXd(m.j_regressor);
  const auto reg_expected = values("J_regressor");
  for (int k = 0; k < 35; ++k)
    for (int i = 0; i < 50; ++i) EXPECT_EQ(reg(k, i), reg_expected[k * 50 + i]);
  const auto parents = expected.at("parents").ToInt64();
  for (int k = 0; k < 35; ++k) EXPECT_EQ(m.parents[k], parents[k]);  // root's 2^32-1 became -1
  const auto f = expected.at("f").ToInt64();
  for (int i = 0; i < m.num_faces(); ++i)
    for (int c = 0; c < 3; ++c) EXPECT_EQ(m.faces(i, c), f[3 * i + c]);
  // Presets: the data file's 6-coefficient cluster means, zero-padded to the model's 7.
  const auto means = values("presets");
  EXPECT_EQ(m.Preset("horse")[3], means[2 * 6 + 3]);
  EXPECT_EQ(m.Preset("cat")[6], 0.0);

  // The pose prior: 102 dims = pose entries 3..104 (no global rotation), covariance recovered
  // from SMALR's pic = cholesky(inverse covariance).
  const NpzArchive out = ReadNpz(dir_ / "m.npz");
  const auto dims = out.at("pose_prior_dims").ToInt64();
  ASSERT_EQ(dims.size(), 102u);
  EXPECT_EQ(dims.front(), 3);
  EXPECT_EQ(dims.back(), 104);
  const auto mean = out.at("pose_prior_mean").ToDoubles();
  const auto mean_expected = values("prior102_mean");
  for (size_t i = 0; i < mean.size(); ++i) EXPECT_EQ(mean[i], mean_expected[i]);
  const auto cov = out.at("pose_prior_cov").ToDoubles();
  const auto cov_expected = values("prior102_cov");
  ASSERT_EQ(cov.size(), cov_expected.size());
  for (size_t i = 0; i < cov.size(); i += 13) EXPECT_NEAR(cov[i], cov_expected[i], 1e-10);
  EXPECT_LT((Forward(m, ModelParams::Zero(m)).vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-12);
}

TEST_P(ConvertPy2Test, OlderChumpyStateAnd00781DataFileAnd105DimPrior) {
  const ScriptRun run = Convert("--pkl " + In("model35.pkl") + " --data-pkl " + In("data_00781.pkl") + " --pose-prior-pkl " +
                          In("prior105.pkl") + " --out " + Out("m.npz"));
  ASSERT_EQ(run.rc, 0) << run.out;
  EXPECT_NE(run.out.find("from the 00781 data (cluster_means, cluster_cov, eigenvalues, shape_space_std)"),
            std::string::npos)
      << run.out;
  const NpzArchive out = ReadNpz(dir_ / "m.npz");
  const auto dims = out.at("pose_prior_dims").ToInt64();
  ASSERT_EQ(dims.size(), 105u);
  EXPECT_EQ(dims.front(), 0);
  const auto cov = out.at("pose_prior_cov").ToDoubles();
  const auto cov_expected = ReadNpz(in_ / "expected.npz").at("prior105_cov").ToDoubles();
  for (size_t i = 0; i < cov.size(); i += 17) EXPECT_NEAR(cov[i], cov_expected[i], 1e-10);
}

TEST_P(ConvertPy2Test, NamesEachSmalFamilyByContent) {
  const std::map<std::string, std::pair<std::string, int>> kinds = {
      {"model33.pkl", {"found SMAL CVPR 2017 (smal_CVPR2017.pkl: 33 joints)", 33}},
      {"plus.pkl", {"found SMAL+ (35 joints, 145 shape coefficients)", 35}},
      {"hsmal.pkl", {"found hSMAL (36-joint horse model)", 36}}};
  for (const auto& [file, expected] : kinds) {
    const ScriptRun run = Convert("--pkl " + In(file) + " --out " + Out(file + ".npz"));
    ASSERT_EQ(run.rc, 0) << file << ": " << run.out;
    EXPECT_NE(run.out.find(expected.first), std::string::npos) << run.out;
    EXPECT_EQ(LoadModel(dir_ / (file + ".npz")).num_joints(), expected.second);
  }
}

TEST_P(ConvertPy2Test, RefusesEveryNonModelKindWithWhatToDo) {
  const std::map<std::string, std::vector<std::string>> kinds = {
      {"fit.pkl", {"this is a SMAL fit (beta (5,), pose (105,), trans (3,))", "--fit", "paw4d-gen model pose"}},
      {"data_cvpr.pkl", {"SMAL CVPR 2017 shape data file", "--data-pkl"}},
      {"data_00781.pkl", {"35-joint SMAL shape data file (my_smpl_data_00781_4_all", "--data-pkl"}},
      {"prior102.pkl", {"a SMAL pose prior (mean_pose (102,))", "--pose-prior-pkl"}},
      {"uv.pkl", {"a UV layout of the SMAL template", "my_smpl_00781_4_all.pkl"}}};
  for (const auto& [file, needles] : kinds) {
    const ScriptRun run = Convert("--pkl " + In(file) + " --out " + Out("x.npz"));
    EXPECT_EQ(run.rc, 1) << file;
    EXPECT_FALSE(fs::exists(dir_ / "x.npz")) << file;
    for (const std::string& needle : needles) EXPECT_NE(run.out.find(needle), std::string::npos) << run.out;
    EXPECT_EQ(std::count(run.out.begin(), run.out.end(), '\n'), 1) << "one error line: " << run.out;
  }
  // A model given where a fit belongs, and a fit where a model's data file belongs.
  EXPECT_NE(Convert("--fit " + In("model35.pkl") + " --out " + Out("x.npz")).out.find("a SMAL-family model, not a fit"),
            std::string::npos);
  const ScriptRun wrong_data = Convert("--pkl " + In("model35.pkl") + " --data-pkl " + In("fit.pkl") + " --out " + Out("x.npz"));
  EXPECT_EQ(wrong_data.rc, 1);
  EXPECT_NE(wrong_data.out.find("--data-pkl"), std::string::npos) << wrong_data.out;
  EXPECT_NE(wrong_data.out.find("SMAL fit"), std::string::npos) << wrong_data.out;
  EXPECT_FALSE(fs::exists(dir_ / "x.npz"));
}

TEST_P(ConvertPy2Test, HostilePicklesRunNothing) {
  const ScriptRun evil = Convert("--pkl " + In("evil.pkl") + " --out " + Out("x.npz"));
  EXPECT_EQ(evil.rc, 1);
  EXPECT_NE(evil.out.find("refusing to load 'posix.system'"), std::string::npos) << evil.out;
  EXPECT_FALSE(fs::exists(in_ / "pwned"));
  const ScriptRun set = Convert("--pkl " + In("evil_set.pkl") + " --out " + Out("x.npz"));
  EXPECT_EQ(set.rc, 1);
  EXPECT_NE(set.out.find("refusing a set holding"), std::string::npos) << set.out;
  EXPECT_FALSE(fs::exists(dir_ / "x.npz"));
}

TEST_P(ConvertPy2Test, FitBecomesPoseParameters) {
  const ScriptRun run = Convert("--fit " + In("fit.pkl") + " --out " + Out("fit.npz"));
  ASSERT_EQ(run.rc, 0) << run.out;
  EXPECT_NE(run.out.find("found a SMAL fit: 5 shape coefficients, 35 joints"), std::string::npos) << run.out;
  const NpzArchive out = ReadNpz(dir_ / "fit.npz");
  const NpzArchive expected = ReadNpz(in_ / "expected.npz");
  EXPECT_EQ(out.at("betas").ToDoubles(), expected.at("fit_beta").ToDoubles());
  EXPECT_EQ(out.at("pose").shape, (std::vector<int64_t>{35, 3}));
  EXPECT_EQ(out.at("pose").ToDoubles(), expected.at("fit_pose").ToDoubles());
  EXPECT_EQ(out.at("trans").ToDoubles(), expected.at("fit_trans").ToDoubles());
}

INSTANTIATE_TEST_SUITE_P(Python2Protocols, ConvertPy2Test, ::testing::Values(0, 2));

}  // namespace
}  // namespace paw4d::model
