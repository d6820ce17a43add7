// `paw4d-gen model pose`: a SMAL fit pickle (Python 2 protocol-2 opcodes, converted with
// scripts/convert_smal_pkl.py --fit) poses a random SMAL-format model into a mesh whose vertices
// equal the LBS formula of docs/formats/model.md evaluated independently with numpy
// (tests/dataset_gen/make_pose_fixture.py); a fit of another joint count is refused.
#include <gtest/gtest.h>

#include "cli/cli.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "dataset_gen/commands.h"
#include "model/model.h"
#include "model/params_io.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

int RunGen(const std::vector<std::string>& args) {
  return RunTool({"paw4d-gen", "test"}, args, [](CLI::App& app) { AddModelCommand(app); });
}

class ModelPoseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    python_ = testing::SystemPythonWith("numpy");
    if (python_.empty()) GTEST_SKIP() << "/usr/bin/python3 with numpy not available";
    const std::string source = testing::EnvOr("PAW4D_SOURCE_DIR", ".");
    ASSERT_EQ(testing::RunCommand(python_ + " " + source + "/tests/dataset_gen/make_pose_fixture.py " +
                                  dir_.path().string()),
              0);
    script_ = source + "/scripts/convert_smal_pkl.py";
  }
  int ConvertFit(const std::string& pkl, const std::string& npz) {
    return testing::RunCommand(python_ + " " + script_ + " --fit " + (dir_ / pkl).string() + " --out " +
                               (dir_ / npz).string() + " > /dev/null 2>&1");
  }
  std::string python_, script_;
  testing::TempDir dir_;
};

TEST_F(ModelPoseTest, PosedMeshEqualsTheLbsFormula) {
  ASSERT_EQ(ConvertFit("fit.pkl", "fit.npz"), 0);
  const std::string model = (dir_ / "model.npz").string(), params = (dir_ / "fit.npz").string();
  ASSERT_EQ(RunGen({"model", "pose", "--model", model, "--params", params, "--out", (dir_ / "posed.obj").string()}), 0);
  const Mesh mesh = ReadMesh(dir_ / "posed.obj");
  const NpyArray expected = ReadNpy(dir_ / "expected.npy");
  ASSERT_EQ(mesh.num_vertices(), 30);
  ASSERT_EQ(mesh.num_faces(), 28);
  const auto e = expected.ToDoubles();
  double worst = 0;
  for (int i = 0; i < 30; ++i)
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(mesh.vertices(i, c) - e[3 * i + c]));
  EXPECT_LT(worst, 1e-9);

  // --scale s scales the posed mesh and the translation: s·(LBS + t).
  ASSERT_EQ(RunGen({"model", "pose", "--model", model, "--params", params, "--scale", "0.5", "--out",
                    (dir_ / "half.ply").string()}),
            0);
  const Mesh half = ReadMesh(dir_ / "half.ply");  // float32 PLY
  for (int i = 0; i < 30; ++i)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(half.vertices(i, c), 0.5 * e[3 * i + c], 1e-5);
}

TEST_F(ModelPoseTest, FitOfAnotherModelIsRefused) {
  ASSERT_EQ(ConvertFit("fit_wrong.pkl", "wrong.npz"), 0);
  EXPECT_NE(RunGen({"model", "pose", "--model", (dir_ / "model.npz").string(), "--params",
                    (dir_ / "wrong.npz").string(), "--out", (dir_ / "x.obj").string()}),
            0);
  EXPECT_FALSE(fs::exists(dir_ / "x.obj"));
  testing::ExpectError<FormatError>(
      [&] { model::LoadModelParams(dir_ / "wrong.npz", model::LoadModel(dir_ / "model.npz")); },
      "pose has 18 values (6 joints), the model has 5 joints");
}

}  // namespace
}  // namespace paw4d::gen
