#include "reconstruct/pipeline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>

#include <opencv2/core.hpp>
#include <tbb/global_control.h>

#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/image.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/raster.h"
#include "reconstruct/initialisation.h"
#include "tests/reconstruct/test_model.h"
#include "tests/reconstruct/toy_dataset.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

using testing::WriteToyDataset;

RunOptions Options(const paw4d::testing::TempDir& dir) {
  RunOptions o;
  o.all = dir / "data";
  o.out = dir / "pred";
  o.model = dir / "toy.npz";
  o.iterations = 80;
  o.fit_size = 64;
  return o;
}

TEST(ReconCommandTest, WritesAPredictionDirectory) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  RunOptions o = Options(dir);
  // The whole pipeline: the reference stage's instance shape and L_RSC (both off by default).
  o.reference_shape = true;
  o.weights = {"rsc=0.5"};
  ASSERT_EQ(RunRecon(o), 0);
  const fs::path seq = dir / "pred" / "toyA1_walk_follow";
  const Json manifest = ReadManifest(dir / "pred" / "manifest.json", "paw4d.prediction", "1.0.0");
  EXPECT_EQ(manifest["mesh_frame"], "world");
  EXPECT_EQ(manifest["uses_gt_cameras"], true);
  EXPECT_EQ(manifest["appearance"], "vertex_colors");
  // The toy model shares only "root" and "head" with the SMAL-35 names: too few for a joint map.
  EXPECT_FALSE(manifest.contains("joint_layout"));
  EXPECT_EQ(manifest["options"]["config"]["iterations"], 80);
  EXPECT_EQ(manifest["options"]["inputs"]["toyA1_walk_follow"]["masks"]["source"], "dataset (ground truth)");
  EXPECT_EQ(manifest["options"]["inputs"]["toyA1_walk_follow"]["pose_init"]["source"],
            "rest pose placed by mask and depth");
  for (int t = 0; t < 4; ++t) {
    const Mesh mesh = ReadMesh(seq / "mesh" / FrameFileName(t, ".ply"));
    EXPECT_EQ(mesh.num_vertices(), testing::ToyQuadruped().num_vertices());
    ASSERT_EQ(mesh.colors.rows(), mesh.num_vertices());
    // The toy animal is orange-ish (BGR 20,90,200 → RGB 200,90,20): baked colours are reddish.
    EXPECT_GT(mesh.colors.col(0).mean(), mesh.colors.col(2).mean());
  }
  const NpyArray traj = ReadNpy(seq / "trajectory.npy");
  ASSERT_EQ(traj.shape, (std::vector<int64_t>{4, 3}));
  const NpzArchive params = ReadNpz(seq / "params.npz");
  EXPECT_EQ(params.at("pose").shape, (std::vector<int64_t>{4, 7, 3}));
  EXPECT_EQ(params.at("transl").shape, (std::vector<int64_t>{4, 3}));
  const Json log = ReadJson(seq / "fit_log.json");
  EXPECT_GT(log["final"]["mean_iou"].get<double>(), log["initial"]["mean_iou"].get<double>() + 0.1);
  // The trajectory follows the truth's motion (0.05 m per frame along x, none along y and z) to
  // within one pixel's footprint at the animal: the toy camera (toy_dataset.h) has a focal length
  // of 1.2 × 64 px and stands |(0.3, -2.6, 0.75)| ≈ 2.72 m from its target, so 1 px ≈ 3.5 cm.
  const auto tv = traj.ToDoubles();
  const double pixel_at_animal = Vec3d(0.3, -2.6, 1.1 - 0.35).norm() / (1.2 * 64);
  EXPECT_NEAR(tv[9] - tv[0], 0.15, pixel_at_animal);
  EXPECT_NEAR(tv[10] - tv[1], 0.0, pixel_at_animal);
  EXPECT_NEAR(tv[11] - tv[2], 0.0, pixel_at_animal);
  // The reference stage ran: instance shape (offsets, scale) and RSC in two passes.
  EXPECT_EQ(params.at("offsets").shape, (std::vector<int64_t>{testing::ToyQuadruped().num_vertices(), 3}));
  EXPECT_GE(log["reference_stage"]["frame"].get<int>(), 0);
  EXPECT_GT(log["reference_stage"]["shape"]["model_fit"]["iterations"].get<int>(), 0);
  EXPECT_GT(log["reference_stage"]["rsc"]["vertices"].get<int>(), 0);
  EXPECT_EQ(log["passes"], 2);
  EXPECT_EQ(log["inputs"]["shape"]["offsets"], true);
  // A rerun with the same configuration skips the sequence.
  const auto mtime = fs::last_write_time(seq / "fit_log.json");
  ASSERT_EQ(RunRecon(o), 0);
  EXPECT_EQ(fs::last_write_time(seq / "fit_log.json"), mtime);
  // One that changes an option of the fit outside its configuration (here the heading candidates
  // of the initialisation) redoes it.
  o.init_yaws = 4;
  ASSERT_EQ(RunRecon(o), 0);
  EXPECT_NE(fs::last_write_time(seq / "fit_log.json"), mtime);
}

// The ablation flags (the defaults since the dev sweep): the preset shape (no reference offsets)
// and one pass without RSC; with --no-fit-offsets no offsets at all.
TEST(ReconCommandTest, AblationFlagsSwitchOffTheReferenceShapeAndRsc) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  RunOptions o = Options(dir);
  o.iterations = 20;
  o.no_reference_shape = true;
  o.no_rsc = true;
  o.no_fit_offsets = true;
  ASSERT_EQ(RunRecon(o), 0);
  const fs::path seq = dir / "pred" / "toyA1_walk_follow";
  const NpzArchive params = ReadNpz(seq / "params.npz");
  EXPECT_EQ(params.count("offsets"), 0u);
  const Json log = ReadJson(seq / "fit_log.json");
  EXPECT_EQ(log["passes"], 1);
  EXPECT_EQ(log["inputs"]["shape"]["offsets"], false);
  EXPECT_EQ(log["inputs"]["rsc"]["source"], "off");
  const Json manifest = ReadManifest(dir / "pred" / "manifest.json", "paw4d.prediction", "1.0.0");
  EXPECT_EQ(manifest["options"]["config"]["weights"]["rsc"], 0.0);
  EXPECT_FALSE(log["offsets"]["fitted"].get<bool>());
  // The defaults give the same (one pass, rsc weight 0, no reference offsets), except that they fit
  // offsets (here never moved: 20 epochs end before offsets_start_iteration) and write them.
  o.no_reference_shape = o.no_rsc = o.no_fit_offsets = false;
  o.out = dir / "pred_defaults";
  ASSERT_EQ(RunRecon(o), 0);
  const Json defaults = ReadJson(dir / "pred_defaults" / "toyA1_walk_follow" / "fit_log.json");
  EXPECT_EQ(defaults["passes"], 1);
  EXPECT_EQ(defaults["inputs"]["shape"]["offsets"], false);
  EXPECT_EQ(defaults["inputs"]["rsc"]["source"], "off");
  EXPECT_TRUE(defaults["offsets"]["fitted"].get<bool>());
  EXPECT_EQ(ReadNpz(dir / "pred_defaults" / "toyA1_walk_follow" / "params.npz").count("offsets"), 1u);
  // --reference-shape and --no-reference-shape contradict each other.
  o.reference_shape = o.no_reference_shape = true;
  EXPECT_THROW(RunRecon(o), UsageError);
  o.no_reference_shape = false;
  // --iterations 0 writes the initialisation (no second pass sneaks in), with both stages on.
  o.weights = {"rsc=0.5"};
  o.iterations = 0;
  o.out = dir / "pred0";
  ASSERT_EQ(RunRecon(o), 0);
  EXPECT_EQ(ReadJson(dir / "pred0" / "toyA1_walk_follow" / "fit_log.json")["iterations"], 0);
}

// Depth only on a 2×2 patch of every frame: too few points for the reference stage's geometry.
void KeepTinyDepthPatch(const fs::path& seq, int frames) {
  for (int t = 0; t < frames; ++t) {
    const fs::path file = seq / "depth" / FrameFileName(t, ".exr");
    const cv::Mat depth = ReadExrChannel(file, kDepthExrChannel);
    cv::Mat tiny = cv::Mat::zeros(depth.size(), CV_32F);
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u)
        if (depth.at<float>(v, u) > 0 && tiny.at<float>(v, u) == 0 && cv::countNonZero(tiny) < 4)
          tiny.at<float>(v, u) = depth.at<float>(v, u);
    WriteExrDepth(file, tiny);
  }
}

// --all goes on after a failing sequence, lists it in failed_sequences with the stage and a hint
// that names what helps, and returns the number of failures (the command then exits 1).
TEST(ReconCommandTest, BatchGoesOnAfterAFailingSequence) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  const fs::path bad = testing::AddToySequenceCopy(dir / "data", "toyB1_walk_follow");
  KeepTinyDepthPatch(bad, 4);
  RunOptions o = Options(dir);
  o.iterations = 10;
  o.reference_shape = true;  // the depth-based reference stage (off by default) fails on the tiny depth
  o.weights = {"rsc=0.5"};
  EXPECT_EQ(RunRecon(o), 1);
  const Json manifest = ReadManifest(dir / "pred" / "manifest.json", "paw4d.prediction", "1.0.0");
  EXPECT_EQ(manifest["sequences"], Json::array({"toyA1_walk_follow"}));
  ASSERT_TRUE(manifest.contains("failed_sequences")) << manifest.dump(2);
  const Json& failure = manifest["failed_sequences"]["toyB1_walk_follow"];
  EXPECT_EQ(failure["stage"], "reference stage");
  EXPECT_NE(failure["error"].get<std::string>().find("fewer than"), std::string::npos) << failure.dump();
  EXPECT_NE(failure["hint"].get<std::string>().find("without --reference-shape, with --no-rsc"), std::string::npos) << failure.dump();
  EXPECT_TRUE(fs::exists(dir / "pred" / "toyA1_walk_follow" / "fit_log.json"));
  EXPECT_FALSE(fs::exists(dir / "pred" / "toyB1_walk_follow"));
  EXPECT_FALSE(fs::exists(dir / "pred" / "toyB1_walk_follow.partial"));
  // One sequence: its error is the command's error.
  RunOptions one = o;
  one.all.clear();
  one.seq = bad;
  one.out = dir / "pred_one";
  EXPECT_THROW(RunRecon(one), ValueError);
  // What the hint says helps: both sequences are written and the failure is gone.
  o.reference_shape = false;
  o.no_rsc = true;
  EXPECT_EQ(RunRecon(o), 0);
  const Json again = ReadManifest(dir / "pred" / "manifest.json", "paw4d.prediction", "1.0.0");
  EXPECT_EQ(again["sequences"].size(), 2u);
  EXPECT_FALSE(again.contains("failed_sequences"));
}

// A sequence whose motion fit diverges (a translation step of 1e300 m makes the loss non-finite)
// is a failure of the motion stage: --all returns 1, lists it with the stop reason and the
// documented hint, and writes no folder for it.
TEST(ReconCommandTest, DivergedSequenceIsAFailedSequence) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  WriteJson(dir / "diverge.json", Json{{"lr_translation", 1e300}});
  RunOptions o = Options(dir);
  o.iterations = 10;
  o.no_reference_shape = o.no_rsc = true;
  o.config = dir / "diverge.json";
  EXPECT_EQ(RunRecon(o), 1);
  const Json manifest = ReadManifest(dir / "pred" / "manifest.json", "paw4d.prediction", "1.0.0");
  EXPECT_EQ(manifest["sequences"], Json::array());
  const Json& failure = manifest["failed_sequences"]["toyA1_walk_follow"];
  EXPECT_EQ(failure["stage"], "motion stage") << failure.dump();
  EXPECT_NE(failure["error"].get<std::string>().find("diverged"), std::string::npos) << failure.dump();
  EXPECT_NE(failure["hint"].get<std::string>().find("smaller learning rates"), std::string::npos) << failure.dump();
  EXPECT_FALSE(fs::exists(dir / "pred" / "toyA1_walk_follow"));
}

// --iterations counts every epoch of the motion stage, the RSC second pass included.
TEST(ReconCommandTest, IterationsCountBothPasses) {
  EXPECT_EQ(SplitEpochs(300, 100).first, 200);
  EXPECT_EQ(SplitEpochs(300, 100).second, 100);
  EXPECT_EQ(SplitEpochs(20, 100).first, 10);
  EXPECT_EQ(SplitEpochs(20, 100).second, 10);
  EXPECT_EQ(SplitEpochs(1, 100).second, 0);
  EXPECT_EQ(SplitEpochs(0, 100).first, 0);
  EXPECT_EQ(SplitEpochs(50, 0).first, 50);
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  RunOptions o = Options(dir);
  o.iterations = 20;
  o.rsc_refine_iterations = 100;
  o.weights = {"rsc=0.5"};  // L_RSC (off by default) runs the second pass
  ASSERT_EQ(RunRecon(o), 0);
  const Json log = ReadJson(dir / "pred" / "toyA1_walk_follow" / "fit_log.json");
  EXPECT_EQ(log["passes"], 2);
  EXPECT_LE(log["iterations"].get<int>(), 20);
  EXPECT_GT(log["iterations"].get<int>(), 10);  // the second pass ran too
}

// --shape-frames N: the depth of N frames is fused with the first pass's motion into the
// reference shape, which replaces the single-frame shape in the second pass.
TEST(ReconCommandTest, MultiFrameReferenceShape) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  RunOptions o = Options(dir);
  // 60 + 60 epochs: the first pass must get past its 40 rigid epochs for the fused frames' bodies
  // to fit (at 40 = 20 + 20 it was rigid only and kept 57 of the points, with the heading candidates
  // no longer on the toy world's +x).
  o.iterations = 120;
  o.no_rsc = true;
  o.reference_shape = true;  // the fused shape replaces the reference stage's shape
  o.shape_frames = 3;
  ASSERT_EQ(RunRecon(o), 0);
  const Json log = ReadJson(dir / "pred" / "toyA1_walk_follow" / "fit_log.json");
  EXPECT_EQ(log["passes"], 2);
  ASSERT_TRUE(log["fused_shape"].contains("frames")) << log["fused_shape"].dump();
  EXPECT_EQ(log["fused_shape"]["frames"].size(), 3u);
  EXPECT_GT(log["fused_shape"]["points"].get<int>(), 100);
  // The fit to the fused points lowers their Chamfer distance to the model.
  EXPECT_LT(log["fused_shape"]["chamfer_arap_m"].get<double>(), log["fused_shape"]["chamfer_initial_m"].get<double>());
  // The model fit's own start (the first pass's betas without its offsets), reported next to the
  // start with the offsets, so that a fit that ends above chamfer_initial_m can be told apart.
  EXPECT_GT(log["fused_shape"]["chamfer_fit_start_m"].get<double>(), 0.0);
  EXPECT_LE(log["fused_shape"]["chamfer_fit_m"].get<double>(), log["fused_shape"]["chamfer_fit_start_m"].get<double>());
  EXPECT_NE(log["inputs"]["shape"]["source"].get<std::string>().find("3 frames"), std::string::npos);
  // One frame: the single-frame shape in one pass (no RSC).
  o.shape_frames = 1;
  o.out = dir / "pred1";
  ASSERT_EQ(RunRecon(o), 0);
  const Json one = ReadJson(dir / "pred1" / "toyA1_walk_follow" / "fit_log.json");
  EXPECT_EQ(one["passes"], 1);
  EXPECT_TRUE(one["fused_shape"].empty());
}

TEST(ReconCommandTest, BadInputsGiveClearErrors) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz", 3, 32);
  RunOptions o = Options(dir);
  o.iterations = 0;
  const fs::path seq = dir / "data" / "toyA1_walk_follow";
  o.all.clear();
  o.seq = seq;  // one sequence: its error is thrown (with --all it is recorded, see above)
  // Missing frame.
  fs::rename(seq / "mask" / "000001.png", dir / "m1.png");
  try {
    RunRecon(o);
    FAIL() << "missing mask accepted";
  } catch (const IoError& e) {
    EXPECT_NE(e.OneLine().find("missing mask frame 1"), std::string::npos) << e.OneLine();
  }
  fs::rename(dir / "m1.png", seq / "mask" / "000001.png");
  // Empty mask.
  const cv::Mat keep = ReadMask(seq / "mask" / "000002.png");
  WritePng(seq / "mask" / "000002.png", cv::Mat::zeros(32, 32, CV_8UC1));
  EXPECT_THROW(RunRecon(o), ValueError);
  WritePng(seq / "mask" / "000002.png", keep);
  // Cameras and frames disagree in count.
  CameraSequence cams = ReadCameras(seq / "cameras.json");
  cams.frames.pop_back();
  WriteCameras(seq / "cameras.json", cams);
  EXPECT_THROW(RunRecon(o), FormatError);
  // ... and in size.
  cams.frames.push_back(cams.frames.back());
  for (auto& c : cams.frames) c.intrinsics = c.intrinsics.Resized(40, 40);
  WriteCameras(seq / "cameras.json", cams);
  EXPECT_THROW(RunRecon(o), FormatError);
  // Usage errors.
  RunOptions bad = o;
  bad.weights = {"dcie=1"};
  EXPECT_THROW(RunRecon(bad), UsageError);
  bad = o;
  bad.all = dir / "data";  // both --seq and --all
  EXPECT_THROW(RunRecon(bad), UsageError);
}

TEST(ReconCommandTest, EffectiveConfigAppliesFlagsAfterTheFile) {
  paw4d::testing::TempDir dir;
  WriteJson(dir / "cfg.json", Json{{"iterations", 12}, {"weights", {{"dice", 3.0}, {"boundary", 0.7}}}});
  RunOptions o;
  o.config = dir / "cfg.json";
  o.weights = {"boundary=0.25", "depth_points=5"};
  o.no_depth = true;
  const FitConfig c = EffectiveConfig(o);
  EXPECT_EQ(c.iterations, 12);
  EXPECT_EQ(c.Weight("dice"), 3.0);
  EXPECT_EQ(c.Weight("boundary"), 0.25);
  EXPECT_EQ(c.Weight("surface_depth"), 0.0);
  EXPECT_EQ(c.Weight("root_depth"), 0.0);
  EXPECT_EQ(c.Weight("depth_points"), 0.0);  // --no-depth switches off every depth term
  EXPECT_GT(c.Weight("temporal_translation"), 0.0);
}

// Heading of each frame's root (rad about +Z): the direction its body's +x axis points to.
std::vector<double> RootHeadings(const fs::path& seq) {
  const auto pose = ReadNpz(seq / "params.npz").at("pose");
  const std::vector<double> v = pose.ToDoubles();
  const int64_t per_frame = pose.shape[1] * 3;
  std::vector<double> headings;
  for (int64_t t = 0; t < pose.shape[0]; ++t) {
    const Vec3d forward = model::AxisAngleToMatrix(Vec3d(v[t * per_frame], v[t * per_frame + 1], v[t * per_frame + 2])) *
                          Vec3d::UnitX();
    headings.push_back(std::atan2(forward.y(), forward.x()));
  }
  return headings;
}

// --both-ends (the default) fits from the placement and from its end-to-end turn and keeps the lower final loss.
// The toy walks at heading 0.2 rad; at 64 px its mask/depth placement starts it head-to-tail, and
// 40 epochs do not turn it round (the single fit ends about π off). From the turned start the fit
// ends at a lower loss and at the true heading, and that fit is the one written.
TEST(ReconCommandTest, BothEndsKeepsTheFitWithTheLowerLoss) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  RunOptions o = Options(dir);
  o.iterations = 40;
  o.both_ends = false;  // --no-both-ends
  o.out = dir / "pred_one";
  ASSERT_EQ(RunRecon(o), 0);
  const fs::path one_seq = dir / "pred_one" / "toyA1_walk_follow";
  const Json one = ReadJson(one_seq / "fit_log.json");
  EXPECT_TRUE(one["both_ends"].empty());  // no record with --no-both-ends
  for (double h : RootHeadings(one_seq)) EXPECT_GT(std::abs(std::remainder(h - 0.2, 2 * std::numbers::pi)), 2.5) << h;

  o.both_ends = true;
  o.out = dir / "pred";
  ASSERT_EQ(RunRecon(o), 0);
  const fs::path seq = dir / "pred" / "toyA1_walk_follow";
  const Json log = ReadJson(seq / "fit_log.json");
  const Json& both = log["both_ends"];
  ASSERT_TRUE(both.is_object() && both.contains("kept")) << log.dump();
  EXPECT_GT(both["turned_seconds"].get<double>(), 0.0);  // the second fit really ran
  EXPECT_DOUBLE_EQ(both["loss_initial"].get<double>(), one["final"]["total"].get<double>());  // the same first fit
  EXPECT_LT(both["loss_turned"].get<double>(), both["loss_initial"].get<double>());
  EXPECT_EQ(both["kept"], "turned");
  // The travel record: the toy walks head first, so the turned fit moves head first and the
  // initial one tail first; its 4 frames cover less than half a body length, so the loss decides.
  EXPECT_LT(both["travel_initial"]["agreement"].get<double>(), -0.9);
  EXPECT_GT(both["travel_turned"]["agreement"].get<double>(), 0.9);
  EXPECT_LT(both["travel_turned"]["path_length"].get<double>(), kTravelMinBodyLengths * both["body_length"].get<double>());
  EXPECT_EQ(both["decided_by"], "loss");
  EXPECT_DOUBLE_EQ(log["final"]["total"].get<double>(), both["loss_turned"].get<double>());
  for (double h : RootHeadings(seq)) EXPECT_NEAR(std::remainder(h - 0.2, 2 * std::numbers::pi), 0.0, 0.1) << h;
  EXPECT_NE(one["config_sha256"], log["config_sha256"]);  // the option is part of the configuration
}

// Determinism: the same sequence fitted with 1 and with 2 worker threads (TBB's global limit)
// gives bit-identical outputs: meshes, params.npz, trajectory.npy and every number of
// fit_log.json except its wall-clock timings. (The fitter's per-frame loops write disjoint
// outputs and reduce in frame order, so the thread count cannot change a bit.)
TEST(ReconCommandTest, OutputsAreBitIdenticalForOneAndTwoThreads) {
  paw4d::testing::TempDir dir;
  WriteToyDataset(dir / "data", dir / "toy.npz");
  auto run = [&](int threads, const std::string& out) {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
    RunOptions o = Options(dir);
    o.out = dir / out;
    o.iterations = 40;
    o.reference_shape = true;  // every stage: the reference shape and the RSC second pass
    o.weights = {"rsc=0.5", "depth_points=20"};  // and the 3-D depth term (at another weight)
    o.fit_offsets = true;  // and fitted offsets, from epoch 10 (both passes)
    o.offsets_start = 10;
    ASSERT_EQ(RunRecon(o), 0);
  };
  run(1, "pred1");
  run(2, "pred2");
  const Json log = ReadJson(dir / "pred1" / "toyA1_walk_follow" / "fit_log.json");
  EXPECT_GT(log["log"].back()["terms"]["depth_points"].get<double>(), 0.0);  // the term really ran
  EXPECT_TRUE(log["offsets"]["fitted"].get<bool>());
  EXPECT_GT(log["log"].back()["terms"]["offsets_lap"].get<double>(), 0.0);  // the offsets moved
  // 4 meshes, params.npz, trajectory.npy, fit_log.json (and the manifest)
  EXPECT_GE(testing::ExpectSamePrediction(dir / "pred1", dir / "pred2"), 4 + 3);
}

}  // namespace
}  // namespace paw4d::recon
