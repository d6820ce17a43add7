// Frame matching, text parsing, crop intrinsics and the DLT camera fit.
#include "baselines_io/common.h"

#include <gtest/gtest.h>

#include <random>

#include "core/errors.h"
#include "core/version.h"
#include "fixtures.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;
using namespace paw4d::io::testing;

void Touch(const fs::path& p) { WriteText(p, "x"); }

TEST(NaturalLess, NumbersByValue) {
  EXPECT_TRUE(NaturalLess("f2.obj", "f10.obj"));
  EXPECT_FALSE(NaturalLess("f10.obj", "f2.obj"));
  EXPECT_TRUE(NaturalLess("a_9_0.obj", "a_10_0.obj"));
  EXPECT_TRUE(NaturalLess("img001", "img002"));
  EXPECT_FALSE(NaturalLess("same", "same"));
}

TEST(MatchFrameFiles, NaturalOrderAndCounts) {
  TempDir tmp;
  for (int i : {0, 1, 2, 10, 11}) Touch(tmp / fmt::format("img{}_0.obj", i));
  Touch(tmp / "img3_1.obj");  // another detection: not selected
  Touch(tmp / "notes.txt");
  FrameMatchOptions o;
  auto files = MatchFrameFiles(tmp.path(), ".*_0\\.obj", o, "AniMer OBJ");
  ASSERT_EQ(files.size(), 5u);
  EXPECT_EQ(files[3].filename(), "img10_0.obj");  // natural, not lexicographic (img10 < img2)
  o.num_frames = 6;
  try {
    MatchFrameFiles(tmp.path(), ".*_0\\.obj", o, "AniMer OBJ");
    FAIL() << "expected a missing-frame error";
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("missing"), std::string::npos) << e.what();
  }
  o.num_frames = 4;
  EXPECT_THROW(MatchFrameFiles(tmp.path(), ".*_0\\.obj", o, "AniMer OBJ"), ValueError);  // one extra
}

TEST(MatchFrameFiles, PatternWithFirstFrame) {
  TempDir tmp;
  for (int i = 5; i < 9; ++i) Touch(tmp / fmt::format("frame_{:04d}.png", i));
  FrameMatchOptions o;
  o.pattern = "frame_(\\d+)\\.png";
  o.first_frame = 5;
  auto files = MatchFrameFiles(tmp.path(), "", o, "mask");
  ASSERT_EQ(files.size(), 4u);
  EXPECT_EQ(files[0].filename(), "frame_0005.png");
  EXPECT_EQ(files[3].filename(), "frame_0008.png");
  // A gap is reported by frame number.
  fs::remove(tmp / "frame_0006.png");
  try {
    MatchFrameFiles(tmp.path(), "", o, "mask");
    FAIL();
  } catch (const ValueError& e) {
    EXPECT_NE(std::string(e.what()).find("frames 1"), std::string::npos) << e.what();
  }
  Touch(tmp / "frame_0006.png");
  o.num_frames = 3;  // frame 3 (file 8) is extra
  EXPECT_THROW(MatchFrameFiles(tmp.path(), "", o, "mask"), ValueError);
  // Duplicates: two files for frame 0.
  o.num_frames = -1;
  Touch(tmp / "frame_05.png");
  EXPECT_THROW(MatchFrameFiles(tmp.path(), "", o, "mask"), ValueError);
  // A pattern without a capture group is a usage error.
  o.pattern = "frame_\\d+\\.png";
  EXPECT_THROW(MatchFrameFiles(tmp.path(), "", o, "mask"), UsageError);
  o.pattern = "frame_((\\d+)";
  EXPECT_THROW(MatchFrameFiles(tmp.path(), "", o, "mask"), UsageError);
}

TEST(ReadNumberRows, SeparatorsAndErrors) {
  TempDir tmp;
  WriteText(tmp / "a.txt", "# header\n1, 2.5 ,3e-1\n[4 5 6]\n\n");
  auto rows = ReadNumberRows(tmp / "a.txt", 3);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_DOUBLE_EQ(rows[0][2], 0.3);
  EXPECT_DOUBLE_EQ(rows[1][0], 4);
  WriteText(tmp / "b.txt", "1 2\n3\n");
  EXPECT_THROW(ReadNumberRows(tmp / "b.txt", -1), FormatError);
  WriteText(tmp / "c.txt", "1 x 2\n");
  EXPECT_THROW(ReadNumberRows(tmp / "c.txt", -1), FormatError);
  EXPECT_EQ(ReadNumbers(tmp / "b.txt").size(), 3u);
  EXPECT_THROW(ReadNumbers(tmp / "missing.txt"), IoError);
}

TEST(FullImageIntrinsicsFromCrop, MapsCropPixelsToFullPixels) {
  // A 256 crop of the box [100, 300) × [50, 250) (continuous coordinates): crop pixel
  // (continuous) u_c maps to 100 + u_c·200/256, then −0.5 for pixel centres.
  CropBox box{100, 50, 200, 200};
  Intrinsics k = FullImageIntrinsicsFromCrop(500, 128, 128, 256, box, 640, 480);
  Vec3d x(0.3, -0.2, 2.0);
  double uc = 500 * x.x() / x.z() + 128, vc = 500 * x.y() / x.z() + 128;
  Camera cam;
  cam.intrinsics = k;
  Vec2d uv = cam.ProjectFromCamera(x);
  EXPECT_NEAR(uv.x(), 100 + uc * 200 / 256 - 0.5, 1e-12);
  EXPECT_NEAR(uv.y(), 50 + vc * 200 / 256 - 0.5, 1e-12);
  EXPECT_EQ(k.width, 640);
  EXPECT_THROW(FullImageIntrinsicsFromCrop(500, 128, 128, 256, CropBox{0, 0, 0, 10}, 640, 480), ValueError);
}

TEST(FitProjectionDlt, RecoversKnownCamera) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  Mat3d K;
  K << 812.5, 0, 301.25, 0, 790.0, 222.75, 0, 0, 1;
  Isometry3d T = Isometry3d::Identity();
  T.linear() = RandomRotation(rng);
  T.translation() = Vec3d(0.2, -0.1, 6.0);
  const int n = 40;
  MatX3d pts(n, 3);
  MatX2d px(n, 2);
  for (int i = 0; i < n; ++i) {
    Vec3d p(u(rng), u(rng), u(rng));
    pts.row(i) = p.transpose();
    Vec3d q = K * (T * p);
    px.row(i) << q.x() / q.z(), q.y() / q.z();
  }
  DltCamera cam = FitProjectionDlt(pts, px, "test");
  EXPECT_LT((cam.K - K).norm(), 1e-6 * K.norm()) << cam.K;
  EXPECT_LT((cam.camera_from_object.linear() - T.linear()).norm(), 1e-8);
  EXPECT_LT((cam.camera_from_object.translation() - T.translation()).norm(), 1e-7);
  EXPECT_LT(cam.rms_px, 1e-6);
  // Mirrored image (y flipped about the principal point): no camera explains it.
  MatX2d mirrored = px;
  for (int i = 0; i < n; ++i) mirrored(i, 1) = 2 * K(1, 2) - px(i, 1);
  EXPECT_THROW(FitProjectionDlt(pts, mirrored, "test"), ValueError);
  // Coplanar points are degenerate.
  MatX3d flat = pts;
  flat.col(2).setZero();
  MatX2d flat_px(n, 2);
  for (int i = 0; i < n; ++i) {
    Vec3d q = K * (T * Vec3d(flat.row(i).transpose()));
    flat_px.row(i) << q.x() / q.z(), q.y() / q.z();
  }
  EXPECT_THROW(FitProjectionDlt(flat, flat_px, "test"), ValueError);
  EXPECT_THROW(FitProjectionDlt(pts.topRows(4), px.topRows(4), "test"), ValueError);
}

TEST(PredictionWriter, MergesSequencesAndRefusesAnotherMethod) {
  TempDir tmp;
  PredictionInfo info;
  info.method = "AniMer";
  PredictionWriter w(tmp / "pred", info);
  Mesh m = TestMesh();
  m.vertices.col(2).array() += 5;
  CameraSequence cams;
  cams.frames.resize(2);
  for (auto& c : cams.frames) c.intrinsics = Intrinsics::FromFocal(500, 64, 48);
  w.WriteSequence("a_walk_fixed", {m, m}, &cams);
  w.WriteSequence("b_run_orbit", {m, m}, &cams);
  Json manifest = ReadJson(tmp / "pred" / "manifest.json");
  EXPECT_EQ(manifest["format"], "paw4d.prediction");
  EXPECT_EQ(manifest["sequences"].size(), 2u);
  EXPECT_EQ(manifest["mesh_frame"], "camera");
  EXPECT_TRUE(fs::exists(tmp / "pred" / "a_walk_fixed" / "mesh" / "000001.ply"));
  EXPECT_EQ(ReadCameras(tmp / "pred" / "b_run_orbit" / "cameras.json").frames.size(), 2u);
  PredictionInfo other = info;
  other.method = "GenZoo";
  EXPECT_THROW(PredictionWriter(tmp / "pred", other).WriteSequence("c", {m}, nullptr), ValueError);
  EXPECT_THROW(w.WriteSequence("../escape", {m}, nullptr), UsageError);
}

TEST(MergePriorsManifest, KeepsKindsAndChecksSizes) {
  TempDir tmp;
  MergePriorsManifest(tmp.path(), "s", 10, 64, 48, "masks", Json{{"source", "sam"}}, Json::object());
  MergePriorsManifest(tmp.path(), "s", 10, 64, 48, "depth", Json{{"source", "megasam"}}, Json::object());
  Json m = ReadJson(tmp / "manifest.json");
  EXPECT_EQ(m["format"], "paw4d.priors");
  EXPECT_EQ(m["format_version"], kPriorsFormatVersion);
  EXPECT_TRUE(m["sequences"]["s"]["priors"].contains("masks"));
  EXPECT_TRUE(m["sequences"]["s"]["priors"].contains("depth"));
  EXPECT_EQ(m["sequences"]["s"]["num_frames"], 10);
  EXPECT_THROW(MergePriorsManifest(tmp.path(), "s", 11, 64, 48, "features", Json::object(), Json::object()), ValueError);
  EXPECT_THROW(MergePriorsManifest(tmp.path(), "s", 10, 32, 48, "features", Json::object(), Json::object()), ValueError);
}

}  // namespace
}  // namespace paw4d::io
