// End to end: a synthetic dataset and predictions in a TempDir, scored by the eval command.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>

#include "cli/cli.h"
#include "core/errors.h"
#include "eval/commands.h"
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
  EXPECT_EQ(r["protocol_version"], "1.3.0");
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
  o.split = Split::kAll;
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
  o.align = FrameAlign::kNone;
  EXPECT_LT(M(Evaluate(o), "iou3d"), 0.3);
}

TEST(Evaluate, DeterministicAcrossRunsAndThreads) {
  Fixture s(PredSpec{.scale = 1.05});
  EvalOptions o = s.Options();
  o.split = Split::kAll;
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
    EXPECT_THROW(ParseSplit("nope"), UsageError);
    EvalOptions o = s.Options();
    o.samples = 5;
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

// results.json reports the CGAL checks of the scored prediction meshes per sequence: frame 1
// turned inside out (closed, not outward), frame 2 with one face removed (open), frame 3 with
// one vertex pulled through the far side (closed, self-intersecting); the scores stay finite.
TEST(Evaluate, ReportsPredictionMeshChecks) {
  Fixture s;
  const fs::path mesh_dir = s.pred / "foxA_walk_follow" / "mesh";
  {
    Mesh m = testing::GtMesh(1);
    m.faces.col(1).swap(m.faces.col(2));
    WritePly(mesh_dir / FrameFileName(1, ".ply"), m);
  }
  {
    Mesh m = testing::GtMesh(2);
    m.faces.conservativeResize(m.faces.rows() - 1, 3);
    WritePly(mesh_dir / FrameFileName(2, ".ply"), m);
  }
  {
    Mesh m = testing::GtMesh(3);
    const Vec3d c = m.vertices.colwise().mean().transpose();
    Eigen::Index top = 0;
    m.vertices.col(1).maxCoeff(&top);
    m.vertices.row(top) = (c - 1.5 * (m.vertices.row(top).transpose() - c)).transpose();
    WritePly(mesh_dir / FrameFileName(3, ".ply"), m);
  }
  const Json r = Evaluate(s.Options());
  for (const Json& seq : r["sequences"]) {
    const Json& d = seq["diagnostics"];
    std::printf("%s: %s\n", seq["name"].get<std::string>().c_str(), d.dump().c_str());
    const bool edited = seq["name"] == "foxA_walk_follow";
    const double n = testing::kFrames;
    EXPECT_DOUBLE_EQ(d["pred_manifold_fraction"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(d["pred_closed_fraction"].get<double>(), edited ? (n - 1) / n : 1.0);
    EXPECT_DOUBLE_EQ(d["pred_outward_fraction"].get<double>(), edited ? (n - 2) / n : 1.0);
    EXPECT_DOUBLE_EQ(d["pred_self_intersecting_fraction"].get<double>(), edited ? 1 / n : 0.0);
    EXPECT_TRUE(std::isfinite(seq["metrics"]["iou3d"].get<double>()));
  }
}

TEST(Evaluate, CommandLineWritesResultsAndCsv) {
  Fixture s;
  const fs::path out = s.tmp / "results.json", csv = s.tmp / "frames.csv";
  auto run = [](const std::vector<std::string>& args) {
    return RunTool({"paw4d-eval", "test", false}, args, [](CLI::App& app) {
      AddEvalCommand(app);
      AddCheckCommand(app);
    });
  };
  EXPECT_EQ(run({"--pred", s.pred.string(), "--gt", s.gt.string(), "--out", out.string(), "--per-frame", csv.string(),
                 "--samples", "1000", "--voxel-rel", "1/64", "-q"}),
            0);
  const Json r = ReadJson(out);
  EXPECT_EQ(r["options"]["samples"], 1000);
  EXPECT_DOUBLE_EQ(r["options"]["voxel_rel"].get<double>(), 1.0 / 64);
  EXPECT_TRUE(fs::exists(csv));
  EXPECT_EQ(run({"check", "--pred", s.pred.string(), "--gt", s.gt.string()}), 0);
  unsetenv("PAW4D_DATASET");
  EXPECT_EQ(run({"--pred", s.pred.string()}), 2);  // no --gt, no recorded dataset: usage error
  EXPECT_EQ(run({"--pred", s.pred.string(), "--gt", s.gt.string(), "--align", "bogus"}), 2);
  fs::remove(s.pred / "foxA_walk_follow" / "render" / "000004.png");
  EXPECT_EQ(run({"check", "--pred", s.pred.string(), "--gt", s.gt.string()}), 1);
  EXPECT_EQ(run({"--pred", (s.tmp / "nope").string(), "--gt", s.gt.string()}), 1);
}

// ---- Protocol 1.1.0 -------------------------------------------------------------------------

// A random similarity of the whole prediction's world (scale in [0.2, 5]).
testing::WorldMove RandomMove(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  testing::WorldMove m;
  m.rotation = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  m.scale = std::exp(std::uniform_real_distribution<double>(std::log(0.2), std::log(5.0))(rng));
  m.translation = Vec3d(n(rng), n(rng), n(rng)) * 4;
  return m;
}

// The same prediction with its own cameras, in the GT world and in a Sim(3)-moved world, scores
// the same: 2-D metrics up to float rounding of the rendering (≤ 1e-9), 3-D metrics after the
// world alignment to 1e-6 relative.
TEST(Protocol11, SimilarityMovedWorldScoresTheSame) {
  PredSpec spec{.scale = 1.05, .offset = Vec3d(0.02, -0.01, 0.0), .uses_gt_cameras = false, .cameras = true};
  Fixture unmoved(spec);
  spec.move = RandomMove(11);
  Fixture moved(spec);
  EvalOptions a = unmoved.Options(), b = moved.Options();
  a.split = b.split = Split::kAll;
  const Json ra = Evaluate(a), rb = Evaluate(b);
  const Json& world = rb["sequences"][0]["alignment"]["world"];
  // The fixture's cameras and animal move on nearly one line: the documented fallback.
  EXPECT_EQ(world["used"], "camera_pose") << world.dump();
  // Its scale comes from camera-to-root distances; the prediction's root is off by the offset.
  EXPECT_NEAR(world["scale"].get<double>(), 1.0 / spec.move.scale, 0.02 / spec.move.scale);
  EXPECT_EQ(rb["sequences"][0]["render_cameras"], "prediction");
  for (const Json& m : ra["metrics"]) {
    const std::string name = m["name"];
    const Json &va = ra["summary"]["sequence_mean"][name], &vb = rb["summary"]["sequence_mean"][name];
    ASSERT_EQ(va.is_null(), vb.is_null()) << name;
    if (va.is_null()) continue;
    const double x = va.get<double>(), y = vb.get<double>();
    if (m["group"] == "2D Appearance") EXPECT_NEAR(x, y, 1e-9) << name;
    else EXPECT_NEAR(x, y, 1e-6 * std::max(1.0, std::abs(x))) << name;
  }
  EXPECT_GT(M(ra, "iou3d"), 0.5);
  EXPECT_TRUE(std::isfinite(M(rb, "w_mpjpe")));
  EXPECT_TRUE(std::isfinite(M(rb, "accel_error")));
}

// ---- Documented paths with closed-form expected values ---------------------------------------

// The fixture's GT trajectory: the root joint (GtJoints row 0) = the vertex mean of GtMesh(t).
std::vector<Vec3d> GtRootTrajectory() {
  std::vector<Vec3d> x;
  for (int t = 0; t < testing::kFrames; ++t) x.push_back(testing::GtMesh(t).vertices.colwise().mean().transpose());
  return x;
}

double Rms(const std::vector<Vec3d>& a, const std::vector<Vec3d>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += (a[i] - b[i]).squaredNorm();
  return std::sqrt(s / static_cast<double>(a.size()));
}

// A prediction in its own world, x ↦ 1.5 R x + t of the GT's, scored without world alignment:
// --traj-align none sees the raw move, sim3 removes it exactly, and se3 leaves the scale: for
// Y = sRX the best rigid fit is Rᵀ (H = sRC with C ⪰ 0), so each error is (s − 1)|x_i − x̄|
// and RMSE = (s − 1) · RMS spread of the GT trajectory.
TEST(Trajectory, AlignModesThroughEvaluateGiveTheirClosedForms) {
  testing::WorldMove move;
  move.scale = 1.5;
  move.rotation = Eigen::AngleAxisd(0.4, Vec3d(0.2, 0.1, 1).normalized()).toRotationMatrix();
  move.translation = Vec3d(0.3, -0.2, 0.1);
  Fixture s(PredSpec{.uses_gt_cameras = false, .cameras = true, .move = move});
  const std::vector<Vec3d> gt = GtRootTrajectory();
  std::vector<Vec3d> moved, centred, zero(gt.size(), Vec3d::Zero());
  Vec3d mean = Vec3d::Zero();
  for (const Vec3d& x : gt) moved.push_back(move.Apply(x)), mean += x / static_cast<double>(gt.size());
  for (const Vec3d& x : gt) centred.push_back(x - mean);
  const double expected_none = Rms(moved, gt), expected_se3 = (move.scale - 1) * Rms(centred, zero);
  ASSERT_GT(expected_se3, 0.02);  // the fixture moves enough for se3 and sim3 to differ
  for (const auto& [mode, expected] : std::vector<std::pair<AlignMode, double>>{
           {AlignMode::kNone, expected_none}, {AlignMode::kSe3, expected_se3}, {AlignMode::kSim3, 0.0}}) {
    SCOPED_TRACE(geometry::AlignModeName(mode));
    EvalOptions o = s.Options();
    o.world_align = WorldAlign::kNone;
    o.traj_align = mode;
    const Json r = Evaluate(o);
    EXPECT_EQ(r["options"]["traj_align"], geometry::AlignModeName(mode));
    EXPECT_EQ(r["sequences"][0]["trajectory_source"], "root_joint");
    EXPECT_NEAR(M(r, "traj_rmse"), expected, 1e-9 + 1e-9 * expected);
  }
}

// trajectory.npy: compared with the GT root joint ("root_joint", the default) or with the GT
// mesh's surface centroid ("centroid"). The GT root joint is moved 10 cm up in joints.npy, so
// the two GT points differ by exactly (0, 0, 0.1): a trajectory of GT centroids scores 0 against
// "centroid" and 0.1 m against "root_joint" (--traj-align none). Also without joints.npy in the
// prediction (the GT root must then still be read).
TEST(Trajectory, TrajectoryPointSelectsTheGtPoint) {
  for (const bool pred_joints : {true, false}) {
    SCOPED_TRACE(pred_joints ? "with joints.npy" : "without joints.npy");
    Fixture s(PredSpec{.joints = pred_joints});
    for (const std::string seq : {"foxA_walk_follow", "dogB_run_orbit"}) {
      NpyArray j = ReadNpy(s.gt / seq / "joints.npy");
      std::vector<double> v = j.ToDoubles();
      for (int t = 0; t < testing::kFrames; ++t) v[static_cast<size_t>(t) * 35 * 3 + 2] += 0.1;
      WriteNpy(s.gt / seq / "joints.npy", NpyArray::FromDoubles(v, {testing::kFrames, 35, 3}, DType::kFloat64));
      // GtMesh(t) is point-symmetric about its centre (0.05 t + 0.002 t², 0, 0.3): the surface
      // centroid is that centre.
      std::vector<double> centroids;
      for (int t = 0; t < testing::kFrames; ++t) centroids.insert(centroids.end(), {0.05 * t + 0.002 * t * t, 0.0, 0.3});
      WriteNpy(s.pred / seq / "trajectory.npy", NpyArray::FromDoubles(centroids, {testing::kFrames, 3}, DType::kFloat64));
    }
    for (const std::string point : {"centroid", "root_joint"}) {
      SCOPED_TRACE(point);
      Json manifest = ReadJson(s.pred / "manifest.json");
      manifest["trajectory_point"] = point;
      WriteJson(s.pred / "manifest.json", manifest);
      EvalOptions o = s.Options();
      o.traj_align = AlignMode::kNone;
      const Json r = Evaluate(o);
      EXPECT_EQ(r["sequences"][0]["trajectory_source"], "trajectory_npy");
      EXPECT_NEAR(M(r, "traj_rmse"), point == "centroid" ? 0.0 : 0.1, 1e-9);
    }
  }
}

// joint_layout custom: 10 predicted joints in their own order, each one GT joint (the root among
// them), mapped by joint_map. PA-MPJPE is then 0 and the trajectory uses the mapped root (0 with
// --traj-align none); the same joints with the map shifted by one pair are scored as wrong, and a
// pair beyond the arrays is one FormatError naming manifest.json.
TEST(Evaluate, CustomJointLayoutUsesTheJointMap) {
  Fixture s;
  const std::vector<int> gt_of_pred = {7, 0, 16, 33, 24, 3, 20, 12, 28, 15};  // pred joint i = GT joint gt_of_pred[i]
  for (const std::string seq : {"foxA_walk_follow", "dogB_run_orbit"}) {
    std::vector<double> joints;
    for (int t = 0; t < testing::kFrames; ++t) {
      const MatX3d gt = testing::GtJoints(testing::GtMesh(t));
      for (int g : gt_of_pred) joints.insert(joints.end(), {gt(g, 0), gt(g, 1), gt(g, 2)});
    }
    WriteNpy(s.pred / seq / "joints.npy", NpyArray::FromDoubles(joints, {testing::kFrames, 10, 3}, DType::kFloat64));
  }
  auto score_with = [&](const Json& joint_map) {
    Json manifest = ReadJson(s.pred / "manifest.json");
    manifest["joint_layout"] = "custom";
    manifest["joint_map"] = joint_map;
    WriteJson(s.pred / "manifest.json", manifest);
    EvalOptions o = s.Options();
    o.traj_align = AlignMode::kNone;
    return Evaluate(o);
  };
  Json right = Json::array(), shifted = Json::array();
  for (int i = 0; i < 10; ++i) right.push_back({i, gt_of_pred[i]}), shifted.push_back({i, gt_of_pred[(i + 1) % 10]});
  const Json r = score_with(right);
  EXPECT_NEAR(M(r, "pa_mpjpe"), 0.0, 1e-6);  // millimetres
  EXPECT_EQ(r["sequences"][0]["trajectory_source"], "root_joint");
  EXPECT_NEAR(M(r, "traj_rmse"), 0.0, 1e-12);
  const Json w = score_with(shifted);
  EXPECT_GT(M(w, "pa_mpjpe"), 10.0);
  EXPECT_GT(M(w, "traj_rmse"), 0.01);  // the "root" is now another joint
  Json beyond = right;
  beyond.push_back({10, 0});
  paw4d::testing::ExpectError<FormatError>([&] { score_with(beyond); }, "joint_map pair [10, 0] is out of range");
}

// appearance vertex_colors: the prediction is the GT mesh in one RGB colour (200, 90, 30); the
// GT frames show the animal in BGR (40, 80, 190) over noise. Inside the silhouette each channel
// is off by exactly 10 (RGB → BGR swapped right; a wrong order is off by ≥ 110), elsewhere the
// composite is the GT frame, so psnr_masked = 10 log10(255² / 100) and psnr = 10 log10(255² N /
// (100 n_t)) per frame (n_t silhouette pixels of N).
TEST(Evaluate, VertexColorsAppearanceGivesTheClosedFormPsnr) {
  Fixture s(PredSpec{.appearance = "vertex_colors"});
  const cv::Vec3b gt_bgr(40, 80, 190);
  double expected_psnr = 0;
  for (int t = 0; t < testing::kFrames; ++t) {
    for (const std::string seq : {"foxA_walk_follow", "dogB_run_orbit"}) {
      const cv::Mat mask = ReadMask(s.gt / seq / "mask" / FrameFileName(t, ".png"));
      cv::Mat rgb = testing::Background(t);
      rgb.setTo(cv::Scalar(gt_bgr[0], gt_bgr[1], gt_bgr[2]), mask);
      WritePng(s.gt / seq / "rgb" / FrameFileName(t, ".png"), rgb);
      if (seq == "foxA_walk_follow")
        expected_psnr += 10 * std::log10(255.0 * 255.0 * mask.total() / (100.0 * cv::countNonZero(mask))) / testing::kFrames;
      Mesh m = ReadMesh(s.pred / seq / "mesh" / FrameFileName(t, ".ply"));
      m.colors = MatX3d(m.vertices.rows(), 3);
      m.colors.rowwise() = Eigen::RowVector3d(200, 90, 30) / 255.0;  // RGB, stored as bytes
      WritePly(s.pred / seq / "mesh" / FrameFileName(t, ".ply"), m, true);
    }
  }
  EvalOptions o = s.Options();
  o.sequences = {"foxA_walk_follow"};
  const Json r = Evaluate(o);
  EXPECT_EQ(r["sequences"][0]["appearance_source"], "vertex_colors");
  EXPECT_DOUBLE_EQ(M(r, "iou"), 1.0);
  EXPECT_NEAR(M(r, "psnr_masked"), 10 * std::log10(255.0 * 255.0 / 100.0), 1e-9);
  EXPECT_NEAR(M(r, "psnr"), expected_psnr, 1e-9);
}

// --voxel-size: a fixed voxel in metres replaces the relative one (voxel_rel × GT bounding-box
// diagonal; GtMesh's box is 0.9 × 0.5 × 0.5 m, its icosphere has vertices on the axes), is echoed
// and used for every frame, and IoU3D of the prediction scaled by 1.1 about its centroid stays
// 1/1.1³ (the voxelisation error of a 2 cm voxel on this body is below 0.03).
TEST(Evaluate, FixedVoxelSizeReplacesTheRelativeOne) {
  Fixture s(PredSpec{.scale = 1.1});
  EvalOptions o = s.Options();
  const Json relative = Evaluate(o);
  EXPECT_TRUE(relative["options"]["voxel_size"].is_null());
  EXPECT_NEAR(relative["sequences"][0]["diagnostics"]["voxel_size_m_mean"].get<double>(), std::sqrt(1.31) * o.voxel_rel,
              1e-12);
  o.voxel_size = 0.02;
  const Json r = Evaluate(o);
  EXPECT_EQ(r["options"]["voxel_size"].get<double>(), 0.02);
  EXPECT_EQ(r["sequences"][0]["diagnostics"]["voxel_size_m_mean"].get<double>(), 0.02);
  EXPECT_NEAR(M(r, "iou3d"), 1.0 / (1.1 * 1.1 * 1.1), 0.03);
}

TEST(Protocol11, OwnWorldWithoutCamerasIsRefused) {
  Fixture s(PredSpec{.uses_gt_cameras = false});
  try {
    Evaluate(s.Options());
    FAIL() << "expected an error";
  } catch (const FormatError& e) {
    EXPECT_NE(e.file().find("cameras.json"), std::string::npos) << e.OneLine();
    EXPECT_NE(e.problem().find("uses_gt_cameras false"), std::string::npos) << e.OneLine();
  }
}

// A prediction in its own world that lacks a whole sequence (a partial run): the absent sequence
// is missing frames, not a world without cameras. Without --allow-missing that is the error;
// with it the other sequence is scored and the coverage says one of two.
TEST(Protocol11, AnAbsentSequenceOfAnOwnWorldPredictionIsMissingNotCameraLess) {
  Fixture s(PredSpec{.uses_gt_cameras = false, .cameras = true});
  fs::remove_all(s.pred / "dogB_run_orbit");
  EvalOptions o = s.Options();
  o.split = Split::kAll;
  try {
    Evaluate(o);
    FAIL() << "expected an error";
  } catch (const IoError& e) {
    EXPECT_NE(e.file().find("dogB_run_orbit"), std::string::npos) << e.OneLine();
    EXPECT_NE(e.hint().find("--allow-missing"), std::string::npos) << e.OneLine();
  }
  o.allow_missing = true;
  const Json r = Evaluate(o);
  EXPECT_EQ(r["summary"]["coverage"]["sequences_scored"], 1);
  EXPECT_EQ(r["summary"]["coverage"]["sequences_expected"], 2);
  EXPECT_DOUBLE_EQ(M(r, "iou"), 1.0);
}

TEST(Protocol11, CheckReportsTheEvaluatorsRefusalOfAnOwnWorldWithoutCameras) {
  Fixture s(PredSpec{.uses_gt_cameras = false});
  std::string refusal;
  try {
    Evaluate(s.Options());
  } catch (const FormatError& e) {
    refusal = e.OneLine();
  }
  ASSERT_FALSE(refusal.empty());
  // paw4d-eval check lists the same line, once per sequence lacking cameras.json.
  const auto problems = CheckPrediction(s.pred, s.gt, Split::kAll);
  EXPECT_NE(std::find(problems.begin(), problems.end(), refusal), problems.end()) << refusal;
  EXPECT_EQ(std::count_if(problems.begin(), problems.end(),
                          [](const std::string& p) { return p.find("uses_gt_cameras false") != std::string::npos; }),
            2);
  // With its own cameras the prediction is valid again.
  Fixture with_cameras(PredSpec{.uses_gt_cameras = false, .cameras = true});
  EXPECT_TRUE(CheckPrediction(with_cameras.pred, with_cameras.gt, Split::kAll).empty());
}

TEST(Protocol11, NonFiniteCamerasAreRefusedNamingFileAndFrame) {
  Fixture s(PredSpec{.uses_gt_cameras = false, .cameras = true});
  const fs::path path = s.pred / "foxA_walk_follow" / "cameras.json";
  Json cams = ReadJson(path);
  cams["frames"][2]["world_from_camera"][0][3] = nullptr;  // how a NaN is written to JSON
  WriteJson(path, cams);
  try {
    Evaluate(s.Options());
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(e.OneLine().find("cameras.json"), std::string::npos) << e.OneLine();
    EXPECT_NE(e.OneLine().find("frame 2"), std::string::npos) << e.OneLine();
  }
}

TEST(Protocol11, NoWorldPlacementGivesNoTrajectory) {
  Fixture s(PredSpec{.places_in_world = false});
  const Json r = Evaluate(s.Options());
  for (const char* m : {"traj_rmse", "jitter", "w_mpjpe", "wa_mpjpe", "rte", "accel_error", "paw_sliding"})
    EXPECT_TRUE(r["summary"]["sequence_mean"][m].is_null()) << m;
  EXPECT_FALSE(r["sequences"][0].contains("trajectory"));
  EXPECT_EQ(r["prediction"]["places_in_world"], false);
  const std::string notes = r["sequences"][0]["notes"].dump();
  EXPECT_NE(notes.find("places_in_world: false"), std::string::npos) << notes;
  EXPECT_DOUBLE_EQ(M(r, "iou3d"), 1.0);  // geometry is still scored
}

TEST(Protocol11, EmptyPredictionIsNotRewardedByPsnr) {
  // Moved 50 m up: the silhouette misses the animal entirely.
  Fixture empty(PredSpec{.offset = Vec3d(0, 0, 50)});
  const Json r = Evaluate(empty.Options());
  EXPECT_DOUBLE_EQ(M(r, "iou"), 0.0);
  EXPECT_DOUBLE_EQ(M(r, "psnr_composite"), 100.0);  // the 1.0.0 composite is the GT frame back
  Fixture good(PredSpec{.scale = 1.05});
  const Json g = Evaluate(good.Options());
  EXPECT_LT(M(r, "psnr"), M(g, "psnr"));
  EXPECT_LT(M(r, "psnr"), 30.0);
  EXPECT_GT(M(r, "gmsd"), M(g, "gmsd"));
}

TEST(Protocol11, DatasetFromThePredictionManifest) {
  TempDir tmp;
  const fs::path gt = tmp / "gt", pred = tmp / "pred";
  testing::WriteDataset(gt);
  testing::WritePrediction(pred, PredSpec{.dataset = gt});
  EvalOptions o;
  o.pred_dir = pred;
  o.samples = 500;
  const Json r = Evaluate(o);  // no --gt
  EXPECT_EQ(r["dataset"]["source"], "prediction manifest");
  EXPECT_EQ(r["dataset"]["matches_prediction"], true);
  EXPECT_EQ(r["dataset"]["path"], fs::absolute(gt).lexically_normal().string());
  // A dataset whose manifest changed since: refused without --gt, noted with it.
  Json manifest = ReadJson(gt / "manifest.json");
  manifest["options"] = {{"edited", true}};
  WriteJson(gt / "manifest.json", manifest);
  EXPECT_THROW(Evaluate(o), ValueError);
  o.gt_dir = gt;
  const Json forced = Evaluate(o);
  EXPECT_EQ(forced["dataset"]["matches_prediction"], false);
  EXPECT_FALSE(forced["dataset"]["note"].is_null());
  // Nothing recorded, no --gt: $PAW4D_DATASET, else a usage error.
  testing::WritePrediction(pred, PredSpec{});
  o.gt_dir.clear();
  unsetenv("PAW4D_DATASET");
  EXPECT_THROW(Evaluate(o), UsageError);
  setenv("PAW4D_DATASET", gt.c_str(), 1);
  EXPECT_EQ(Evaluate(o)["dataset"]["source"], "PAW4D_DATASET");
  unsetenv("PAW4D_DATASET");
}

TEST(Check, MissingSequencesOfTheSplit) {
  Fixture s;
  fs::remove_all(s.pred / "dogB_run_orbit");
  EXPECT_TRUE(CheckPrediction(s.pred, s.gt, Split::kEval).empty());  // dogB is in "ablation"
  const auto problems = CheckPrediction(s.pred, s.gt, Split::kAll);
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("dogB_run_orbit"), std::string::npos) << problems[0];
}

// docs/evaluation.md shows the command's real stdout on this fixture (path shortened).
TEST(Docs, EvaluationSampleOutputIsTheRealOne) {
  Fixture s(PredSpec{.scale = 1.1});
  ::testing::internal::CaptureStdout();
  const int rc = RunTool({"paw4d-eval", "test", false},
                         std::vector<std::string>{"--pred", s.pred.string(), "--gt", s.gt.string(), "--split", "all", "-q"},
                         [](CLI::App& app) { AddEvalCommand(app); });
  std::string out = ::testing::internal::GetCapturedStdout();
  ASSERT_EQ(rc, 0);
  out.replace(out.find(s.gt.string()), s.gt.string().size(), "/tmp/fixture/gt");
  const std::string doc = ReadFileBytes(fs::path(paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".")) / "docs/evaluation.md");
  const size_t section = doc.find("## Output");
  ASSERT_NE(section, std::string::npos);
  const size_t begin = doc.find("```\n", section) + 4, end = doc.find("```", begin);
  EXPECT_EQ(doc.substr(begin, end - begin), out);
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
