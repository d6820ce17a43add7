// Prediction directories written by the importers pass the prediction format's validator
// (formats::CheckPrediction, what paw4d-eval check runs), with and without the dataset.
#include <gtest/gtest.h>

#include <random>

#include "baselines_io/methods.h"
#include "formats/prediction.h"
#include "fixtures.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;
using namespace paw4d::io::testing;

std::string Joined(const std::vector<std::string>& problems) {
  std::string s;
  for (const auto& p : problems) s += p + "\n";
  return s;
}

TEST(Interop, ImportedPredictionsPassTheEvaluatorCheck) {
  TempDir tmp;
  const int T = 3, W = 160, H = 120;
  Mesh m = TestMesh(0.4);
  m.vertices.col(2).array() -= 10;  // AniMer OBJ: OpenGL camera, in front is −z
  for (int t = 0; t < T; ++t) WriteText(tmp / "animer" / fmt::format("im{}_0.obj", t), ObjText(m.vertices, m.faces));
  CameraSequence gt;
  std::mt19937 rng(3);
  for (int t = 0; t < T; ++t) {
    Camera c;
    c.intrinsics = Intrinsics::FromFocal(200, W, H);
    c.world_from_camera.linear() = RandomRotation(rng);
    gt.frames.push_back(c);
  }
  WriteMiniDataset(tmp / "ds", "fox_walk_fixed", gt);
  AnimerOptions o;
  o.input = tmp / "animer";
  o.out = tmp / "pred";
  o.seq = "fox_walk_fixed";
  o.dataset = tmp / "ds";
  ImportAnimer(o);
  EXPECT_EQ(Joined(formats::CheckPrediction(o.out, std::nullopt)), "");
  EXPECT_EQ(Joined(formats::CheckPrediction(o.out, tmp / "ds")), "");
  formats::PredictionManifest pm = formats::ReadPredictionManifest(o.out);
  EXPECT_EQ(pm.method, "AniMer");
  EXPECT_EQ(pm.mesh_frame, "camera");
  EXPECT_TRUE(pm.scale_free);
  // Format 1.1.0: a single-image method places nothing in a world; the dataset is recorded.
  EXPECT_EQ(pm.places_in_world, std::optional<bool>(false));
  EXPECT_EQ(pm.dataset_sha256, Sha256File(tmp / "ds" / "manifest.json"));
  EXPECT_EQ(fs::absolute(pm.dataset_path), fs::absolute(tmp / "ds").lexically_normal());
  // The checker does see problems in our output (a removed frame).
  fs::remove(o.out / o.seq / "mesh" / "000001.ply");
  EXPECT_NE(Joined(formats::CheckPrediction(o.out, tmp / "ds")), "");
}

}  // namespace
}  // namespace paw4d::io
