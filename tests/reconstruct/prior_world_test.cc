// ORMA from estimated priors (reconstruct/prior_world.h, pipeline.h): depth calibration against
// the cameras, the ground normal, the world scale, and the whole reconstruction on simulated
// priors (dataset_gen/prior_sim.h) at level 0 against the ground-truth run.
#include "reconstruct/prior_world.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/npy.h"
#include "dataset_gen/prior_sim.h"
#include "reconstruct/pipeline.h"
#include "tests/reconstruct/toy_dataset.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

constexpr int kSize = 48;

// Frames looking at the ground plane z = 0, the camera moving forward, sideways and up (a
// translation parallel to the plane would leave the plane's depth maps unchanged and the scale
// unobservable); a square "animal" mask in the middle.
SequenceInputs GroundScene(double depth_factor, const Mat3d& world_rotation = Mat3d::Identity(), double world_scale = 1) {
  SequenceInputs in;
  in.name = "ground";
  const Intrinsics k = Intrinsics::FromFocal(50, kSize, kSize);
  for (int t = 0; t < 6; ++t) {
    FrameObservation o;
    const Camera gt = LookAt(Vec3d(0.15 * t, -3.0 + 0.3 * t, 1.2 + 0.25 * t), Vec3d(0.15 * t, 1.0 + 0.3 * t, 0.0), k);
    cv::Mat depth(kSize, kSize, CV_32F, cv::Scalar(0));
    testing::AddGroundDepth(gt, &depth);
    o.camera = gt;
    o.camera.world_from_camera.linear() = world_rotation * gt.world_from_camera.linear();
    o.camera.world_from_camera.translation() = world_scale * (world_rotation * gt.world_from_camera.translation());
    o.mask.assign(kSize * kSize, 0.0);
    for (int v = 18; v < 30; ++v)
      for (int u = 18; u < 30; ++u) o.mask[v * kSize + u] = 1.0;
    o.depth.assign(kSize * kSize, 0.0);
    for (int q = 0; q < kSize * kSize; ++q) o.depth[q] = depth_factor * world_scale * depth.ptr<float>()[q];
    PrepareObservation(&o, 0.01, "frame");
    in.frames.push_back(o);
  }
  return in;
}

TEST(PriorWorldTest, DepthScaleIsCalibratedByMultiViewConsistency) {
  for (double factor : {0.2, 2.5}) {
    Json rep;
    const auto c = CalibrateDepthScale(GroundScene(factor), &rep);
    ASSERT_TRUE(c.has_value()) << rep.dump();
    EXPECT_NEAR(*c * factor, 1.0, 0.01) << rep.dump();
  }
  // A camera that does not move cannot tell the scale: no answer, rather than a wrong one.
  SequenceInputs still = GroundScene(2.0);
  for (auto& f : still.frames) f.camera = still.frames[0].camera, f.depth = still.frames[0].depth;
  Json rep;
  EXPECT_FALSE(CalibrateDepthScale(still, &rep).has_value()) << rep.dump();
}

TEST(PriorWorldTest, GroundNormalIsFoundInAMovedWorld) {
  const Mat3d r = Eigen::AngleAxisd(1.1, Vec3d(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  Json rep;
  const auto up = EstimateGroundUp(GroundScene(1.0, r, 3.0), &rep);
  ASSERT_TRUE(up.has_value()) << rep.dump();
  EXPECT_GT(up->dot(r * Vec3d::UnitZ()), std::cos(0.2 * M_PI / 180)) << rep.dump();
}

RunOptions ToyRun(const paw4d::testing::TempDir& dir, const fs::path& out) {
  RunOptions o;
  o.all = dir / "data";
  o.out = out;
  o.model = dir / "toy.npz";
  o.iterations = 60;
  o.rsc_refine_iterations = 20;
  o.fit_size = 64;
  return o;
}

gen::PriorSimOptions LevelZeroSimulation(const paw4d::testing::TempDir& dir) {
  gen::PriorSimOptions sim;
  sim.dataset = dir / "data";
  sim.out = dir / "priors";
  sim.level = 0;
  sim.world_scale = 3;
  sim.seed = 4;
  return sim;
}

Mat3d RotationOf(const Json& rows) {
  Mat3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = rows[i][j].get<double>();
  return r;
}

// At level 0 the priors are the dataset in a world moved by a similarity (scale 3): the fit world
// of the priors must be the dataset run's fit world. Its axes are the similarity's rotation times
// the dataset run's heading (the reference camera looking along +y), and its world scale is 3
// times what the same estimator says on the dataset's metric inputs (the estimator depends on the
// scene, not on the world it is written in).
TEST(PriorWorldTest, LevelZeroFitWorldIsTheDatasetFitWorldMoved) {
  paw4d::testing::TempDir dir;
  testing::WriteToyDataset(dir / "data", dir / "toy.npz", 6, 64, /*ground=*/true);
  const Json pm = gen::SimulatePriors(LevelZeroSimulation(dir));
  const std::string name = "toyA1_walk_follow";
  const Json& sim = pm["sequences"][name]["simulation"]["prior_from_dataset"];
  const model::ArticulatedModel model = model::LoadModel(dir / "toy.npz");
  const Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());

  SequenceInputs gt = LoadSequenceInputs(dir / "data" / name, SequenceInputOptions{"", 64}, model);
  SequenceInputs prior = LoadSequenceInputs(dir / "data" / name, SequenceInputOptions{dir / "priors", 64}, model);
  ASSERT_FALSE(prior.cameras_metric);
  const int frame = 2;
  Json heading_report;
  const Mat3d heading = CanonicalHeading(gt, frame, Mat3d::Identity(), &heading_report);
  // The heading turns the reference camera's optical axis onto +y of the fit world.
  const Vec3d axis = heading.transpose() * gt.frames[frame].camera.world_from_camera.linear().col(2);
  EXPECT_NEAR(std::atan2(axis.y(), axis.x()), M_PI / 2, 1e-9);
  Json gt_report;
  const double gt_scale = EstimateWorldScale(model, betas, gt, frame, heading, 1.0, &gt_report);

  const Json rep = PrepareFitWorld(&prior, model, betas, frame);
  const Mat3d expected_axes = RotationOf(sim["rotation"]) * heading;
  const double angle = Eigen::AngleAxisd(prior.world.rotation.transpose() * expected_axes).angle();
  EXPECT_LT(angle, 0.5 * M_PI / 180) << rep.dump();
  EXPECT_NEAR(prior.world.scale / gt_scale, 3.0, 0.03) << rep.dump() << "\n" << gt_report.dump();
  // The assumed animal size divides the scale.
  Json half_report;
  EXPECT_NEAR(EstimateWorldScale(model, betas, gt, frame, heading, 0.5, &half_report), 2 * gt_scale, 1e-9 * gt_scale);
  // The dataset run itself gets the heading too (and no scale).
  const Json gt_rep = PrepareFitWorld(&gt, model, betas, frame);
  EXPECT_EQ(gt.world.scale, 1.0);
  EXPECT_LT((gt.world.rotation - heading).norm(), 1e-12) << gt_rep.dump();
  std::printf("level 0, world scale 3: estimated %.4f = 3 x %.4f (the estimate on the dataset's inputs x %.4f), axes off by %.3f deg\n",
              prior.world.scale, gt_scale, prior.world.scale / gt_scale, angle * 180 / M_PI);
}

// The level-0 priors are the ground truth in a world moved by a similarity of scale 3: the
// reconstruction in that world, mapped back with the recorded similarity, is close to the
// ground-truth-camera run (root track within 5 cm), and the prediction carries the prior's
// cameras and honest flags.
TEST(PriorWorldTest, LevelZeroPriorsReproduceTheGroundTruthRun) {
  paw4d::testing::TempDir dir;
  testing::WriteToyDataset(dir / "data", dir / "toy.npz", 6, 64, /*ground=*/true);
  const Json pm = gen::SimulatePriors(LevelZeroSimulation(dir));
  const std::string name = "toyA1_walk_follow";
  const Json& w = pm["sequences"][name]["simulation"]["prior_from_dataset"];
  Mat3d rot;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rot(i, j) = w["rotation"][i][j].get<double>();
  const Vec3d tr(w["translation"][0].get<double>(), w["translation"][1].get<double>(), w["translation"][2].get<double>());

  ASSERT_EQ(RunRecon(ToyRun(dir, dir / "gt_pred")), 0);
  RunOptions o = ToyRun(dir, dir / "prior_pred");
  o.priors = dir / "priors";
  ASSERT_EQ(RunRecon(o), 0);

  const Json m = ReadManifest(dir / "prior_pred" / "manifest.json", "paw4d.prediction", "1.1.0");
  EXPECT_EQ(m["places_in_world"], true);
  EXPECT_EQ(m["uses_gt_cameras"], false);
  EXPECT_EQ(m["uses_gt_masks"], false);
  EXPECT_EQ(m["uses_gt_depth"], false);
  EXPECT_EQ(m["dataset"]["manifest_sha256"], Sha256File(dir / "data" / "manifest.json"));
  const Json gm = ReadManifest(dir / "gt_pred" / "manifest.json", "paw4d.prediction", "1.1.0");
  EXPECT_EQ(gm["uses_gt_cameras"], true);
  EXPECT_EQ(gm["uses_gt_depth"], true);
  // The prediction's cameras are the prior's.
  const CameraSequence pc = ReadCameras(dir / "prior_pred" / name / "cameras.json");
  const CameraSequence sc = ReadCameras(dir / "priors" / name / "cameras.json");
  for (size_t t = 0; t < pc.frames.size(); ++t)
    EXPECT_LT((pc.frames[t].world_from_camera.matrix() - sc.frames[t].world_from_camera.matrix()).norm(), 1e-12);

  const Json log = ReadJson(dir / "prior_pred" / name / "fit_log.json");
  const double world_scale = log["prior_world"]["input_world"]["scale"].get<double>();
  // The world scale is the model's size on the reference frame's depth: ≈ 3 up to the preset
  // shape's misfit on one partial view (measured 2.77, −8 %).
  EXPECT_NEAR(world_scale, 3.0, 0.3) << log["prior_world"].dump();
  const Json glog = ReadJson(dir / "gt_pred" / name / "fit_log.json");
  const double iou_gt = glog["final"]["mean_iou"].get<double>(), iou_prior = log["final"]["mean_iou"].get<double>();
  // Silhouettes fit at least as well as with the dataset's inputs (the fit world differs from the
  // metric one by the scale estimate's error, so the two fits are not identical).
  EXPECT_GT(iou_prior, iou_gt - 0.05);
  // Trajectory mapped back into the dataset's world with the recorded similarity.
  const auto tg = ReadNpy(dir / "gt_pred" / name / "trajectory.npy").ToDoubles();
  const auto tp = ReadNpy(dir / "prior_pred" / name / "trajectory.npy").ToDoubles();
  double max_err = 0;
  for (size_t t = 0; t * 3 < tg.size(); ++t) {
    const Vec3d p(tp[3 * t], tp[3 * t + 1], tp[3 * t + 2]);
    const Vec3d back = rot.transpose() * (p - tr) / 3.0;
    max_err = std::max(max_err, (back - Vec3d(tg[3 * t], tg[3 * t + 1], tg[3 * t + 2])).norm());
  }
  EXPECT_LT(max_err, 0.05) << "root track differs from the GT-camera run by " << max_err << " m";
  std::printf("level 0, world scale 3: estimated %.4f, IoU %.4f vs %.4f (GT cameras), root track max diff %.4f m\n",
              world_scale, iou_prior, iou_gt, max_err);
}

}  // namespace
}  // namespace paw4d::recon
