// paw4d-import dataset pferd on a folder in PFERD's own layout (tests/baselines_io/
// make_pferd_fixture.py: tiny MJPG/mp4v videos written with OpenCV, a tiny 36-joint hSMAL-like
// model, OpenCV-distorted cameras, 240 Hz fits): the GT meshes equal numpy's LBS at every 4th
// mocap frame, a known vertex lands on the expected pixel of the undistorted frame through the
// converted pinhole camera, `paw4d-gen validate` accepts the dataset and `paw4d-eval` scores
// PA-MPJPE; subsampling mismatches, missing frames and missing files give clear errors; the
// protocol's seeded choice covers every horse.
#include "baselines_io/pferd.h"

#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "baselines_io/common.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "model/model.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::TempDir;

constexpr const char* kGood = "20201129_ID_3_0004_Miqus_65_20715";
constexpr const char* kMissing = "20201129_ID_3_0005_Miqus_65_20715";
constexpr const char* kTooLong = "20201129_ID_3_0006_Miqus_65_20715";

class PferdTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string python = paw4d::testing::SystemPythonWith("cv2");
    if (python.empty()) GTEST_SKIP() << "/usr/bin/python3 with cv2 (OpenCV) not available";
    const std::string source = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".");
    ASSERT_EQ(paw4d::testing::RunCommand(python + " " + source + "/tests/baselines_io/make_pferd_fixture.py " +
                                         dir_.path().string()),
              0);
    expected_ = ReadNpz(dir_ / "expected.npz");
  }
  PferdOptions Options(const std::string& video, const std::string& out = "dataset") const {
    PferdOptions o;
    o.root = dir_ / "pferd";
    o.model = dir_ / "hsmal.npz";
    o.out = dir_ / out;
    o.videos = {video};
    return o;
  }
  std::vector<double> Expected(const std::string& key) const { return expected_.at(key).ToDoubles(); }

  TempDir dir_;
  NpzArchive expected_;
};

TEST_F(PferdTest, ConvertsIntoADatasetWhoseGtProjectsOntoTheFrames) {
  const PferdSummary s = ConvertPferd(Options(kGood));
  ASSERT_EQ(s.sequences, std::vector<std::string>{kGood});
  EXPECT_EQ(s.frames, 6);
  const fs::path seq = dir_ / "dataset" / kGood;
  const Json meta = ReadJson(seq / "meta.json");
  EXPECT_EQ(meta["species"], "horse");
  EXPECT_EQ(meta["source"]["mocap_frames_per_video_frame"], 4);
  EXPECT_EQ(meta["capture"]["kind"], "real");
  EXPECT_TRUE(meta["capture"]["missing_frames"].empty());
  const Json manifest = ReadJson(dir_ / "dataset" / "manifest.json");
  EXPECT_EQ(manifest["format"], "paw4d.dataset");
  EXPECT_EQ(manifest["num_frames"], 6);

  // GT meshes: the fit at mocap frames 0, 4, 8, ... posed with the model (numpy LBS).
  const auto verts = Expected("20201129_ID_3_0004_vertices");
  const model::ArticulatedModel m = model::LoadModel(dir_ / "hsmal.npz");
  const int V = m.num_vertices();
  for (int f = 0; f < 6; ++f) {
    const Mesh mesh = ReadMesh(seq / "mesh" / FrameFileName(f, ".ply"));
    ASSERT_EQ(mesh.num_vertices(), V);
    double worst = 0;
    for (int i = 0; i < V; ++i)
      for (int c = 0; c < 3; ++c)
        worst = std::max(worst, std::abs(mesh.vertices(i, c) - verts[(static_cast<size_t>(f) * V + i) * 3 + c]));
    EXPECT_LT(worst, 2e-6) << "frame " << f;  // float32 PLY
  }
  const NpyArray joints = ReadNpy(seq / "joints.npy");
  EXPECT_EQ(joints.shape, (std::vector<int64_t>{6, 36, 3}));

  // Cameras: PFERD's X_cam = R·X + T with K; the dataset's pinhole camera projects vertex 0
  // where numpy's pinhole projection puts it, and the white dot drawn there through the
  // distorted camera is found at that pixel of the undistorted frame.
  const CameraSequence cams = ReadCameras(seq / "cameras.json");
  ASSERT_EQ(cams.frames.size(), 6u);
  const auto dots = Expected("20201129_ID_3_0004_dot");
  for (int f = 0; f < 6; ++f) {
    const Vec3d v0(verts[static_cast<size_t>(f) * V * 3], verts[static_cast<size_t>(f) * V * 3 + 1],
                   verts[static_cast<size_t>(f) * V * 3 + 2]);
    const Vec2d px = cams.frames[f].Project(v0);
    EXPECT_NEAR(px.x(), dots[2 * f], 1e-6);
    EXPECT_NEAR(px.y(), dots[2 * f + 1], 1e-6);
    const cv::Mat rgb = ReadImage(seq / "rgb" / FrameFileName(f, ".png"));
    cv::Point brightest;
    int best = -1;
    for (int y = 0; y < rgb.rows; ++y)
      for (int x = 0; x < rgb.cols; ++x) {
        const cv::Vec3b p = rgb.at<cv::Vec3b>(y, x);
        if (p[0] + p[1] + p[2] > best) {
          best = p[0] + p[1] + p[2];
          brightest = {x, y};
        }
      }
    EXPECT_LT(std::hypot(brightest.x - px.x(), brightest.y - px.y()), 1.6) << "frame " << f;
    // The silhouette covers the projected vertex too.
    const cv::Mat mask = ReadMask(seq / "mask" / FrameFileName(f, ".png"));
    EXPECT_EQ(mask.at<uint8_t>(static_cast<int>(std::lround(px.y())) + 3, static_cast<int>(std::lround(px.x()))), 255);
  }
}

TEST_F(PferdTest, ValidateAcceptsItAndEvalScoresPaMpjpe) {
  const std::string gen = paw4d::testing::ToolPath("paw4d-gen"), eval = paw4d::testing::ToolPath("paw4d-eval");
  if (!fs::exists(gen) || !fs::exists(eval)) GTEST_SKIP() << "paw4d-gen / paw4d-eval not built";
  ConvertPferd(Options(kGood));
  const fs::path data = dir_ / "dataset";
  ASSERT_EQ(paw4d::testing::RunCommand(gen + " validate " + data.string() + " > " + (dir_ / "v.txt").string() + " 2>&1"), 0)
      << std::ifstream(dir_ / "v.txt").rdbuf();

  // A prediction: the GT meshes and joints under a similarity transform (PA-MPJPE 0), plus
  // joint 5 moved 10 mm in frame 0 only.
  const fs::path seq = data / kGood;
  std::vector<Mesh> meshes;
  std::vector<MatX3d> joints;
  const NpyArray gt_joints = ReadNpy(seq / "joints.npy");
  const auto j = gt_joints.ToDoubles();
  const Mat3d R = Eigen::AngleAxisd(0.4, Vec3d(0.3, 0.2, 0.9).normalized()).toRotationMatrix();
  for (int f = 0; f < 6; ++f) {
    Mesh mesh = ReadMesh(seq / "mesh" / FrameFileName(f, ".ply"));
    for (int i = 0; i < mesh.num_vertices(); ++i)
      mesh.vertices.row(i) = (1.7 * R * mesh.vertices.row(i).transpose() + Vec3d(1, 2, 3)).transpose();
    meshes.push_back(mesh);
    MatX3d jf(36, 3);
    for (int k = 0; k < 36; ++k)
      jf.row(k) = (1.7 * R * Vec3d(j[(f * 36 + k) * 3], j[(f * 36 + k) * 3 + 1], j[(f * 36 + k) * 3 + 2]) +
                   Vec3d(1, 2, 3))
                      .transpose();
    joints.push_back(jf);
  }
  PredictionInfo info;
  info.method = "gt-similarity";
  info.mesh_frame = "world";
  info.joint_layout = "smal35";  // same joint count: identity pairs
  info.uses_gt_cameras = true;    // GT moved by a similarity, rendered with the dataset's cameras
  PredictionWriter(dir_ / "pred", info).WriteSequence(kGood, meshes, nullptr, joints);
  const fs::path results = dir_ / "results.json";
  ASSERT_EQ(paw4d::testing::RunCommand(eval + " --pred " + (dir_ / "pred").string() + " --gt " + data.string() +
                                       " --out " + results.string() + " > " + (dir_ / "e.txt").string() + " 2>&1"),
            0)
      << std::ifstream(dir_ / "e.txt").rdbuf();
  const Json r = ReadJson(results);
  ASSERT_EQ(r["sequences"].size(), 1u);
  const Json& metrics = r["sequences"][0]["metrics"];
  ASSERT_TRUE(metrics["pa_mpjpe"].is_number()) << r["sequences"][0].dump();
  EXPECT_LT(metrics["pa_mpjpe"].get<double>(), 1e-2);  // mm: float32 round-off only
}

TEST_F(PferdTest, MismatchesAndMissingInputsAreClearErrors) {
  // 24 + 2 mocap frames at 240 Hz give 7 frames at 60 fps: the video has 6.
  paw4d::testing::ExpectError<FormatError>([&] { ConvertPferd(Options(kTooLong)); },
                                           "give 7 frames at 60 fps (every 4th), the video has 6");
  // Frame 2's mocap frame has no fit.
  paw4d::testing::ExpectError<FormatError>([&] { ConvertPferd(Options(kMissing)); }, "1 of the frames");
  PferdOptions keep = Options(kMissing, "kept");
  keep.allow_missing = true;
  ConvertPferd(keep);
  EXPECT_EQ(ReadJson(dir_ / "kept" / kMissing / "meta.json")["capture"]["missing_frames"], Json::array({2}));
  // Missing files name themselves; nothing is written.
  fs::remove(dir_ / "pferd/ID_3/SEGMENT_DATA" / (std::string(kGood) + "_seg.mp4"));
  paw4d::testing::ExpectError<IoError>([&] { ConvertPferd(Options(kGood, "none")); }, "PFERD silhouette video");
  EXPECT_FALSE(fs::exists(dir_ / "none"));
  paw4d::testing::ExpectError<UsageError>([&] { ConvertPferd(Options("ID_3_0004")); }, "is not a PFERD video name");
}

TEST(PferdFrames, EveryIntervalThFitIsAVideoFrame) {
  const PferdFrameMap m = MapPferdFrames(238, 240, 60, 60, {8, 9}, "t");
  EXPECT_EQ(m.interval, 4);
  EXPECT_EQ(m.mocap_frame[3], 12);
  EXPECT_EQ(m.missing, std::vector<int>{2});  // mocap 9 is between video frames
  EXPECT_EQ(MapPferdFrames(240, 240, 30, 30, {}, "t").interval, 8);
  paw4d::testing::ExpectError<FormatError>([] { MapPferdFrames(240, 240, 25, 10, {}, "t"); }, "whole multiple");
}

TEST(PferdProtocol, SeededChoiceCoversEveryHorse) {
  std::vector<std::string> names;  // 130 videos: 26 trials × 5 cameras over 5 horses
  for (int t = 0; t < 26; ++t)
    for (const char* cam : {"Miqus_50_23416", "Miqus_61_23417", "Miqus_64_23414", "Miqus_65_20715", "Miqus_66_21386"})
      names.push_back(fmt::format("2020112{}_ID_{}_{:04d}_{}", 8 + t % 2, 1 + t % 5, t, cam));
  const auto a = PferdProtocolVideos(names, {}, 26, 2024, 5);
  ASSERT_EQ(a.size(), 26u);
  std::set<int> horses;
  for (const auto& n : a) horses.insert(ParsePferdVideoName(n).horse);
  EXPECT_EQ(horses.size(), 5u);
  EXPECT_EQ(a, PferdProtocolVideos(names, {}, 26, 2024, 5));  // deterministic
  EXPECT_NE(a, PferdProtocolVideos(names, {}, 26, 7, 5));
  EXPECT_EQ(std::set<std::string>(a.begin(), a.end()).size(), 26u);
  std::vector<std::string> four;
  for (const auto& n : names)
    if (ParsePferdVideoName(n).horse != 5) four.push_back(n);
  paw4d::testing::ExpectError<ValueError>([&] { PferdProtocolVideos(four, {}, 26, 2024, 5); }, "of 4 horses");
  const PferdVideo v = ParsePferdVideoName("20201128_ID_2_0010_Miqus_65_20715");
  EXPECT_EQ(v.trial, "20201128_ID_2_0010");
  EXPECT_EQ(v.horse, 2);
  EXPECT_EQ(v.serial, "20715");
  EXPECT_EQ(DessieClips().size(), 5u);
}

// --protocol is parsed once (the command line): each name parses back to its value, the manifest
// names the --video choice "videos", a bad word is one UsageError naming the option, and Check()
// still rejects --video with a protocol and neither.
TEST(PferdProtocol, NamesRoundTripAndCheckNeedsVideosOrAProtocol) {
  for (PferdProtocol p : {PferdProtocol::kVideos, PferdProtocol::kPaper, PferdProtocol::kDessie})
    EXPECT_EQ(ParsePferdProtocol(PferdProtocolName(p)), p);
  EXPECT_STREQ(PferdProtocolName(PferdProtocol::kVideos), "videos");
  paw4d::testing::ExpectError<UsageError>([] { ParsePferdProtocol("dessy"); }, "--protocol");
  PferdOptions o;
  o.root = "pferd";
  o.model = "hsmal.npz";
  o.out = "out";
  paw4d::testing::ExpectError<UsageError>([&] { o.Check(); }, "--video NAME");
  o.protocol = PferdProtocol::kPaper;
  EXPECT_NO_THROW(o.Check());
  o.videos = {"20201128_ID_2_0010_Miqus_65_20715"};
  paw4d::testing::ExpectError<UsageError>([&] { o.Check(); }, "exclude each other");
}

TEST(PferdJointMap, RestPoseCorrespondenceSkipsTheExtraJoint) {
  // "to" = the "from" skeleton scaled ×1.8 and shifted, with one extra joint inserted at index 16
  // (as hSMAL adds one joint to SMAL's 35) far from every other joint.
  MatX3d from_v(4, 3), from_j(35, 3);
  from_v << -1.2, -0.3, 0, 1.3, 0.3, 0.9, 0, 0, 0.2, 0.5, 0.1, 0.4;
  for (int k = 0; k < 35; ++k) from_j.row(k) << -1.0 + 2.0 * k / 34, 0.1 * std::sin(k), 0.3 + 0.02 * (k % 7);
  MatX3d to_j(36, 3), to_v = (1.8 * from_v).rowwise() + Eigen::RowVector3d(0.4, -2, 1);
  for (int k = 0, t = 0; t < 36; ++t) {
    if (t == 16) {
      to_j.row(t) = 1.8 * Eigen::RowVector3d(0.1, 0.9, 2.0) + Eigen::RowVector3d(0.4, -2, 1);
      continue;
    }
    to_j.row(t) = 1.8 * from_j.row(k++) + Eigen::RowVector3d(0.4, -2, 1);
  }
  const auto pairs = JointMapByRestPose(from_j, from_v, to_j, to_v);
  ASSERT_EQ(pairs.size(), 35u);
  for (const auto& [a, b] : pairs) EXPECT_EQ(b, a < 16 ? a : a + 1);
}

}  // namespace
}  // namespace paw4d::io
