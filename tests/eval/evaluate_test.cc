// End to end: a synthetic dataset and predictions in a TempDir, scored by the eval command.
#include <gtest/gtest.h>

#include <fstream>

#include "core/cli.h"
#include "core/errors.h"
#include "eval/evaluate.h"
#include "formats/prediction.h"
#include "tests/eval/fixture.h"
#include "tests/test_util.h"

namespace paw4d::eval {
namespace {

using formats::CheckPrediction;
using paw4d::testing::TempDir;
using testing::PredSpec;

struct Fixture {
  TempDir tmp;
  fs::path gt = tmp / "gt", pred = tmp / "pred";
  explicit Fixture(const PredSpec& spec = {}) {
    testing::WriteDataset(gt);
    testing::WritePrediction(pred, spec);
  }
  EvalOptions Options() const {
    EvalOptions o;
    o.pred_dir = pred;
    o.gt_dir = gt;
    o.samples = 1000;
    o.voxel_rel = 1.0 / 64;
    return o;
  }
};

double M(const Json& results, const std::string& name) {
  const Json& v = results["summary"]["sequence_mean"][name];
  return v.is_null() ? std::nan("") : v.get<double>();
}

TEST(Evaluate, PerfectWorldPrediction) {
  Fixture s;
  std::string csv;
  const Json r = Evaluate(s.Options(), &csv);
  EXPECT_EQ(r["format"], "paw4d.results");
  EXPECT_EQ(r["protocol_version"], "1.0.0");
  EXPECT_EQ(r["method"], "TestMethod");
  EXPECT_EQ(r["options"]["align"], "none");
  EXPECT_EQ(r["options"]["align_requested"], "auto");
  ASSERT_EQ(r["sequences"].size(), 1u);  // split eval only
  const Json& seq = r["sequences"][0];
  EXPECT_EQ(seq["name"], "foxA_walk_follow");
  EXPECT_EQ(seq["coverage"]["frames_scored"], testing::kFrames);
  EXPECT_EQ(seq["trajectory_source"], "root_joint");
  EXPECT_DOUBLE_EQ(M(r, "iou"), 1.0);
  EXPECT_DOUBLE_EQ(M(r, "psnr"), 100.0);  // identical composite: capped
  EXPECT_DOUBLE_EQ(M(r, "iou3d"), 1.0);
  EXPECT_NEAR(M(r, "gmsd"), 0.0, 1e-12);
  EXPECT_NEAR(M(r, "ssim"), 1.0, 1e-12);
  EXPECT_TRUE(r["summary"]["sequence_mean"]["ms_ssim"].is_null());  // 96×72 < 161 px
  EXPECT_LT(M(r, "chamfer"), 0.02);  // independent samples (1000) of the same surface
  EXPECT_GT(M(r, "fscore_5cm"), 0.99);
  EXPECT_NEAR(M(r, "pa_mpvpe"), 0.0, 1e-6);
  EXPECT_NEAR(M(r, "pa_mpjpe"), 0.0, 1e-6);
  EXPECT_NEAR(M(r, "traj_rmse"), 0.0, 1e-9);
  EXPECT_EQ(r["summary"]["coverage"]["fraction"], 1.0);
  EXPECT_TRUE(r["summary"]["per_species"].contains("fox"));
  EXPECT_TRUE(r["summary"]["per_camera_mode"].contains("follow"));
  EXPECT_FALSE(r["worst_sequences"].empty());
  // CSV: header + one row per frame.
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + testing::kFrames);
  EXPECT_EQ(csv.rfind("sequence,frame,iou,psnr,", 0), 0u);
}

TEST(Evaluate, ScaledPredictionMatchesClosedFormIoU3d) {
  Fixture s(PredSpec{.scale = 1.1});
  EvalOptions o = s.Options();
  o.split = "all";
  const Json r = Evaluate(o);
  ASSERT_EQ(r["sequences"].size(), 2u);
  // Same shape scaled by 1.1 about its centroid: IoU3D = 1 / 1.1³ (voxel error: see docs).
  EXPECT_NEAR(M(r, "iou3d"), 1.0 / (1.1 * 1.1 * 1.1), 0.03);
  EXPECT_LT(M(r, "iou"), 1.0);
  EXPECT_LT(M(r, "psnr"), 100.0);
  EXPECT_NEAR(M(r, "pa_mpvpe"), 0.0, 1e-6);  // a similarity is removed by Procrustes
  EXPECT_GT(M(r, "chamfer"), 0.005);
  // Sequence-weighted and frame-weighted means agree when every sequence has all frames.
  EXPECT_NEAR(M(r, "iou3d"), r["summary"]["frame_mean"]["iou3d"].get<double>(), 1e-12);
}

TEST(Evaluate, CameraFramePredictionIsAlignedByIcp) {
  Fixture s(PredSpec{.mesh_frame = "camera", .appearance = "none", .joints = false});
  const Json r = Evaluate(s.Options());
  EXPECT_EQ(r["options"]["align"], "icp");
  EXPECT_EQ(r["sequences"][0]["appearance_source"], "baked_first_frame");
  EXPECT_GT(M(r, "iou"), 0.99);   // scaling about the camera centre keeps the silhouette
  EXPECT_GT(M(r, "iou3d"), 0.9);  // ICP removes the ×0.5 scale and the shift
  EXPECT_TRUE(r["summary"]["sequence_mean"]["traj_rmse"].is_null());  // no world placement
  EXPECT_TRUE(std::isfinite(M(r, "psnr")));
  // Without ICP the half-size mesh scores badly.
  EvalOptions o = s.Options();
  o.align = "none";
  EXPECT_LT(M(Evaluate(o), "iou3d"), 0.3);
}

TEST(Evaluate, DeterministicAcrossRunsAndThreads) {
  Fixture s(PredSpec{.scale = 1.05});
  EvalOptions o = s.Options();
  o.split = "all";
  o.threads = 1;
  std::string csv1, csv2;
  const std::string a = Evaluate(o, &csv1).dump(2);
  o.threads = 2;
  const std::string b = Evaluate(o, &csv2).dump(2);
  EXPECT_EQ(a, b);
  EXPECT_EQ(csv1, csv2);
  o.seed = 1;
  EXPECT_NE(a, Evaluate(o).dump(2));  // the seed is part of the protocol
}

TEST(Evaluate, MissingFramesErrorOrCoverage) {
  Fixture s;
  fs::remove(s.pred / "foxA_walk_follow" / "mesh" / "000003.ply");
  try {
    Evaluate(s.Options());
    FAIL() << "expected an error";
  } catch (const IoError& e) {
    EXPECT_NE(e.file().find("000003.ply"), std::string::npos);
    EXPECT_NE(e.hint().find("--allow-missing"), std::string::npos);
  }
  EvalOptions o = s.Options();
  o.allow_missing = true;
  const Json r = Evaluate(o);
  const Json& cov = r["sequences"][0]["coverage"];
  EXPECT_EQ(cov["frames_scored"], testing::kFrames - 1);
  EXPECT_EQ(cov["missing"], Json::array({3}));
  EXPECT_NEAR(r["summary"]["coverage"]["fraction"].get<double>(), 5.0 / 6.0, 1e-12);
  EXPECT_DOUBLE_EQ(M(r, "iou"), 1.0);  // missing frames are not averaged as zeros
}

TEST(Evaluate, BadInputsGiveOneClearError) {
  {  // NaN vertex
    Fixture s;
    Mesh m = testing::GtMesh(2);
    m.vertices(5, 1) = std::nan("");
    const fs::path p = s.pred / "foxA_walk_follow" / "mesh" / "000002.obj";
    fs::remove(s.pred / "foxA_walk_follow" / "mesh" / "000002.ply");
    std::ofstream obj(p);
    for (int i = 0; i < m.vertices.rows(); ++i) obj << "v " << m.vertices(i, 0) << " " << m.vertices(i, 1) << " " << m.vertices(i, 2) << "\n";
    for (int i = 0; i < m.faces.rows(); ++i) obj << "f " << m.faces(i, 0) + 1 << " " << m.faces(i, 1) + 1 << " " << m.faces(i, 2) + 1 << "\n";
    obj.close();
    try {
      Evaluate(s.Options());
      FAIL() << "expected an error";
    } catch (const Error& e) {
      EXPECT_NE(e.OneLine().find("000002.obj"), std::string::npos) << e.OneLine();
    }
  }
  {  // unknown major version
    Fixture s(PredSpec{.format_version = "2.0.0"});
    EXPECT_THROW(Evaluate(s.Options()), FormatError);
  }
  {  // symlink leaving PRED
    Fixture s;
    const fs::path target = s.tmp / "outside.ply";
    fs::copy_file(s.pred / "foxA_walk_follow" / "mesh" / "000001.ply", target);
    fs::remove(s.pred / "foxA_walk_follow" / "mesh" / "000001.ply");
    fs::create_symlink(target, s.pred / "foxA_walk_follow" / "mesh" / "000001.ply");
    EXPECT_THROW(Evaluate(s.Options()), ValueError);
  }
  {  // extra frames: mismatched count
    Fixture s;
    fs::copy_file(s.pred / "foxA_walk_follow" / "mesh" / "000001.ply", s.pred / "foxA_walk_follow" / "mesh" / "000006.ply");
    EXPECT_THROW(Evaluate(s.Options()), FormatError);
  }
  {  // wrong joints shape
    Fixture s;
    WriteNpy(s.pred / "foxA_walk_follow" / "joints.npy", NpyArray::FromDoubles(std::vector<double>(12, 0.0), {4, 1, 3}));
    EXPECT_THROW(Evaluate(s.Options()), FormatError);
  }
  {  // se3 alignment without correspondence / bad option
    Fixture s;
    EvalOptions o = s.Options();
    o.split = "nope";
    EXPECT_THROW(Evaluate(o), UsageError);
  }
  {  // render of the wrong size
    Fixture s;
    WritePng(s.pred / "foxA_walk_follow" / "render" / "000000.png", cv::Mat(10, 10, CV_8UC4, cv::Scalar::all(0)));
    try {
      Evaluate(s.Options());
      FAIL();
    } catch (const FormatError& e) {
      EXPECT_NE(e.file().find("render"), std::string::npos);
    }
  }
}

TEST(Evaluate, CommandLineWritesResultsAndCsv) {
  Fixture s;
  const fs::path out = s.tmp / "results.json", csv = s.tmp / "frames.csv";
  auto run = [](const std::vector<std::string>& args) {
    return RunTool({"paw4d-eval", "test", false}, args, [](CLI::App& app) { AddEvalCommands(app); });
  };
  EXPECT_EQ(run({"--pred", s.pred.string(), "--gt", s.gt.string(), "--out", out.string(), "--per-frame", csv.string(),
                 "--samples", "1000", "--voxel-rel", "1/64", "-q"}),
            0);
  const Json r = ReadJson(out);
  EXPECT_EQ(r["options"]["samples"], 1000);
  EXPECT_DOUBLE_EQ(r["options"]["voxel_rel"].get<double>(), 1.0 / 64);
  EXPECT_TRUE(fs::exists(csv));
  EXPECT_EQ(run({"check", "--pred", s.pred.string(), "--gt", s.gt.string()}), 0);
  EXPECT_EQ(run({"--pred", s.pred.string()}), 2);  // --gt missing: usage error
  EXPECT_EQ(run({"--pred", s.pred.string(), "--gt", s.gt.string(), "--align", "bogus"}), 2);
  fs::remove(s.pred / "foxA_walk_follow" / "render" / "000004.png");
  EXPECT_EQ(run({"check", "--pred", s.pred.string(), "--gt", s.gt.string()}), 1);
  EXPECT_EQ(run({"--pred", (s.tmp / "nope").string(), "--gt", s.gt.string()}), 1);
}

TEST(Check, ReportsEveryProblem) {
  Fixture s;
  EXPECT_TRUE(CheckPrediction(s.pred, s.gt).empty());
  fs::remove(s.pred / "foxA_walk_follow" / "mesh" / "000002.ply");
  WriteNpy(s.pred / "dogB_run_orbit" / "trajectory.npy", NpyArray::FromDoubles(std::vector<double>(6, 0.0), {2, 3}));
  const auto problems = CheckPrediction(s.pred, s.gt);
  ASSERT_GE(problems.size(), 2u);
  std::string all;
  for (const auto& p : problems) all += p + "\n";
  EXPECT_NE(all.find("frame 2 has no mesh"), std::string::npos) << all;
  EXPECT_NE(all.find("trajectory.npy"), std::string::npos) << all;
}

}  // namespace
}  // namespace paw4d::eval
