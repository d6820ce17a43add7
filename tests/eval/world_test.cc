// Closed-form tests of the world-grounded motion metrics (eval/world_metrics.h) and of the
// per-sequence world alignment with its documented fallbacks (eval/world_alignment.h).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/camera.h"
#include "core/errors.h"
#include "eval/world_alignment.h"
#include "eval/world_metrics.h"

namespace paw4d::eval {
namespace {

// A fixed random similarity (scale in [0.2, 5]).
Similarity RandomSimilarity(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0, 1);
  Similarity s;
  s.rotation = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
  s.scale = std::exp(std::uniform_real_distribution<double>(std::log(0.2), std::log(5.0))(rng));
  s.translation = Vec3d(n(rng), n(rng), n(rng)) * 3;
  return s;
}

Similarity Inverse(const Similarity& s) {
  Similarity inv;
  inv.scale = 1 / s.scale;
  inv.rotation = s.rotation.transpose();
  inv.translation = -inv.scale * (inv.rotation * s.translation);
  return inv;
}

// The camera moved into the similarity's world: centre mapped, rotation composed (no scale).
Isometry3d Moved(const Similarity& s, const Isometry3d& world_from_camera) {
  Isometry3d m = Isometry3d::Identity();
  m.linear() = s.rotation * world_from_camera.linear();
  m.translation() = s.Apply(Vec3d(world_from_camera.translation()));
  return m;
}

MatX3d RandomPoints(int n, uint64_t seed, double scale = 0.3) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> d(0, scale);
  MatX3d p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << d(rng), d(rng), d(rng);
  return p;
}

void ExpectSimilarityNear(const Similarity& a, const Similarity& b, double tol) {
  EXPECT_NEAR(a.scale, b.scale, tol * b.scale);
  EXPECT_LT((a.rotation - b.rotation).norm(), tol);
  EXPECT_LT((a.translation - b.translation).norm(), tol * (1 + b.translation.norm()));
}

// ---- W-MPJPE / WA-MPJPE --------------------------------------------------------------------

TEST(WorldMpjpe, ZeroForAnySimilarityPerSegment) {
  // 150 frames = segments [0, 100) and [100, 150), each moved by its own similarity: both
  // metrics re-align per segment and give 0; one Sim(3) for the whole sequence would not.
  PointTrack track;
  for (int t = 0; t < 150; ++t) {
    const MatX3d gt = RandomPoints(8, 100 + t) + MatX3d::Constant(8, 3, 0.01 * t);
    const Similarity s = RandomSimilarity(t < 100 ? 1 : 2);
    track.frames.push_back(t);
    track.gt.push_back(gt);
    track.pred.push_back(s.Apply(gt));
  }
  for (int k : {2, 0}) {
    const auto e = SegmentAlignedJointErrors(track, 100, k);
    ASSERT_EQ(e.size(), 150u);
    for (double v : e) EXPECT_NEAR(v, 0.0, 1e-6);
  }
  const auto single = SegmentAlignedJointErrors(track, 1000, 0);
  EXPECT_GT(FiniteMean(single), 10.0);  // mm: one similarity cannot fit both halves
}

TEST(WorldMpjpe, FirstTwoFramesAlignmentLeavesLaterOffsetClosedForm) {
  // Pred = GT on the first two frames of the segment, GT + e afterwards: the two-frame Sim(3)
  // is the identity, so frames 2.. err by ‖e‖ exactly and W-MPJPE = ‖e‖·(n−2)/n · 1000.
  const Vec3d e(0.03, -0.04, 0);  // ‖e‖ = 5 cm
  PointTrack track;
  const int n = 10;
  for (int t = 0; t < n; ++t) {
    const MatX3d gt = RandomPoints(6, 7 + t);
    MatX3d pred = gt;
    if (t >= 2) pred.rowwise() += e.transpose();
    track.frames.push_back(t);
    track.gt.push_back(gt);
    track.pred.push_back(pred);
  }
  const auto w = SegmentAlignedJointErrors(track, 100, 2);
  EXPECT_NEAR(w[0], 0.0, 1e-9);
  EXPECT_NEAR(w[5], 50.0, 1e-9);
  EXPECT_NEAR(FiniteMean(w), 50.0 * (n - 2) / n, 1e-9);
  // The whole-segment alignment absorbs part of the offset.
  EXPECT_LT(FiniteMean(SegmentAlignedJointErrors(track, 100, 0)), FiniteMean(w));
}

TEST(WorldMpjpe, DegenerateSegmentIsNaN) {
  PointTrack track;  // one point per frame, first two frames = 2 points < 3
  for (int t = 0; t < 4; ++t) {
    track.frames.push_back(t);
    track.gt.push_back(MatX3d(Eigen::RowVector3d(t, 0, 0)));
    track.pred.push_back(MatX3d(Eigen::RowVector3d(t, 0, 0)));
  }
  const auto w = SegmentAlignedJointErrors(track, 100, 2);
  EXPECT_TRUE(std::isnan(FiniteMean(w)));
}

// ---- RTE ------------------------------------------------------------------------------------

TEST(Rte, DoubledStraightPathClosedForm) {
  // GT root at (t, 0, 0), t = 0..4: path length 4 m. Prediction (2t, 0, 0). The rigid fit
  // aligns centroids (x = 2) without scale: errors |t − 2| = 2, 1, 0, 1, 2, mean 1.2 m,
  // RTE = 1.2 / 4 · 100 = 30 %.
  PointTrack root;
  for (int t = 0; t < 5; ++t) {
    root.frames.push_back(t);
    root.gt.push_back(MatX3d(Eigen::RowVector3d(t, 0, 0)));
    root.pred.push_back(MatX3d(Eigen::RowVector3d(2 * t, 0, 0)));
  }
  EXPECT_NEAR(RootTranslationError(root), 30.0, 1e-9);
  // A rigidly moved copy scores 0.
  Similarity rigid = RandomSimilarity(3);
  rigid.scale = 1;
  for (int t = 0; t < 5; ++t) root.pred[t] = rigid.Apply(root.gt[t]);
  EXPECT_NEAR(RootTranslationError(root), 0.0, 1e-9);
  // A static GT animal has no displacement to normalise by.
  for (int t = 0; t < 5; ++t) root.gt[t] = MatX3d(Eigen::RowVector3d(1, 1, 0));
  EXPECT_TRUE(std::isnan(RootTranslationError(root)));
}

// ---- Acceleration error ---------------------------------------------------------------------

TEST(AccelerationError, ConstantAccelerationClosedForm) {
  // GT static; prediction x = ½ a (t/fps)²: second difference a/fps², times fps² = a.
  const double fps = 24, a = 3.0;
  PointTrack track;
  for (int t = 0; t < 12; ++t) {
    if (t == 7) continue;  // a missing frame removes the triples that need it
    const double x = 0.5 * a * (t / fps) * (t / fps);
    track.frames.push_back(t);
    track.gt.push_back(MatX3d::Zero(2, 3));
    MatX3d p = MatX3d::Zero(2, 3);
    p.col(0).setConstant(x);
    track.pred.push_back(p);
  }
  EXPECT_NEAR(AccelerationError(track, fps), a, 1e-9);
  for (auto& p : track.pred) p.setZero();
  EXPECT_NEAR(AccelerationError(track, fps), 0.0, 1e-12);
}

// ---- Paw sliding ----------------------------------------------------------------------------

TEST(PawSliding, PlantedPawsClosedForm) {
  // Four GT paws; paws 0, 1 stand still on the ground (planted); paw 2 is lifted 10 cm above
  // its lowest height from frame 1 on (not planted then); paw 3 moves at 1 m/s (not planted).
  // The prediction moves every paw at 0.5 m/s horizontally (and 0.2 m/s vertically, which
  // does not count): sliding = 0.5 m/s over the planted (paw, t) pairs.
  const double fps = 25;
  PointTrack paws;
  for (int t = 0; t < 10; ++t) {
    MatX3d gt = MatX3d::Zero(4, 3), pred = MatX3d::Zero(4, 3);
    gt(2, 2) = t >= 1 ? 0.10 : 0.0;
    gt(3, 0) = 1.0 * t / fps;
    for (int j = 0; j < 4; ++j) pred.row(j) << 0.3 * t / fps, 0.4 * t / fps, 0.2 * t / fps;
    paws.frames.push_back(t);
    paws.gt.push_back(gt);
    paws.pred.push_back(pred);
  }
  EXPECT_NEAR(PawSliding(paws, fps), 0.5, 1e-9);
  // A perfect prediction of planted paws does not slide.
  paws.pred = paws.gt;
  EXPECT_NEAR(PawSliding(paws, fps), 0.0, 1e-12);
  // Nothing planted: NaN.
  PlantedPaw strict;
  strict.max_speed_mps = -1;
  EXPECT_TRUE(std::isnan(PawSliding(paws, fps, strict)));
}

// ---- World alignment ------------------------------------------------------------------------

// An orbit of cameras around the origin and a wandering animal, in GT world; the prediction
// is the same scene in the world of `s` (exact data, so every fit recovers s⁻¹).
struct Scene {
  WorldAlignInputs in;
  Similarity s;
  Scene(int frames, bool orbit, bool animal_moves, uint64_t seed = 5) : s(RandomSimilarity(seed)) {
    in.pred_track.resize(frames, 3);
    in.gt_track.resize(frames, 3);
    for (int t = 0; t < frames; ++t) {
      const double a = orbit ? 0.3 * t : 0.0;
      const Camera c = LookAt(Vec3d(3 * std::cos(a), 3 * std::sin(a), 1.5), Vec3d(0, 0, 0.3), Intrinsics::FromFocal(100, 64, 48));
      in.gt_world_from_camera.push_back(c.world_from_camera);
      in.pred_world_from_camera.push_back(Moved(s, c.world_from_camera));
      const Vec3d root = animal_moves ? Vec3d(0.2 * std::sin(0.5 * t), 0.3 * std::cos(0.3 * t), 0.3 + 0.05 * t) : Vec3d(0.1, 0, 0.3);
      in.gt_track.row(t) = root.transpose();
      in.pred_track.row(t) = s.Apply(root).transpose();
      const MatX3d joints = RandomPoints(5, 40).rowwise() + root.transpose();
      in.gt_joints.push_back(joints);
      in.pred_joints.push_back(s.Apply(joints));
    }
  }
};

TEST(WorldAlignment, AutoUsesCamerasWhenTheyMoveAndRecoversTheSimilarity) {
  const Scene scene(12, true, true);
  const WorldAlignment a = AlignWorld(scene.in, WorldAlign::kAuto, false);
  EXPECT_EQ(a.used, "cameras");
  EXPECT_NE(a.reason.find("auto"), std::string::npos);
  ExpectSimilarityNear(a.transform, Inverse(scene.s), 1e-9);
  EXPECT_LT(a.residual_m, 1e-9);
  EXPECT_GT(a.conditioning, kMinPlanarity);
  EXPECT_EQ(a.points, 12);
}

TEST(WorldAlignment, AutoIsNoneInTheGtWorld) {
  const Scene scene(12, true, true);
  const WorldAlignment a = AlignWorld(scene.in, WorldAlign::kAuto, true);
  EXPECT_EQ(a.used, "none");
  EXPECT_EQ(a.transform.scale, 1.0);
  EXPECT_NE(a.reason.find("GT cameras"), std::string::npos);
}

TEST(WorldAlignment, StaticCameraUsesTrajectory) {
  const Scene scene(12, false, true);
  const WorldAlignment a = AlignWorld(scene.in, WorldAlign::kAuto, false);
  EXPECT_EQ(a.used, "trajectory");
  EXPECT_NE(a.reason.find("static"), std::string::npos) << a.reason;
  ExpectSimilarityNear(a.transform, Inverse(scene.s), 1e-9);
}

TEST(WorldAlignment, DegenerateCasesFallBackToTheCameraPoseAndSaySo) {
  for (const auto& [frames, orbit, moves, what] :
       std::vector<std::tuple<int, bool, bool, std::string>>{{12, false, false, "static"}, {1, true, true, "point"}}) {
    const Scene scene(frames, orbit, moves);
    const WorldAlignment a = AlignWorld(scene.in, WorldAlign::kAuto, false);
    EXPECT_EQ(a.used, "camera_pose") << what;
    EXPECT_NE(a.reason.find("fell back to camera_pose"), std::string::npos) << a.reason;
    EXPECT_NE(a.reason.find(what), std::string::npos) << a.reason;
    ExpectSimilarityNear(a.transform, Inverse(scene.s), 1e-9);
  }
  // Collinear: camera and animal both move along one line (a follow shot on a straight walk).
  Scene line(10, false, false);
  for (int t = 0; t < 10; ++t) {
    Isometry3d c = line.in.gt_world_from_camera[0];
    c.translation() += Vec3d(0.2 * t, 0, 0);
    line.in.gt_world_from_camera[t] = c;
    line.in.pred_world_from_camera[t] = Moved(line.s, c);
    line.in.gt_track.row(t) = Vec3d(0.1 + 0.2 * t, 0, 0.3).transpose();
    line.in.pred_track.row(t) = line.s.Apply(Vec3d(0.1 + 0.2 * t, 0, 0.3)).transpose();
  }
  const WorldAlignment a = AlignWorld(line.in, WorldAlign::kTrajectory, false);
  EXPECT_EQ(a.requested, "trajectory");
  EXPECT_EQ(a.used, "camera_pose");
  EXPECT_NE(a.reason.find("collinear"), std::string::npos) << a.reason;
  ExpectSimilarityNear(a.transform, Inverse(line.s), 1e-9);
  // Without cameras nothing can be fitted: identity, and the reason says why.
  WorldAlignInputs no_cameras = line.in;
  no_cameras.pred_world_from_camera.clear();
  no_cameras.gt_world_from_camera.clear();
  const WorldAlignment none = AlignWorld(no_cameras, WorldAlign::kAuto, false);
  EXPECT_EQ(none.used, "none");
  EXPECT_NE(none.reason.find("identity"), std::string::npos) << none.reason;
}

// A follow shot on a straight walk: the animal walks along +x, the camera moves beside it on a
// parallel line and looks at it from a lead/lag that changes per frame (so every frame's camera
// rotation differs). Both tracks are collinear: auto falls back to camera_pose. The prediction
// is this scene in the world of `s`, each predicted camera rotation optionally perturbed by a
// seeded random rotation exp([ω]×), ω ~ N(0, σ² I₃) in the camera frame.
struct FollowShot {
  WorldAlignInputs in;
  Similarity s;
  std::vector<Mat3d> gt_rotation_per_pred;  // R_gt,t R_pred,tᵀ per frame (what frame t alone says)
  FollowShot(int frames, double sigma_rad, uint64_t seed) : s(RandomSimilarity(7)) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0, sigma_rad);
    in.pred_track.resize(frames, 3);
    in.gt_track.resize(frames, 3);
    for (int t = 0; t < frames; ++t) {
      const Vec3d root(0.1 * t, 0, 0.3);
      const Vec3d eye(0.1 * t + 0.4 * std::sin(0.7 * t), -3, 1.2);
      const Camera c = LookAt(eye, root, Intrinsics::FromFocal(100, 64, 48));
      Isometry3d pred = Moved(s, c.world_from_camera);
      const Vec3d w(n(rng), n(rng), n(rng));
      if (w.norm() > 0) pred.linear() = pred.linear() * Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
      in.gt_world_from_camera.push_back(c.world_from_camera);
      in.pred_world_from_camera.push_back(pred);
      gt_rotation_per_pred.push_back(c.world_from_camera.linear() * pred.linear().transpose());
      in.gt_track.row(t) = root.transpose();
      in.pred_track.row(t) = s.Apply(root).transpose();
    }
  }
};

double AngleBetween(const Mat3d& a, const Mat3d& b) { return Eigen::AngleAxisd(a * b.transpose()).angle(); }

TEST(WorldAlignment, CameraPoseUsesEveryFrameAndIsExactOnNoiseFreeInput) {
  const FollowShot shot(20, 0.0, 1);
  const WorldAlignment a = AlignWorld(shot.in, WorldAlign::kAuto, false);
  EXPECT_EQ(a.used, "camera_pose");
  EXPECT_NE(a.reason.find("collinear"), std::string::npos) << a.reason;
  ExpectSimilarityNear(a.transform, Inverse(shot.s), 1e-9);
  EXPECT_LT(a.residual_m, 1e-9);
}

// With per-frame rotation noise σ per axis, one frame's rotation is off by |ω| (RMS σ√3 over
// trials); the chordal mean of T frames is, to first order in σ, exp(mean ω), off by RMS σ√(3/T).
// Measured over 200 seeded trials (the RMS of the RMS estimate is within ~4 % for 600 degrees of
// freedom): the all-frame error is σ√(3/T) within ±15 %, frame 0's σ√3 within ±15 %.
TEST(WorldAlignment, CameraPoseAllFrameRotationBeatsFrameZeroBySqrtT) {
  const int frames = 25, trials = 200;
  const double sigma = 2.0 * M_PI / 180;
  double all_sq = 0, first_sq = 0;
  for (int trial = 0; trial < trials; ++trial) {
    const FollowShot shot(frames, sigma, 1000 + trial);
    const WorldAlignment a = AlignWorld(shot.in, WorldAlign::kAuto, false);
    ASSERT_EQ(a.used, "camera_pose");
    const Mat3d truth = Inverse(shot.s).rotation;
    all_sq += std::pow(AngleBetween(a.transform.rotation, truth), 2);
    first_sq += std::pow(AngleBetween(shot.gt_rotation_per_pred[0], truth), 2);
    // Noise in rotation only: the scale (camera-to-subject distances) stays exact.
    EXPECT_NEAR(a.transform.scale, 1 / shot.s.scale, 1e-9);
  }
  const double all_rms = std::sqrt(all_sq / trials), first_rms = std::sqrt(first_sq / trials);
  EXPECT_NEAR(all_rms, sigma * std::sqrt(3.0 / frames), 0.15 * sigma * std::sqrt(3.0 / frames));
  EXPECT_NEAR(first_rms, sigma * std::sqrt(3.0), 0.15 * sigma * std::sqrt(3.0));
}

TEST(WorldAlignment, FirstFramesFitsOnTheirJointsOnly) {
  Scene scene(20, true, true);
  // Frames after the first k drift away: first_frames keeps s⁻¹, trajectory does not.
  for (int t = 5; t < 20; ++t) {
    scene.in.pred_track.row(t) += Eigen::RowVector3d(0.5 * (t - 4), 0, 0);
    scene.in.pred_joints[t].rowwise() += Eigen::RowVector3d(0.5 * (t - 4), 0, 0);
  }
  const WorldAlignment first = AlignWorld(scene.in, WorldAlign::kFirstFrames, false, 5);
  EXPECT_EQ(first.used, "first_frames");
  EXPECT_EQ(first.points, 25);  // 5 frames × 5 joints
  ExpectSimilarityNear(first.transform, Inverse(scene.s), 1e-9);
  const WorldAlignment traj = AlignWorld(scene.in, WorldAlign::kTrajectory, false);
  EXPECT_GT(traj.residual_m, 0.01);
}

TEST(WorldAlignment, ParsesTheOptionNames) {
  EXPECT_EQ(ParseWorldAlign("first-frames"), WorldAlign::kFirstFrames);
  EXPECT_EQ(ParseWorldAlign("cameras"), WorldAlign::kCameras);
  EXPECT_STREQ(WorldAlignName(WorldAlign::kTrajectory), "trajectory");
  EXPECT_THROW(ParseWorldAlign("icp"), UsageError);
}

}  // namespace
}  // namespace paw4d::eval
