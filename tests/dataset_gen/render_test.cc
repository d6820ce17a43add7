// Blender integration (label "blender"; skipped when Blender cannot be run): a 2-frame 64×64
// sequence rendered end to end through blender_scripts/render_job.py passes validate (Blender's
// object-index mask and Z pass agree with the core rasteriser under the stored cameras), and an
// interrupted run resumed gives the same bytes as a clean one.
#include "dataset_gen/render.h"

#include <gtest/gtest.h>

#include <array>
#include <map>

#include "core/camera.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "dataset_gen/validate.h"
#include "tests/dataset_gen/depth_readers.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = Sha256File(e.path());
  files.erase(kProvenanceFile);  // the dataset's own absolute path: not part of its identity
  return files;
}

class BlenderRender : public ::testing::Test {
 protected:
  void SetUp() override {
    blender_ = ResolveBlender("");
    if (!BlenderAvailable(blender_)) GTEST_SKIP() << "Blender not found (" << blender_ << "); set PAW4D_BLENDER";
    testing::WriteSource(dir_ / "src", "doggieB1_walk", testing::BoxAnimal(2, 2, 0.3));
    PlanOptions po;
    po.source_dir = dir_ / "src";
    po.fps = 2;  // 2 frames = 1 s
    po.width = po.height = 64;
    po.samples = 4;
    po.camera_modes = {"follow", "fixed"};
    po.num_ablation = 0;
    WritePlan(dir_ / "plan.json", MakePlan(po));
    options_.plan = dir_ / "plan.json";
    options_.blender = blender_;
    options_.scripts_dir = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/blender_scripts";
  }
  std::string blender_;
  TempDir dir_;
  RenderOptions options_;
};

TEST_F(BlenderRender, EndToEndPassesValidate) {
  options_.out = dir_ / "ds";
  options_.max_jobs = 1;
  RenderSummary s = RenderDataset(options_);
  ASSERT_EQ(s.rendered, 1);
  EXPECT_GT(s.timings[0].blender_render_s, 0.0);
  options_.max_jobs = 0;
  RenderSummary rest = RenderDataset(options_);  // resume: the other job
  EXPECT_EQ(rest.skipped, 1);
  ASSERT_TRUE(rest.manifest_written);
  ValidateOptions vo;
  vo.dataset = dir_ / "ds";
  ValidateReport r = ValidateDataset(vo);
  EXPECT_TRUE(r.ok()) << r.Text();
  EXPECT_EQ(r.frames_checked, 4);
  EXPECT_GE(r.min_iou, 0.99);
  EXPECT_LE(r.max_depth_median_rel, 1e-3);
  fs::path seq = dir_ / "ds" / "doggieB1_walk_follow";
  cv::Mat rgb = ReadImage(seq / "rgb/000001.png");
  EXPECT_EQ(rgb.cols, 64);
  EXPECT_EQ(rgb.channels(), 3);
  Json meta = ReadJson(seq / "meta.json");
  EXPECT_EQ(meta["blender_version"].get<std::string>().substr(0, 1).find_first_of("0123456789"), 0u);
  EXPECT_EQ(meta["render"]["denoising"], false);
  // Same plan rendered again from scratch: byte-identical dataset (seeded Cycles, File Output
  // nodes, deterministic C++ writers).
  options_.out = dir_ / "again";
  RenderDataset(options_);
  EXPECT_EQ(Snapshot(dir_ / "again"), Snapshot(dir_ / "ds"));
  // A real rendered depth file: OpenCV's cv2.imread(path, IMREAD_UNCHANGED) and imageio (run by
  // the system's /usr/bin/python3) return the same depths as ReadExr, which validate checked
  // against the rasterised ground truth above.
  const std::string readers = testing::CompareDepthWithPythonReaders(seq / "depth/000001.exr", dir_.path());
  if (readers == "skip") GTEST_SKIP() << "/usr/bin/python3 lacks cv2 or imageio (scripts/install-deps.sh)";
  EXPECT_EQ(readers, "");
}

// External appearance through Blender: a textured rest-pose mesh (OBJ with UVs, texture image
// red on its back half u < 0.5 and blue on its front half) and per-vertex colours (all green)
// change the rendered colours where the texture says. Pixels are classified by the world x of
// their surface point (unprojected from the rendered depth with the stored camera), so the test
// checks that the texture lands on the right part of the body, not just somewhere.
TEST(BlenderAppearance, TexturedMeshAndVertexColoursReachThePixels) {
  const std::string blender = ResolveBlender("");
  if (!BlenderAvailable(blender)) GTEST_SKIP() << "Blender not found (" << blender << "); set PAW4D_BLENDER";
  TempDir dir;
  const Anime anime = testing::BoxAnimal(2, 2, 0.3);
  testing::WriteSource(dir / "src", "doggieB1_walk", anime);
  testing::WriteSource(dir / "src", "foxC2_walk", anime);
  const MatX3d& rest = anime.frames[0];
  const double x_lo = rest.col(0).minCoeff(), x_hi = rest.col(0).maxCoeff();
  Mesh textured;
  textured.vertices = rest;
  textured.faces = anime.faces;
  textured.uvs.resize(rest.rows(), 2);
  for (int i = 0; i < rest.rows(); ++i) textured.uvs.row(i) << (rest(i, 0) - x_lo) / (x_hi - x_lo), 0.5;
  fs::create_directories(dir / "app" / "doggieB1" / "split");
  WriteObj(dir / "app" / "doggieB1" / "split" / "mesh.obj", textured);
  cv::Mat texture(8, 32, CV_8UC3, cv::Scalar(20, 20, 230));                  // BGR: red ...
  texture(cv::Rect(16, 0, 16, 8)).setTo(cv::Scalar(230, 20, 20));           // ... blue for u >= 0.5
  WritePng(dir / "app" / "doggieB1" / "split" / "texture.png", texture);
  fs::create_directories(dir / "app" / "foxC2" / "green");
  std::vector<double> green;
  for (int i = 0; i < rest.rows(); ++i) green.insert(green.end(), {0.02, 0.5, 0.02});
  WriteNpy(dir / "app" / "foxC2" / "green" / "colors.npy", NpyArray::FromDoubles(green, {rest.rows(), 3}, DType::kFloat32));
  PlanOptions po;
  po.source_dir = dir / "src";
  po.appearance_dir = dir / "app";
  po.fps = 2;
  po.width = 64;
  po.height = 48;
  po.samples = 4;
  po.camera_modes = {"fixed"};
  po.num_ablation = 0;
  WritePlan(dir / "plan.json", MakePlan(po));
  RenderOptions ro;
  ro.plan = dir / "plan.json";
  ro.out = dir / "ds";
  ro.blender = blender;
  ro.scripts_dir = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", PAW4D_TEST_SOURCE_DIR) + "/blender_scripts";
  ASSERT_TRUE(RenderDataset(ro).manifest_written);
  // Mean colour (linear-ish 8-bit BGR as rendered) of the animal's pixels by body half.
  auto halves = [&](const std::string& seq) {
    const fs::path s = dir / "ds" / seq;
    const Camera cam = ReadCameras(s / "cameras.json").frames[0];
    const cv::Mat rgb = ReadImage(s / "rgb/000000.png"), mask = ReadMask(s / "mask/000000.png");
    const cv::Mat depth = ReadExr(s / "depth/000000.exr");
    const double x_mid = 0.5 * (x_lo + x_hi) + ReadJson(s / "meta.json")["source"]["placement"]["translation"][0].get<double>();
    std::array<cv::Vec3d, 2> sum{};
    std::array<int, 2> n{};
    for (int v = 0; v < rgb.rows; ++v)
      for (int u = 0; u < rgb.cols; ++u) {
        if (!mask.at<uint8_t>(v, u)) continue;
        const double z = depth.at<float>(v, u);
        const Vec3d x_cam((u - cam.intrinsics.cx) / cam.intrinsics.fx * z, (v - cam.intrinsics.cy) / cam.intrinsics.fy * z, z);
        const Vec3d x_world = cam.world_from_camera * x_cam;
        const double dx = x_world.x() - x_mid;
        if (std::abs(dx) < 0.08) continue;  // near the texture's edge
        const int half = dx > 0 ? 1 : 0;     // 0: back (u < 0.5, red), 1: front (blue)
        const cv::Vec3b p = rgb.at<cv::Vec3b>(v, u);
        sum[half] += cv::Vec3d(p[0], p[1], p[2]);
        ++n[half];
      }
    for (int h = 0; h < 2; ++h) sum[h] /= std::max(n[h], 1);
    return std::make_pair(sum, n);
  };
  const auto [dog, dog_n] = halves("doggieB1_walk_fixed");
  ASSERT_GT(dog_n[0], 5);
  ASSERT_GT(dog_n[1], 5);
  EXPECT_GT(dog[0][2], 2 * dog[0][0]) << "back half should be red (BGR " << dog[0] << ")";
  EXPECT_GT(dog[1][0], 2 * dog[1][2]) << "front half should be blue (BGR " << dog[1] << ")";
  const auto [fox, fox_n] = halves("foxC2_walk_fixed");
  for (int h = 0; h < 2; ++h)
    if (fox_n[h] > 5) {
      EXPECT_GT(fox[h][1], 2 * std::max(fox[h][0], fox[h][2])) << "green expected, BGR " << fox[h];
    }
  const Json meta = ReadJson(dir / "ds" / "doggieB1_walk_fixed" / "meta.json");
  EXPECT_EQ(meta["texture"]["source"], "appearance");
  EXPECT_EQ(meta["texture"]["name"], "split");
  ValidateOptions vo;
  vo.dataset = dir / "ds";
  EXPECT_TRUE(ValidateDataset(vo).ok());
}

}  // namespace
}  // namespace paw4d::gen
