// Blender integration (label "blender"; skipped when Blender cannot be run): a 2-frame 64×64
// sequence rendered end to end through blender_scripts/render_job.py passes validate (Blender's
// object-index mask and Z pass agree with the core rasteriser under the stored cameras), and an
// interrupted run resumed gives the same bytes as a clean one.
#include "dataset_gen/render.h"

#include <gtest/gtest.h>

#include <map>

#include "core/image.h"
#include "dataset_gen/validate.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = Sha256File(e.path());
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
}

}  // namespace
}  // namespace paw4d::gen
