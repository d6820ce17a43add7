// ORMA from estimated priors (reconstruct/prior_world.h, pipeline.h): depth calibration against
// the cameras, the ground normal, the world scale, and the whole reconstruction on simulated
// priors (dataset_gen/prior_sim.h) at level 0 against the ground-truth run.
#include "reconstruct/prior_world.h"

#include <cmath>

#include <gtest/gtest.h>

#include "core/mesh.h"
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

// Cameras 0.6 rad apart on a circle of radius 3 m at 1 m height, looking at (0, 0, 0.6) over the
// ground plane z = 0 (frames T/3 apart overlap in part, as on an orbit clip).
SequenceInputs OrbitScene(double depth_factor) {
  SequenceInputs in;
  in.name = "orbit";
  const Intrinsics k = Intrinsics::FromFocal(50, kSize, kSize);
  for (int t = 0; t < 6; ++t) {
    const double a = 0.6 * t;
    FrameObservation o;
    o.camera = LookAt(Vec3d(3 * std::cos(a), 3 * std::sin(a), 1.0), Vec3d(0, 0, 0.6), k);
    cv::Mat depth(kSize, kSize, CV_32F, cv::Scalar(0));
    testing::AddGroundDepth(o.camera, &depth);
    o.mask.assign(kSize * kSize, 0.0);
    for (int v = 18; v < 30; ++v)
      for (int u = 18; u < 30; ++u) o.mask[v * kSize + u] = 1.0;
    o.depth.assign(kSize * kSize, 0.0);
    for (int q = 0; q < kSize * kSize; ++q) {
      const float z = depth.ptr<float>()[q];
      o.depth[q] = depth_factor * (z > 0 ? z : 100.0);  // the sky at a far value, as a depth prior clips it
    }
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
  // Nor can cameras orbiting at one height over the flat ground: the ground scaled by any factor
  // about each camera centre is the same horizontal plane (measured before the sharpness check:
  // accepted: here with a flank ratio 1.02, on a dev-set orbit with a factor off by 1.8).
  Json orbit_rep;
  EXPECT_FALSE(CalibrateDepthScale(OrbitScene(2.0), &orbit_rep).has_value()) << orbit_rep.dump();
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
// of the priors must be the dataset run's fit world. The dataset run estimates its up and world
// scale from the scene as the priors run does (the equivariant default), so the two fit worlds are
// the same up to a translation: equal camera orientations, camera centres and depth maps (the
// priors' depth is stored in float32: relative rounding ~1e-7), a world scale 3 times the dataset
// run's. With --metric-fit-world the dataset run keeps metres and +Z and only turns to the heading.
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
  SequenceInputs metric = gt;
  const Json metric_rep = PrepareFitWorld(&metric, model, betas, frame, 1.0, /*equivariant=*/false);
  const Json gt_rep = PrepareFitWorld(&gt, model, betas, frame, 0.9);
  const Json rep = PrepareFitWorld(&prior, model, betas, frame, 0.9);

  // The heading turns the reference camera's optical axis onto +y of the fit world.
  for (const SequenceInputs* in : {&metric, &gt, &prior}) {
    const Vec3d axis = in->frames[frame].camera.world_from_camera.linear().col(2);
    EXPECT_NEAR(std::atan2(axis.y(), axis.x()), M_PI / 2, 1e-9);
  }
  // --metric-fit-world: metres, +Z, only the heading.
  EXPECT_EQ(metric.world.scale, 1.0);
  EXPECT_LT((metric.world.rotation.col(2) - Vec3d::UnitZ()).norm(), 1e-12) << metric_rep.dump();
  // Equivariant: the dataset run estimates a scale too, and the priors' is 3 times it.
  EXPECT_NE(gt.world.scale, 1.0) << gt_rep.dump();
  EXPECT_NEAR(prior.world.scale / gt.world.scale, 3.0, 3e-6) << rep.dump() << "\n" << gt_rep.dump();
  const Mat3d expected_axes = RotationOf(sim["rotation"]) * gt.world.rotation;
  const double angle = Eigen::AngleAxisd(prior.world.rotation.transpose() * expected_axes).angle();
  EXPECT_LT(angle, 1e-5) << rep.dump() << "\n" << gt_rep.dump();
  // The fit worlds: the same cameras up to one translation, the same depth.
  const Vec3d shift = prior.frames[0].camera.center_in_world() - gt.frames[0].camera.center_in_world();
  double rot_err = 0, centre_err = 0, depth_err = 0;
  for (size_t t = 0; t < gt.frames.size(); ++t) {
    const Camera& a = gt.frames[t].camera;
    const Camera& b = prior.frames[t].camera;
    rot_err = std::max(rot_err, (a.world_from_camera.linear() - b.world_from_camera.linear()).norm());
    centre_err = std::max(centre_err, (b.center_in_world() - a.center_in_world() - shift).norm());
    ASSERT_EQ(gt.frames[t].depth.size(), prior.frames[t].depth.size());
    for (size_t q = 0; q < gt.frames[t].depth.size(); ++q) {
      const double za = gt.frames[t].depth[q], zb = prior.frames[t].depth[q];
      if (za > 0) depth_err = std::max(depth_err, std::abs(zb - za) / za);
    }
  }
  EXPECT_LT(rot_err, 1e-5);
  EXPECT_LT(centre_err, 1e-5);
  EXPECT_LT(depth_err, 1e-6);
  // The assumed animal size divides the scale.
  Json half_report;
  const double s09 = EstimateWorldScale(model, betas, metric, frame, Mat3d::Identity(), 0.9, &half_report);
  EXPECT_NEAR(EstimateWorldScale(model, betas, metric, frame, Mat3d::Identity(), 0.45, &half_report), 2 * s09, 1e-9 * s09);
  std::printf("level 0, world scale 3: estimated %.6f = 3 x %.6f (the dataset run's) x %.7f, axes off by %.2e rad, "
              "cameras %.1e / %.1e, depth %.1e\n",
              prior.world.scale, gt.world.scale, prior.world.scale / gt.world.scale / 3, angle, rot_err, centre_err, depth_err);
}

// The dataset's metric cameras with level-0 depth of another scale (× 3, `--kinds depth,masks`):
// the calibrated factor is 1/3 to within the size prior's error (the multi-view search, or when it
// cannot tell, the model's size refined by the shape stage as for the world scale of priors).
TEST(PriorWorldTest, ArbitraryDepthWithTheDatasetCamerasIsCalibrated) {
  paw4d::testing::TempDir dir;
  testing::WriteToyDataset(dir / "data", dir / "toy.npz", 6, 64, /*ground=*/true);
  gen::PriorSimOptions sim = LevelZeroSimulation(dir);
  sim.kinds = {gen::PriorKind::kDepth, gen::PriorKind::kMasks};
  gen::SimulatePriors(sim);
  const model::ArticulatedModel model = model::LoadModel(dir / "toy.npz");
  SequenceInputs in = LoadSequenceInputs(dir / "data" / "toyA1_walk_follow", SequenceInputOptions{dir / "priors", 64}, model);
  ASSERT_TRUE(in.cameras_metric);
  ASSERT_FALSE(in.depth_consistent);
  const Json rep = PrepareFitWorld(&in, model, Eigen::VectorXd::Zero(model.num_betas()), 2);
  const double factor = rep["depth_factor"].get<double>();
  EXPECT_NEAR(3 * factor, 1.0, 0.15) << rep.dump();
  std::printf("depth x 3 with the dataset's cameras: factor %.4f = 1/3 x %.4f (%s)\n", factor, 3 * factor,
              rep["depth_calibration"]["method"].get<std::string>().c_str());
}

// The level-0 priors are the ground truth in a world moved by a similarity of scale 3 (and a
// world-scale estimate that is not 3: the priors hold no metric anchor). The two runs fit in the
// same estimated fit world, so the reconstruction in the priors' world, mapped back with the
// simulated similarity, is the ground-truth-camera run: the same silhouettes, root track and
// meshes up to the float32 rounding of the priors' depth carried through the fit (measured
// 0.3 mm; the former rule, metres for the dataset's cameras, gave 16 mm and a different IoU), and
// the prediction carries the prior's cameras and honest flags.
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
  EXPECT_NEAR(iou_prior, iou_gt, 2e-4);
  // Trajectory mapped back into the dataset's world with the recorded similarity.
  const auto tg = ReadNpy(dir / "gt_pred" / name / "trajectory.npy").ToDoubles();
  const auto tp = ReadNpy(dir / "prior_pred" / name / "trajectory.npy").ToDoubles();
  double max_err = 0;
  for (size_t t = 0; t * 3 < tg.size(); ++t) {
    const Vec3d p(tp[3 * t], tp[3 * t + 1], tp[3 * t + 2]);
    const Vec3d back = rot.transpose() * (p - tr) / 3.0;
    max_err = std::max(max_err, (back - Vec3d(tg[3 * t], tg[3 * t + 1], tg[3 * t + 2])).norm());
  }
  EXPECT_LT(max_err, 0.002) << "root track differs from the GT-camera run by " << max_err << " m";
  // Every frame's mesh, mapped back the same way, on the GT-camera run's mesh.
  double max_vertex = 0;
  for (size_t t = 0; t * 3 < tg.size(); ++t) {
    const Mesh a = ReadMesh(dir / "gt_pred" / name / "mesh" / FrameFileName(static_cast<int>(t), ".ply"));
    const Mesh b = ReadMesh(dir / "prior_pred" / name / "mesh" / FrameFileName(static_cast<int>(t), ".ply"));
    ASSERT_EQ(a.vertices.rows(), b.vertices.rows());
    for (Eigen::Index i = 0; i < a.vertices.rows(); ++i) {
      const Vec3d back = rot.transpose() * (b.vertices.row(i).transpose() - tr) / 3.0;
      max_vertex = std::max(max_vertex, (back - a.vertices.row(i).transpose()).norm());
    }
  }
  EXPECT_LT(max_vertex, 0.002) << "meshes differ from the GT-camera run by " << max_vertex << " m";
  std::printf("level 0, world scale 3: estimated %.4f, IoU %.6f vs %.6f (GT cameras), root track max diff %.5f m, "
              "mesh vertices max diff %.5f m\n",
              world_scale, iou_prior, iou_gt, max_err, max_vertex);
}

// A pose prior whose source assumed another camera (AniMer: focal 1000/256 · max(W, H)) is placed
// where the fit's camera sees it at the same pixel and the same apparent size: the root projects
// to the prior's pixel, and its depth scales with the focal lengths' ratio.
TEST(PriorWorldTest, APosePriorIsPlacedAtItsPixelAndSizeUnderTheFitCamera) {
  const Intrinsics fit = Intrinsics::FromFocal(300, 256, 192);
  Intrinsics animer = Intrinsics::FromFocal(2000, 512, 384);  // 1000/256 · 512, twice the fit size
  animer.cx += 7.5, animer.cy -= 3.25;                         // and a principal point off the centre
  const Vec3d root(0.4, -0.2, 9.0);
  const Vec3d placed = SameImagePlacement(root, animer, fit);
  const Intrinsics animer_at_fit_size = animer.Resized(256, 192);
  auto pixel = [](const Intrinsics& k, const Vec3d& x) { return Vec2d(k.fx * x.x() / x.z() + k.cx, k.fy * x.y() / x.z() + k.cy); };
  EXPECT_NEAR((pixel(fit, placed) - pixel(animer_at_fit_size, root)).norm(), 0.0, 1e-9);
  EXPECT_NEAR(placed.z(), root.z() * 300.0 / 1000.0, 1e-12);  // 2000 px at 512 = 1000 px at 256
  EXPECT_NEAR((SameImagePlacement(root, fit, fit) - root).norm(), 0.0, 1e-12);  // the same camera: unchanged
  EXPECT_EQ(SameImagePlacement(root, Intrinsics{}, fit), root);  // unknown source camera: as given
  const Vec3d behind(0.1, 0.2, -0.3);
  EXPECT_EQ(SameImagePlacement(behind, animer, fit), behind);  // no pixel: as given, never NaN

  // PlacePoseInit: a rest-pose prior 9 m away under the prior's camera ends 2.7 m from the fit's
  // camera centre, its root on the same pixel.
  const model::ArticulatedModel model = testing::ToyQuadruped();
  SequenceInputs in;
  FrameObservation frame;
  frame.camera = LookAt(Vec3d(0, -4, 1.5), Vec3d(0, 0, 0.4), fit);
  in.frames.push_back(frame);
  CameraFramePose prior;
  prior.pose = MatX3d::Zero(model.num_joints(), 3);
  const model::ModelOutput rest = PoseModel(model, Eigen::VectorXd(), 1.0, FrameParams{prior.pose, Vec3d::Zero()});
  const Vec3d rest_root = rest.joints.row(0).transpose();
  prior.translation = root - rest_root;
  prior.intrinsics = animer;
  in.pose_init_camera.push_back(prior);
  in.pose_init_betas = Eigen::VectorXd::Zero(model.num_betas());
  PlacePoseInit(&in, model);
  ASSERT_TRUE(in.has_pose_init);
  const Vec3d root_in_world = in.pose_init[0].translation + rest_root;
  EXPECT_NEAR((frame.camera.Project(root_in_world) - pixel(animer_at_fit_size, root)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((frame.camera.world_from_camera.inverse() * root_in_world).z(), 2.7, 1e-9);
}

}  // namespace
}  // namespace paw4d::recon
