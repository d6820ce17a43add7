// The model ceiling (reconstruct/oracle_fit.h): the built-in model fitted to "GT meshes" that are
// the built-in model itself, posed with known shape, pose and translation, must be recovered; bad
// GT meshes give one clear error and write nothing.
#include "reconstruct/oracle_fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include "core/errors.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/random.h"
#include "formats/prediction.h"
#include "geometry/sampling.h"
#include "geometry/winding.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

const model::ArticulatedModel& Model() {
  static const model::ArticulatedModel m = model::BuildQuadrupedModel();
  return m;
}

// The "ground truth": the dog preset with longer legs and a slimmer body, walking-like leg swings
// and a turning heading, frame t of `frames`.
model::ModelParams TruePose(int t) {
  const model::ArticulatedModel& m = Model();
  model::ModelParams p = model::ModelParams::Zero(m);
  p.betas = m.Preset("dog");
  p.betas(m.ShapeIndex("leg_length")) += 0.8;
  p.betas(m.ShapeIndex("girth")) -= 0.6;
  p.pose(0, 2) = 0.5 + 0.1 * t;  // heading (yaw about +z)
  const double swing = 0.35 * std::sin(1.3 * t + 0.4);
  p.pose(model::smal::kLegChains[0][0], 1) = swing;
  p.pose(model::smal::kLegChains[3][0], 1) = swing;
  p.pose(model::smal::kLegChains[1][0], 1) = -swing;
  p.pose(model::smal::kLegChains[2][0], 1) = -swing;
  p.pose(model::smal::kTail1, 2) = 0.3;
  p.translation = Vec3d(0.8 + 0.05 * t, -0.4, 0.0);
  return p;
}

// Area of the posed mesh (m²) and the mean nearest-sample spacing of `n` samples on it,
// ½·√(A/n) (docs/metrics.md, "the floor of a perfect prediction").
double SampleSpacing(const MatX3d& v, const MatX3i& f, int n) {
  double area = 0;
  for (int i = 0; i < f.rows(); ++i)
    area += 0.5 * (v.row(f(i, 1)) - v.row(f(i, 0))).cross(v.row(f(i, 2)) - v.row(f(i, 0))).norm();
  return 0.5 * std::sqrt(area / n);
}

// Volume IoU of two closed meshes estimated on `n` uniform points of their joint bounding box
// (winding number ≥ ½ = inside; independent of the evaluator's voxel code).
double MonteCarloIoU(const MatX3d& a, const MatX3d& b, const MatX3i& faces, int n) {
  const Vec3d lo = a.colwise().minCoeff().transpose().cwiseMin(b.colwise().minCoeff().transpose());
  const Vec3d hi = a.colwise().maxCoeff().transpose().cwiseMax(b.colwise().maxCoeff().transpose());
  SplitMix64 rng(7);
  int inter = 0, uni = 0;
  for (int i = 0; i < n; ++i) {
    Vec3d q;
    for (int c = 0; c < 3; ++c) q[c] = lo[c] + (hi[c] - lo[c]) * rng.Uniform();
    const bool in_a = geometry::WindingNumberBrute(a, faces, q) >= 0.5, in_b = geometry::WindingNumberBrute(b, faces, q) >= 0.5;
    inter += in_a && in_b, uni += in_a || in_b;
  }
  return uni ? static_cast<double>(inter) / uni : 0.0;
}

std::vector<MatX3d> Targets(int frames, int samples, const MatX3d& rest_offsets = MatX3d()) {
  std::vector<MatX3d> targets;
  for (int t = 0; t < frames; ++t) {
    model::ModelParams p = TruePose(t);
    p.offsets = rest_offsets;
    targets.push_back(geometry::SampleSurface(model::Forward(Model(), p).vertices, Model().faces, samples, 100 + t));
  }
  return targets;
}

double MeanVertexError(const model::ModelParams& fitted, const model::ModelParams& truth) {
  return (model::Forward(Model(), fitted).vertices - model::Forward(Model(), truth).vertices).rowwise().norm().mean();
}

OracleFitSettings FastSettings() {
  OracleFitSettings s;
  s.first_frame_iterations = 300;
  s.start_iterations = 100;
  s.frame_iterations = 100;
  s.joint_iterations = 150;
  return s;
}

TEST(OracleFitTest, RecoversTheBuiltInModelPosedWithKnownShapeAndPose) {
  const int frames = 3, samples = 5000;
  const std::vector<MatX3d> targets = Targets(frames, samples);
  // Start from the plain dog preset at the mean pose (the multi-start alignment finds heading
  // and placement).
  const OracleSequenceFit fit = FitModelToPointSequence(Model(), targets, Model().Preset("dog"), FastSettings());
  ASSERT_EQ(fit.frames.size(), static_cast<size_t>(frames));
  const MatX3d v_true = model::Forward(Model(), TruePose(0)).vertices;
  // The Chamfer data term cannot place a surface finer than the targets' sample spacing
  // ½·√(A/N) (≈ 8 mm here): every frame's mean vertex error must stay below it.
  const double spacing = SampleSpacing(v_true, Model().faces, samples);
  for (int t = 0; t < frames; ++t) {
    const double err = MeanVertexError(fit.frames[t], TruePose(t));
    EXPECT_LT(err, spacing) << "frame " << t << ": mean vertex error " << err << " m, sample spacing " << spacing << " m";
    // Joints are regressed from the shape and follow the pose: within 2 sample spacings.
    const model::ModelOutput a = model::Forward(Model(), fit.frames[t]), b = model::Forward(Model(), TruePose(t));
    EXPECT_LT((a.joints - b.joints).rowwise().norm().mean(), 2 * spacing) << "frame " << t;
  }
  // One β for every frame.
  for (int t = 0; t < frames; ++t) EXPECT_TRUE(fit.frames[t].betas.isApprox(fit.betas)) << "frame " << t;
  // The solids agree like an IoU3D near 1 (a 1 cm shell on a ~0.5 m animal is ~0.9).
  const double iou = MonteCarloIoU(model::Forward(Model(), fit.frames[1]).vertices,
                                   model::Forward(Model(), TruePose(1)).vertices, Model().faces, 1500);
  EXPECT_GT(iou, 0.9);
  // The report's stage Chamfers never get worse, and reach the sampling floor's order.
  EXPECT_LE(fit.report["chamfer_joint_fit_m"].get<double>(), fit.report["chamfer_per_frame_fit_m"].get<double>() + 1e-4);
  EXPECT_LT(fit.report["chamfer_joint_fit_m"].get<double>(), 2 * spacing);
}

TEST(OracleFitTest, OffsetsRecoverARestFrameBumpThatTheShapeSpaceCannot) {
  const model::ArticulatedModel& m = Model();
  // A 5 cm Gaussian bump on the back (rest frame), which no β reproduces.
  MatX3d bump = MatX3d::Zero(m.num_vertices(), 3);
  const model::ModelOutput rest = model::Forward(m, model::ModelParams::Zero(m));
  const Vec3d centre = rest.joints.row(model::smal::kSpine1).transpose() + Vec3d(0, 0, 0.15);
  for (int i = 0; i < m.num_vertices(); ++i)
    bump(i, 2) = 0.05 * std::exp(-(rest.vertices.row(i).transpose() - centre).squaredNorm() / (2 * 0.08 * 0.08));
  const std::vector<MatX3d> targets = Targets(2, 5000, bump);
  OracleFitSettings s = FastSettings();
  const OracleSequenceFit plain = FitModelToPointSequence(m, targets, m.Preset("dog"), s);
  s.offsets = true;
  const OracleSequenceFit with = FitModelToPointSequence(m, targets, m.Preset("dog"), s);
  model::ModelParams truth = TruePose(0);
  truth.offsets = bump;
  // Error on the bump's vertices (where the offset is > 1 cm).
  const MatX3d v_true = model::Forward(m, truth).vertices;
  auto bump_error = [&](const model::ModelParams& p) {
    const MatX3d v = model::Forward(m, p).vertices;
    double sum = 0;
    int n = 0;
    for (int i = 0; i < m.num_vertices(); ++i)
      if (bump(i, 2) > 0.01) sum += (v.row(i) - v_true.row(i)).norm(), ++n;
    return sum / n;
  };
  const double e_plain = bump_error(plain.frames[0]), e_with = bump_error(with.frames[0]);
  // Measured with a 3 cm bump: 8.0 mm without offsets, 5.1 mm with them (the sampling floor's
  // order, ½·√(A/N) ≈ 8 mm at 5000 samples).
  EXPECT_LT(e_with, 0.75 * e_plain) << "bump error with offsets " << e_with << " m, without " << e_plain << " m";
  EXPECT_LT(e_with, SampleSpacing(v_true, m.faces, 5000)) << "bump error with offsets " << e_with << " m";
  EXPECT_LT(with.report["chamfer_offsets_refit_m"].get<double>(), plain.report["chamfer_joint_fit_m"].get<double>());
  EXPECT_GT(with.offsets.rowwise().norm().maxCoeff(), 0.01);
  EXPECT_EQ(plain.offsets.rowwise().norm().maxCoeff(), 0.0);
}

// A one-sequence dataset whose GT meshes are the posed built-in model.
void WriteModelDataset(const fs::path& root, int frames) {
  const std::string name = "dogA1_walk_follow";
  Json manifest = MakeManifest("paw4d.dataset", "1.1.0", "test");
  manifest["sequences"] = Json::array({Json{{"name", name}, {"species", "dog"}, {"split", "eval"},
                                            {"num_frames", frames}, {"fps", 24.0}}});
  fs::create_directories(root / name / "mesh");
  WriteJson(root / "manifest.json", manifest);
  std::vector<double> joints;
  for (int t = 0; t < frames; ++t) {
    const model::ModelOutput f = model::Forward(Model(), TruePose(t));
    Mesh mesh;
    mesh.vertices = f.vertices;
    mesh.faces = Model().faces;
    WritePly(root / name / "mesh" / FrameFileName(t, ".ply"), mesh);
    for (int k = 0; k < f.joints.rows(); ++k)
      for (int c = 0; c < 3; ++c) joints.push_back(f.joints(k, c));
  }
  WriteNpy(root / name / "joints.npy", NpyArray::FromDoubles(joints, {frames, Model().num_joints(), 3}));
}

OracleFitOptions CommandOptions(const paw4d::testing::TempDir& dir) {
  OracleFitOptions o;
  o.dataset = dir / "data";
  o.out = dir / "pred";
  o.samples = 2000;
  o.fit.first_frame_iterations = 60;
  o.fit.start_iterations = 20;
  o.fit.frame_iterations = 20;
  o.fit.joint_iterations = 20;
  return o;
}

TEST(OracleFitTest, WritesAPredictionLabelledAsAnOracle) {
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 2);
  RunOracleFit(CommandOptions(dir));
  const formats::PredictionManifest man = formats::ReadPredictionManifest(dir / "pred");
  EXPECT_NE(man.method.find("oracle"), std::string::npos) << man.method;
  EXPECT_EQ(man.json["uses_gt_meshes"], true);
  EXPECT_EQ(man.json["options"]["oracle"], true);
  EXPECT_NE(man.json["diagnostic"].get<std::string>().find("not a method"), std::string::npos);
  EXPECT_EQ(man.mesh_frame, "world");
  EXPECT_TRUE(man.uses_gt_cameras);
  // Default joints: the built-in animals' rig joints regressed from the mesh, in the dataset's layout.
  EXPECT_EQ(man.joint_layout, "smal35");
  EXPECT_TRUE(man.joint_map.empty());
  EXPECT_EQ(man.json["joint_source"]["joints"], "regressor");
  const fs::path seq = dir / "pred" / "dogA1_walk_follow";
  EXPECT_EQ(ReadMesh(seq / "mesh" / "000001.ply").num_vertices(), Model().num_vertices());
  EXPECT_EQ(ReadNpy(seq / "joints.npy").shape, (std::vector<int64_t>{2, Model().num_joints(), 3}));
  EXPECT_EQ(ReadNpy(seq / "trajectory.npy").shape, (std::vector<int64_t>{2, 3}));
  const Json report = ReadJson(seq / "oracle_report.json");
  EXPECT_TRUE(report["residuals_by_part"]["joint_error_world_m"]["tail"].is_number());
  EXPECT_TRUE(formats::CheckPrediction(dir / "pred", dir / "data").empty());
  // The written joints are the shipped regressor applied to the written meshes.
  const NpyArray joints = ReadNpy(seq / "joints.npy");
  const std::vector<double> j = joints.ToDoubles();
  const MatX3d expected = model::BuiltinJointRegressor().Apply(ReadMesh(seq / "mesh" / "000001.ply").vertices);
  for (int k = 0; k < expected.rows(); ++k)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(j[(35 + k) * 3 + c], expected(k, c), 1e-5) << k;  // PLY float32
  EXPECT_TRUE(report["regressed_joint_error_world_m"]["all"].is_number());
  // The trajectory is the model's own root joint (joint_output.h TrajectoryPoint), recomputed here
  // by posing the model with the written params.npz, not the regressed root of joints.npy.
  const NpzArchive params = ReadNpz(seq / "params.npz");
  const std::vector<double> betas = params.at("betas").ToDoubles(), pose = params.at("pose").ToDoubles(),
                            transl = params.at("transl").ToDoubles(), traj = ReadNpy(seq / "trajectory.npy").ToDoubles();
  const int nj = Model().num_joints();
  for (int t = 0; t < 2; ++t) {
    model::ModelParams p = model::ModelParams::Zero(Model());
    p.betas = Eigen::Map<const Eigen::VectorXd>(betas.data(), static_cast<Eigen::Index>(betas.size()));
    for (int k = 0; k < nj; ++k)
      for (int c = 0; c < 3; ++c) p.pose(k, c) = pose[(t * nj + k) * 3 + c];
    p.translation = Vec3d(transl[3 * t], transl[3 * t + 1], transl[3 * t + 2]);
    p.scale = params.at("scale").ToDoubles()[0];
    const Vec3d root = model::Forward(Model(), p).joints.row(0).transpose();
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(traj[3 * t + c], root[c], 1e-9) << t;
    const Vec3d regressed(j[(35 * t) * 3], j[(35 * t) * 3 + 1], j[(35 * t) * 3 + 2]);
    EXPECT_GT((regressed - root).norm(), 1e-3) << "the regressed root is another point of the body";
  }
  EXPECT_EQ(man.json["trajectory_source"], kTrajectorySourceText);
}

// --joints map: the model's own joints, paired with the rigs' by name (the comparison).
TEST(OracleFitTest, JointsMapWritesTheModelJointsWithTheNameMap) {
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 2);
  OracleFitOptions o = CommandOptions(dir);
  o.joints.source = JointSource::kMap;
  RunOracleFit(o);
  const formats::PredictionManifest man = formats::ReadPredictionManifest(dir / "pred");
  EXPECT_EQ(man.joint_layout, "custom");
  EXPECT_EQ(man.joint_map.size(), 32u);
  EXPECT_EQ(man.json["joint_source"]["joints"], "map");
  EXPECT_TRUE(formats::CheckPrediction(dir / "pred", dir / "data").empty());
}

TEST(OracleFitTest, AMissingGtMeshIsOneErrorAndWritesNothing) {
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 2);
  fs::remove(dir / "data" / "dogA1_walk_follow" / "mesh" / "000001.ply");
  paw4d::testing::ExpectError<ValueError>([&] { RunOracleFit(CommandOptions(dir)); }, "000001.ply");
  EXPECT_FALSE(fs::exists(dir / "pred"));
  // The executable: non-zero exit, the file named on stderr.
  const std::string cmd = paw4d::testing::ToolPath("paw4d-recon") + " oracle-fit " + (dir / "data").string() + " --out " +
                          (dir / "pred").string() + " 2> " + (dir / "stderr.txt").string();
  EXPECT_NE(paw4d::testing::RunCommand(cmd), 0);
  EXPECT_NE(ReadFileBytes(dir / "stderr.txt").find("000001.ply: GT mesh missing"), std::string::npos)
      << ReadFileBytes(dir / "stderr.txt");
}

TEST(OracleFitTest, NanVerticesInAGtMeshAreOneErrorNamingTheFile) {
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 2);
  const fs::path file = dir / "data" / "dogA1_walk_follow" / "mesh" / "000000.ply";
  // WritePly refuses NaN: patch vertex 10's y (float32 x, y, z per vertex after the header).
  std::string bytes = ReadFileBytes(file);
  const size_t data = bytes.find("end_header\n") + std::string("end_header\n").size();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&bytes[data + (10 * 3 + 1) * sizeof(float)], &nan, sizeof(float));
  std::ofstream(file, std::ios::binary) << bytes;
  paw4d::testing::ExpectError<Error>([&] { RunOracleFit(CommandOptions(dir)); }, "000000.ply");
  EXPECT_FALSE(fs::exists(dir / "pred" / "manifest.json"));
}

TEST(OracleFitTest, UnknownSequenceIsAUsageError) {
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 1);
  OracleFitOptions o = CommandOptions(dir);
  o.sequences = {"catZ9_walk_fixed"};
  paw4d::testing::ExpectError<UsageError>([&] { RunOracleFit(o); }, "catZ9_walk_fixed");
}

// --split is parsed once (the command line, formats::ParseSplit): a bad word is one UsageError
// naming the option; an ablation split of an eval-only dataset selects nothing, a ValueError
// naming the split; Check() rejects a value outside the enum.
TEST(OracleFitTest, SplitIsParsedOnceAndAnEmptySplitIsOneError) {
  paw4d::testing::ExpectError<UsageError>([] { formats::ParseSplit("train"); }, "--split train");
  paw4d::testing::TempDir dir;
  WriteModelDataset(dir / "data", 1);
  OracleFitOptions o = CommandOptions(dir);
  o.split = formats::ParseSplit("ablation");
  paw4d::testing::ExpectError<ValueError>([&] { RunOracleFit(o); }, "no sequence in split 'ablation'");
  EXPECT_FALSE(fs::exists(dir / "pred" / "manifest.json"));
  o.split = static_cast<formats::Split>(7);
  paw4d::testing::ExpectError<UsageError>([&] { o.Check(); }, "--split");
}

}  // namespace
}  // namespace paw4d::recon
