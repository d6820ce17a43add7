// Check() of the generator's stage option structs (AnimationOptions, AnimalBuildOptions,
// JointFitOptions), the demo's nested checks, and the species / action / camera-mode lists parsed
// once into enums on the command line: an unknown name is one usage-error line naming the flag,
// given before anything is written, and plan.json keeps the words.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>

#include "core/errors.h"
#include "core/fs.h"
#include "dataset_gen/animal_motion.h"
#include "dataset_gen/animal_rig.h"
#include "dataset_gen/plan.h"
#include "dataset_gen/prior_pose.h"
#include "dataset_gen/render_demo.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::ExpectError;

TEST(GenOptionChecks, AnimationAndBuildOptions) {
  EXPECT_NO_THROW(AnimationOptions{}.Check());
  EXPECT_NO_THROW((AnimationOptions{24, 24.0, 0}.Check()));  // the demo's
  EXPECT_NO_THROW((AnimationOptions{2, 2.0, 0}.Check()));    // the render test's 1 s
  ExpectError<ValueError>([] { AnimationOptions{1, 30.0, 0}.Check(); }, "--frames must be in [2, 100000] (got 1)");
  ExpectError<ValueError>([] { AnimationOptions{60, 0.0, 0}.Check(); }, "--fps must be in (0, 1000] (got 0)");
  ExpectError<ValueError>([] { AnimationOptions{60, std::numeric_limits<double>::quiet_NaN(), 0}.Check(); }, "--fps");
  ExpectError<ValueError>([] { AnimationOptions{60, 5000.0, 0}.Check(); }, "--fps must be in (0, 1000] (got 5000)");

  EXPECT_NO_THROW(AnimalBuildOptions{}.Check());
  EXPECT_NO_THROW(AnimalBuildOptions{5000}.Check());
  ExpectError<ValueError>([] { AnimalBuildOptions{999}.Check(); }, "--vertices must be in [1000, 200000] (got 999)");
  ExpectError<ValueError>([] { BuildAnimal(Species::kDog, 1, 0, AnimalBuildOptions{300000}); }, "--vertices");
}

TEST(GenOptionChecks, JointFitOptions) {
  EXPECT_NO_THROW(JointFitOptions{}.Check());
  JointFitOptions o;
  o.pose_regulariser = 1e-6;  // the prior-pose test's
  EXPECT_NO_THROW(o.Check());
  o.shape_regulariser = -1e-3;
  ExpectError<ValueError>([&] { o.Check(); }, "JointFitOptions.shape_regulariser must be >= 0 (got -0.001)");
  o = {};
  o.shape_rounds = -1;
  ExpectError<ValueError>([&] { o.Check(); }, "JointFitOptions.shape_rounds must be >= 0 (got -1)");
  o = {};
  o.frame_iterations = -1;
  ExpectError<ValueError>([&] { o.Check(); }, "JointFitOptions.frame_iterations");
}

TEST(GenOptionChecks, DemoChecksTheStagesItFills) {
  DemoOptions o;
  o.out = "demo";
  EXPECT_NO_THROW(o.Check());
  o.vertices = 500;  // AnimalBuildOptions, as a usage error of the demo
  ExpectError<UsageError>([&] { o.Check(); }, "--vertices must be in [1000, 200000] (got 500)");
  o.vertices = 6000;
  o.camera_modes.clear();
  ExpectError<UsageError>([&] { o.Check(); }, "--camera-modes is empty");
}

TEST(GenOptionChecks, PlanCameraModesAreEnumsWithTheSameWords) {
  PlanOptions o;
  EXPECT_EQ(CameraModeNames(o.camera_modes), (std::vector<std::string>{"follow", "fixed", "orbit"}));
  EXPECT_EQ(o.ToJson()["camera_modes"], Json::parse(R"(["follow", "fixed", "orbit"])"));
  o.camera_modes = {CameraMode::kOrbit, CameraMode::kOrbit};
  ExpectError<UsageError>([&] { o.Check(); }, "--camera-modes names 'orbit' twice");
  for (const CameraMode m : {CameraMode::kFollow, CameraMode::kFixed, CameraMode::kOrbit})
    EXPECT_EQ(ParseCameraMode(CameraModeName(m)), m);
}

// The real executable: an unknown name in a list option is exit code 2 with one line naming the
// flag, before the command creates its output.
TEST(GenOptionChecks, CommandListsAreParsedOnceBeforeAnyWork) {
  paw4d::testing::TempDir dir;
  const std::string gen = paw4d::testing::ToolPath("paw4d-gen");
  const fs::path err = dir / "stderr.txt";
  struct Case {
    std::string args, needle;
  };
  const Case cases[] = {
      {"animals --out " + (dir / "out").string() + " --species dog,cat", "--species: unknown species 'cat'"},
      {"animals --out " + (dir / "out").string() + " --actions walk,swim", "--actions: unknown action 'swim'"},
      {"demo --out " + (dir / "out").string() + " --camera-modes follow,zoom", "--camera-modes: unknown camera mode 'zoom'"},
      {"demo --out " + (dir / "out").string() + " --species puma,unicorn", "--species: unknown species 'unicorn'"},
      {"demo --out " + (dir / "out").string() + " --vertices 10", "--vertices must be in [1000, 200000] (got 10)"},
      {"plan --source " + dir.path().string() + " --out " + (dir / "out" / "plan.json").string() +
           " --camera-modes fixed,sideways",
       "--camera-modes: unknown camera mode 'sideways'"},
  };
  for (const Case& c : cases) {
    const std::string command = gen + " " + c.args + " 2> " + err.string();
    EXPECT_EQ(paw4d::testing::RunCommand(command), 2) << command;
    const std::string line = ReadFileBytes(err);
    EXPECT_NE(line.find(c.needle), std::string::npos) << line;
    EXPECT_EQ(std::count(line.begin(), line.end(), '\n'), 1) << line;
    EXPECT_FALSE(fs::exists(dir / "out")) << c.args;
  }
}

}  // namespace
}  // namespace paw4d::gen
