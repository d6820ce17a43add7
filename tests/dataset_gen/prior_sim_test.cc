// paw4d-gen priors (dataset_gen/prior_sim.h): level 0 is the ground truth in a moved world
// (closed form), noise sizes are what the parameters say, determinism by seed, bad input.
#include "dataset_gen/prior_sim.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "tests/dataset_gen/priors_fixture.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::TempDir;

constexpr int kW = 64, kH = 48, kFrames = 6;

// A tiny dataset: one sequence with a camera circling a box-shaped "animal" (a disk in the
// mask, depth 2–3 m on it, terrain at 6 m in the lower half, sky = 0 elsewhere).
fs::path WriteTinyDataset(const fs::path& root, const std::string& name = "boxA1_walk_orbit") {
  const fs::path seq = root / name;
  fs::create_directories(seq / "mask");
  fs::create_directories(seq / "depth");
  CameraSequence cams;
  for (int t = 0; t < kFrames; ++t) {
    const double a = 0.3 * t;
    cams.frames.push_back(LookAt(Vec3d(3 * std::cos(a), 3 * std::sin(a), 1.0), Vec3d(0, 0, 0.4),
                                 Intrinsics::FromFocal(60, kW, kH)));
    cv::Mat mask = cv::Mat::zeros(kH, kW, CV_8U);
    cv::circle(mask, cv::Point(30 + t, 22), 9, cv::Scalar(255), -1);
    cv::Mat depth(kH, kW, CV_32F, cv::Scalar(0));
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        if (v > kH / 2) depth.at<float>(v, u) = 6.0f;
        if (mask.at<uint8_t>(v, u)) depth.at<float>(v, u) = 2.0f + 0.02f * static_cast<float>(u % 50);
      }
    WritePng(seq / "mask" / FrameFileName(t, ".png"), mask);
    WriteExrDepth(seq / "depth" / FrameFileName(t, ".exr"), depth);
  }
  WriteCameras(seq / "cameras.json", cams);
  testing::WriteOneSequenceManifests(root, name, kFrames, kW, kH);
  return root;
}

PriorSimOptions Options(const fs::path& dataset, const fs::path& out, double level, uint64_t seed = 7) {
  return testing::SimOptions(dataset, out, level, seed);
}

Similarity SimilarityFromJson(const Json& j) {
  Similarity w;
  w.scale = j.at("scale").get<double>();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) w.rotation(r, c) = j.at("rotation")[r][c].get<double>();
  for (int c = 0; c < 3; ++c) w.translation[c] = j.at("translation")[c].get<double>();
  return w;
}

TEST(PriorSimTest, LevelZeroIsTheGroundTruthInTheMovedWorld) {
  TempDir dir;
  const fs::path data = WriteTinyDataset(dir / "data");
  PriorSimOptions o = Options(data, dir / "priors", 0.0);
  o.world_scale = 3.0;
  const Json m = SimulatePriors(o);
  const std::string seq = "boxA1_walk_orbit";
  const Json& entry = m["sequences"][seq];
  const Similarity w = SimilarityFromJson(entry["simulation"]["prior_from_dataset"]);
  EXPECT_DOUBLE_EQ(w.scale, 3.0);
  EXPECT_LT((w.rotation * w.rotation.transpose() - Mat3d::Identity()).norm(), 1e-12);
  EXPECT_NEAR(w.rotation.determinant(), 1.0, 1e-12);
  EXPECT_EQ(entry["priors"]["cameras"]["scale"], "arbitrary");
  EXPECT_EQ(entry["priors"]["depth"]["scale_shared_with"], "cameras");

  const CameraSequence gt = ReadCameras(data / seq / "cameras.json");
  const CameraSequence prior = ReadCameras(dir / "priors" / seq / "cameras.json");
  ASSERT_EQ(prior.frames.size(), gt.frames.size());
  for (int t = 0; t < kFrames; ++t) {
    const Camera& g = gt.frames[t];
    const Camera& p = prior.frames[t];
    // Closed form: R_p = R·R_gt, c_p = s·R·c_gt + τ, K unchanged.
    EXPECT_LT((p.world_from_camera.linear() - w.rotation * g.world_from_camera.linear()).norm(), 1e-12);
    EXPECT_LT((p.center_in_world() - (3.0 * w.rotation * g.center_in_world() + w.translation)).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(p.intrinsics.fx, g.intrinsics.fx);
    // A world point projects to the same pixel in both worlds.
    const Vec3d x(0.2, -0.1, 0.5);
    EXPECT_LT((p.Project(w.Apply(x)) - g.Project(x)).norm(), 1e-9);

    const cv::Mat zg = ReadExr(data / seq / "depth" / FrameFileName(t, ".exr"));
    const cv::Mat zp = ReadExr(dir / "priors" / seq / "depth" / FrameFileName(t, ".exr"));
    const cv::Mat mg = ReadMask(data / seq / "mask" / FrameFileName(t, ".png"));
    const cv::Mat mp = ReadMask(dir / "priors" / seq / "masks" / FrameFileName(t, ".png"));
    EXPECT_EQ(cv::countNonZero(mg != mp), 0) << "frame " << t;
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) {
        const float g_z = zg.at<float>(v, u), p_z = zp.at<float>(v, u);
        // Sky (0) takes the frame's farthest depth (6 m) in the prior's unit; no pixel is empty.
        const float expected = 3.0f * (g_z > 0 ? g_z : 6.0f);
        ASSERT_NEAR(p_z, expected, 1e-6 * expected) << t << " " << u << "," << v;
      }
  }
}

TEST(PriorSimTest, DeterministicBySeedAndDifferentAcrossSeeds) {
  TempDir dir;
  const fs::path data = WriteTinyDataset(dir / "data");
  SimulatePriors(Options(data, dir / "a", 2.0, 11));
  SimulatePriors(Options(data, dir / "b", 2.0, 11));
  SimulatePriors(Options(data, dir / "c", 2.0, 12));
  const std::string seq = "boxA1_walk_orbit";
  for (const char* f : {"cameras.json", "depth/000003.exr", "masks/000003.png"}) {
    EXPECT_EQ(ReadFileBytes(dir / "a" / seq / f), ReadFileBytes(dir / "b" / seq / f)) << f;
    EXPECT_NE(ReadFileBytes(dir / "a" / seq / f), ReadFileBytes(dir / "c" / seq / f)) << f;
  }
  // The manifests differ only in the tool's git hash, which is the same within one build.
  EXPECT_EQ(ReadJson(dir / "a" / "manifest.json"), ReadJson(dir / "b" / "manifest.json"));
  EXPECT_FALSE(fs::exists(dir / "a.partial"));
}

TEST(PriorSimTest, WorldScaleIsLogUniformInItsRange) {
  double lo = 1e9, hi = 0;
  for (uint64_t seed = 0; seed < 200; ++seed) {
    const Similarity w = RandomWorldSimilarity(seed);
    lo = std::min(lo, w.scale), hi = std::max(hi, w.scale);
    ASSERT_GE(w.scale, 0.2);
    ASSERT_LE(w.scale, 5.0);
  }
  EXPECT_LT(lo, 0.3);
  EXPECT_GT(hi, 3.5);
}

TEST(PriorSimTest, NoiseSizesAreWhatTheParametersSay) {
  // Cameras: per-frame rotation noise only; the angle between prior and truth (after removing the
  // world rotation) has the RMS of a 3-D Gaussian with σ per axis: σ·sqrt(3).
  CameraSequence gt;
  for (int t = 0; t < 400; ++t) gt.frames.push_back(LookAt(Vec3d(3, 0, 1), Vec3d::Zero(), Intrinsics::FromFocal(60, kW, kH)));
  PriorSimParams p;
  p.camera_rotation_deg = 0.5;
  Similarity w;  // identity
  const CameraSequence sim = SimulateCameras(gt, w, p, 5);
  double sum2 = 0;
  for (int t = 0; t < 400; ++t) {
    const Eigen::AngleAxisd d(gt.frames[t].world_from_camera.linear().transpose() * sim.frames[t].world_from_camera.linear());
    sum2 += d.angle() * d.angle();
    EXPECT_LT((sim.frames[t].center_in_world() - gt.frames[t].center_in_world()).norm(), 1e-12);
  }
  const double rms_deg = std::sqrt(sum2 / 400) * 180 / M_PI;
  EXPECT_NEAR(rms_deg, 0.5 * std::sqrt(3.0), 0.1);

  // Depth: log-normal per-pixel noise of σ = 0.05 on a constant 2 m plane, scale 2.
  PriorSimParams d;
  d.depth_noise = 0.05;
  const cv::Mat z(100, 100, CV_32F, cv::Scalar(2.0f));
  const cv::Mat zp = SimulateDepth(z, 2.0, d, 9);
  double s = 0, s2 = 0;
  for (int q = 0; q < 10000; ++q) {
    const double l = std::log(zp.ptr<float>()[q] / 4.0);
    s += l, s2 += l * l;
  }
  EXPECT_NEAR(s / 10000, 0.0, 0.003);
  EXPECT_NEAR(std::sqrt(s2 / 10000 - (s / 10000) * (s / 10000)), 0.05, 0.003);

  // Far clip: terrain beyond it takes the clip value.
  PriorSimParams f;
  f.depth_far_m = 4.0;
  cv::Mat zf(4, 4, CV_32F, cv::Scalar(6.0f));
  zf.at<float>(0, 0) = 1.5f;
  const cv::Mat zfp = SimulateDepth(zf, 1.0, f, 1);
  EXPECT_FLOAT_EQ(zfp.at<float>(0, 0), 1.5f);
  EXPECT_FLOAT_EQ(zfp.at<float>(3, 3), 4.0f);

  // Masks: a pure dilation of 2 px grows a disk of radius 10 to about radius 12.
  cv::Mat disk = cv::Mat::zeros(64, 64, CV_8U);
  cv::circle(disk, cv::Point(32, 32), 10, cv::Scalar(255), -1);
  PriorSimParams m;
  m.mask_offset_px = 2.0;
  // The per-sequence offset is uniform in [-2, 2]: across seeds the area spans erosion and dilation.
  double min_area = 1e9, max_area = 0;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    const auto out = SimulateMasks({disk}, m, seed);
    const double area = cv::countNonZero(out[0]);
    min_area = std::min(min_area, area), max_area = std::max(max_area, area);
  }
  const double area0 = cv::countNonZero(disk);
  EXPECT_LT(min_area, area0 * 0.85);
  EXPECT_GT(max_area, area0 * 1.15);
  EXPECT_LT(max_area, M_PI * 14 * 14);

  // Dropped frames repeat the previous mask, shifted ones are translated copies.
  PriorSimParams e;
  e.mask_drop_rate = 0.5;
  std::vector<cv::Mat> masks;
  for (int t = 0; t < 40; ++t) {
    cv::Mat mk = cv::Mat::zeros(32, 32, CV_8U);
    cv::rectangle(mk, cv::Rect(t % 20, 5, 8, 8), cv::Scalar(255), -1);
    masks.push_back(mk);
  }
  std::vector<std::string> events;
  const auto out = SimulateMasks(masks, e, 3, &events);
  int dropped = 0;
  for (int t = 1; t < 40; ++t)
    if (events[t] == "dropped") {
      ++dropped;
      EXPECT_EQ(cv::countNonZero(out[t] != out[t - 1]), 0);
    } else {
      EXPECT_EQ(cv::countNonZero(out[t] != masks[t]), 0);
    }
  EXPECT_GT(dropped, 8);
  EXPECT_LT(dropped, 32);
}

TEST(PriorSimTest, OverridesAndComponentLevels) {
  PriorSimOptions o;
  o.level = 2;
  o.depth_level = 0;
  o.params["mask_shift_px"] = 7;
  const PriorSimParams p = o.EffectiveParams();
  EXPECT_DOUBLE_EQ(p.camera_rotation_deg, 0.6);
  EXPECT_DOUBLE_EQ(p.depth_noise, 0.0);
  EXPECT_DOUBLE_EQ(p.depth_far_m, 0.0);
  EXPECT_DOUBLE_EQ(p.mask_offset_px, 2.0);
  EXPECT_DOUBLE_EQ(p.mask_shift_px, 7.0);
  EXPECT_DOUBLE_EQ(PriorSimParams::AtLevel(1).depth_far_m, 30.0);
}

TEST(PriorSimTest, BadInputGivesClearErrors) {
  TempDir dir;
  const fs::path data = WriteTinyDataset(dir / "data");
  paw4d::testing::ExpectError<UsageError>([&] { SimulatePriors(Options(data, dir / "p", -1)); }, "level must be >= 0");
  paw4d::testing::ExpectError<IoError>([&] { SimulatePriors(Options(dir / "nowhere", dir / "p", 1)); }, "manifest.json");
  PriorSimOptions unknown = Options(data, dir / "p", 1);
  unknown.params["depth_nosie"] = 1;
  paw4d::testing::ExpectError<ValueError>([&] { SimulatePriors(unknown); }, "unknown prior-simulation parameter 'depth_nosie'");
  PriorSimOptions negative = Options(data, dir / "p", 1);
  negative.params["depth_noise"] = -0.1;
  paw4d::testing::ExpectError<ValueError>([&] { SimulatePriors(negative); }, "must be finite and >= 0");
  PriorSimOptions missing_seq = Options(data, dir / "p", 1);
  missing_seq.sequences = {"nope"};
  paw4d::testing::ExpectError<ValueError>([&] { SimulatePriors(missing_seq); }, "no sequence 'nope'");
  paw4d::testing::ExpectError<UsageError>([&] { ParsePriorKind("pose"); }, "unknown prior kind 'pose'");
  // A missing depth frame names the file; nothing looks finished.
  fs::remove(data / "boxA1_walk_orbit" / "depth" / "000004.exr");
  paw4d::testing::ExpectError<IoError>([&] { SimulatePriors(Options(data, dir / "p", 1)); }, "000004.exr");
  EXPECT_FALSE(fs::exists(dir / "p"));
  // An existing output needs --force.
  fs::create_directories(dir / "exists");
  paw4d::testing::ExpectError<UsageError>([&] { SimulatePriors(Options(data, dir / "exists", 1)); }, "--force");
}

}  // namespace
}  // namespace paw4d::gen
