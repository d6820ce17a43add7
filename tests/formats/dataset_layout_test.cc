// The dataset layout of docs/formats/dataset.md, spelled by formats/dataset_layout.h: every
// path the header builds is the one the page documents.
#include "formats/dataset_layout.h"

#include <gtest/gtest.h>

namespace paw4d::formats {
namespace {

TEST(DatasetLayout, PathsAreTheDocumentedOnes) {
  const SequenceLayout seq = SequenceAt("DATASET", "foxAB1_walk_follow");
  EXPECT_EQ(seq.dir, fs::path("DATASET/foxAB1_walk_follow"));
  EXPECT_EQ(seq.Rgb(0), fs::path("DATASET/foxAB1_walk_follow/rgb/000000.png"));
  EXPECT_EQ(seq.Mask(7), fs::path("DATASET/foxAB1_walk_follow/mask/000007.png"));
  EXPECT_EQ(seq.Depth(12), fs::path("DATASET/foxAB1_walk_follow/depth/000012.exr"));
  EXPECT_EQ(seq.Mesh(123456), fs::path("DATASET/foxAB1_walk_follow/mesh/123456.ply"));
  EXPECT_EQ(seq.Render(3), fs::path("DATASET/foxAB1_walk_follow/render/000003.png"));
  EXPECT_EQ(seq.Cameras(), fs::path("DATASET/foxAB1_walk_follow/cameras.json"));
  EXPECT_EQ(seq.Meta(), fs::path("DATASET/foxAB1_walk_follow/meta.json"));
  EXPECT_EQ(seq.Joints(), fs::path("DATASET/foxAB1_walk_follow/joints.npy"));
  EXPECT_EQ(seq.Trajectory(), fs::path("DATASET/foxAB1_walk_follow/trajectory.npy"));
  EXPECT_EQ(seq.Transforms(), fs::path("DATASET/foxAB1_walk_follow/transforms.json"));
  EXPECT_EQ(fs::path("DATASET") / layout::kManifestFile, fs::path("DATASET/manifest.json"));
  EXPECT_EQ(fs::path("DATASET") / layout::kPlanCopyFile, fs::path("DATASET/plan.json"));
}

}  // namespace
}  // namespace paw4d::formats
