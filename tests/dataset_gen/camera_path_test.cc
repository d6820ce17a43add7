// Camera paths: follow keeps every vertex in frame, fixed moves only by jitter, orbit covers
// its angle; the distance is enlarged when the sampled fill does not fit.
#include "dataset_gen/camera_path.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/errors.h"
#include "tests/dataset_gen/gen_test_util.h"

namespace paw4d::gen {
namespace {

// A walking box animal: 3 m along +x in 60 frames, turning towards +y in the second half.
std::vector<MatX3d> Walk() {
  Anime a = testing::BoxAnimal(60, 30, 1.5, [](int t, MatX3d& x) {
    if (t > 30) x.col(1).array() += 0.04 * (t - 30) * (t - 30) / 30.0;
  });
  return a.frames;
}

CameraPathParams Params(CameraMode mode) {
  CameraPathParams p;
  p.mode = mode;
  p.width = 160;
  p.height = 120;
  p.fov_x_rad = 50 * M_PI / 180;
  p.azimuth_rad = 1.0;
  p.elevation_rad = 0.3;
  p.fill = 0.7;
  p.target_offset = Vec2d(0.05, -0.03);
  p.jitter_rotation_sigma_rad = mode == CameraMode::kOrbit ? 0 : 0.004;
  p.jitter_translation_sigma = mode == CameraMode::kOrbit ? 0 : 0.004;
  p.orbit_angle_rad = mode == CameraMode::kOrbit ? -2.5 : 0;
  p.fps = 30;
  p.jitter_key = "test";
  return p;
}

// Every vertex of every frame projects inside the image (not only the box corners).
void ExpectAllVerticesInView(const CameraPath& path, const std::vector<MatX3d>& frames) {
  for (size_t f = 0; f < frames.size(); ++f) {
    const Camera& cam = path.cameras.frames[f];
    for (int i = 0; i < frames[f].rows(); ++i) {
      Vec3d x = frames[f].row(i).transpose();
      ASSERT_GT(cam.CameraFromWorld(x).z(), 0.05);
      Vec2d uv = cam.Project(x);
      ASSERT_GE(uv.x(), -0.5) << "frame " << f;
      ASSERT_LE(uv.x(), cam.intrinsics.width - 0.5) << "frame " << f;
      ASSERT_GE(uv.y(), -0.5) << "frame " << f;
      ASSERT_LE(uv.y(), cam.intrinsics.height - 0.5) << "frame " << f;
    }
  }
}

double RotationAngle(const Mat3d& a, const Mat3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

TEST(CameraPath, FollowKeepsTheAnimalInFrameAndTracks) {
  auto frames = Walk();
  auto boxes = FrameBoxes(frames);
  CameraPath path = ComputeCameraPath(boxes, Params(CameraMode::kFollow));
  ASSERT_EQ(path.cameras.frames.size(), frames.size());
  ViewCheck check = CheckInView(path.cameras, boxes);
  EXPECT_TRUE(check.all_in_front);
  EXPECT_GE(check.min_border_px, 0.04 * 120 - 1e-9);
  ExpectAllVerticesInView(path, frames);
  // Tracking: the camera centre moves with the animal (3 m along x), and the animal's centre
  // projects near the image centre in every frame.
  double moved = (path.cameras.frames.back().center_in_world() - path.cameras.frames[0].center_in_world()).x();
  EXPECT_GT(moved, 2.5);
  for (size_t f = 0; f < frames.size(); ++f) {
    Vec2d uv = path.cameras.frames[f].Project(boxes[f].center());
    EXPECT_LT((uv - Vec2d(79.5, 59.5)).norm(), 40.0) << f;
  }
  // One intrinsics for the whole sequence, centred principal point.
  for (const auto& c : path.cameras.frames) {
    EXPECT_EQ(c.intrinsics.fx, path.cameras.frames[0].intrinsics.fx);
    EXPECT_DOUBLE_EQ(c.intrinsics.cx, 79.5);
    EXPECT_DOUBLE_EQ(c.intrinsics.cy, 59.5);
  }
}

TEST(CameraPath, FixedMovesOnlyByJitter) {
  auto frames = Walk();
  auto boxes = FrameBoxes(frames);
  CameraPathParams p = Params(CameraMode::kFixed);
  CameraPath path = ComputeCameraPath(boxes, p);
  ExpectAllVerticesInView(path, frames);
  const double rot_bound = 5 * std::sqrt(3.0) * p.jitter_rotation_sigma_rad;
  const double trans_bound = 5 * std::sqrt(3.0) * p.jitter_translation_sigma * path.distance;
  double max_rot = 0, max_trans = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    // The un-jittered pose is identical for all frames...
    EXPECT_TRUE(path.base_poses[f].isApprox(path.base_poses[0], 1e-14));
    // ...and the real pose differs from it by the jitter only.
    const auto& pose = path.cameras.frames[f].world_from_camera;
    double rot = RotationAngle(pose.linear(), path.base_poses[0].linear());
    double trans = (pose.translation() - path.base_poses[0].translation()).norm();
    EXPECT_LE(rot, rot_bound);
    EXPECT_LE(trans, trans_bound);
    max_rot = std::max(max_rot, rot);
    max_trans = std::max(max_trans, trans);
  }
  EXPECT_GT(max_rot, 0.0);  // jitter is present
  EXPECT_GT(max_trans, 0.0);
  // Without jitter the camera does not move at all.
  p.jitter_rotation_sigma_rad = p.jitter_translation_sigma = 0;
  CameraPath still = ComputeCameraPath(boxes, p);
  for (const auto& c : still.cameras.frames)
    EXPECT_TRUE(c.world_from_camera.isApprox(still.cameras.frames[0].world_from_camera, 1e-15));
}

TEST(CameraPath, OrbitCoversItsAngle) {
  auto frames = Walk();
  auto boxes = FrameBoxes(frames);
  CameraPathParams p = Params(CameraMode::kOrbit);
  CameraPath path = ComputeCameraPath(boxes, p);
  ExpectAllVerticesInView(path, frames);
  // Azimuth of the camera centre around its look-at target, unwrapped over the frames.
  double total = 0, prev = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    Vec3d d = path.cameras.frames[f].center_in_world() - path.targets[f];
    double az = std::atan2(d.y(), d.x());
    if (f > 0) {
      double step = std::remainder(az - prev, 2 * M_PI);
      EXPECT_LT(step, 0.0);  // monotonic in the sampled direction (negative angle)
      total += step;
    }
    prev = az;
    // Constant elevation.
    EXPECT_NEAR(std::asin(d.z() / d.norm()), p.elevation_rad, 1e-9);
  }
  EXPECT_NEAR(total, p.orbit_angle_rad, 1e-9);
}

TEST(CameraPath, EnlargesDistanceWhenTheFillDoesNotFit) {
  auto frames = Walk();
  auto boxes = FrameBoxes(frames);
  CameraPathParams p = Params(CameraMode::kFollow);
  p.fill = 1.6;  // would overflow the image
  CameraPath path = ComputeCameraPath(boxes, p);
  EXPECT_GT(path.enlargements, 0);
  EXPECT_GT(path.distance, path.start_distance);
  ExpectAllVerticesInView(path, frames);
}

// docs/generator.md: "fill" is the fraction of the image width the body covers at the start
// distance, d = extent / (fill · 2 tan(fov_x / 2)) with extent = frame 0's bounding-box diagonal
// (fixed: the whole trajectory's). Checked through the camera itself: a segment of length
// `extent` through the target, along the camera's x axis, projects to fill × width pixels.
TEST(CameraPath, StartDistanceMakesTheBodyFillTheSampledWidth) {
  const auto boxes = FrameBoxes(Walk());
  for (const CameraMode mode : {CameraMode::kFollow, CameraMode::kFixed}) {
    SCOPED_TRACE(mode == CameraMode::kFixed ? "fixed" : "follow");
    CameraPathParams p = Params(mode);
    p.jitter_rotation_sigma_rad = p.jitter_translation_sigma = 0;
    p.fill = 0.3;  // small enough that no enlargement is needed
    const CameraPath path = ComputeCameraPath(boxes, p);
    ASSERT_EQ(path.enlargements, 0);
    ASSERT_EQ(path.distance, path.start_distance);
    Vec3d lo = boxes[0].lo, hi = boxes[0].hi;
    if (mode == CameraMode::kFixed)
      for (const auto& b : boxes) lo = lo.cwiseMin(b.lo), hi = hi.cwiseMax(b.hi);
    const double extent = (hi - lo).norm();
    const Camera& cam = path.cameras.frames[0];
    const Vec3d right = cam.world_from_camera.linear().col(0);
    const Vec2d a = cam.Project(path.targets[0] - 0.5 * extent * right), b = cam.Project(path.targets[0] + 0.5 * extent * right);
    EXPECT_NEAR((b - a).norm(), p.fill * p.width, 1e-9 * p.width);
    EXPECT_NEAR(path.start_distance, extent / (p.fill * 2 * std::tan(0.5 * p.fov_x_rad)), 1e-12 * path.start_distance);
  }
}

TEST(CameraPath, DeterministicJitter) {
  auto boxes = FrameBoxes(Walk());
  CameraPath a = ComputeCameraPath(boxes, Params(CameraMode::kFollow));
  CameraPath b = ComputeCameraPath(boxes, Params(CameraMode::kFollow));
  for (size_t f = 0; f < boxes.size(); ++f)
    EXPECT_TRUE(a.cameras.frames[f].world_from_camera.isApprox(b.cameras.frames[f].world_from_camera, 0.0));
}

TEST(SmoothTrajectory, KeepsConstantsAndLines) {
  std::vector<Vec3d> c(20, Vec3d(1, 2, 3)), line;
  for (int i = 0; i < 40; ++i) line.emplace_back(i * 0.1, 0, 0);
  for (const auto& p : SmoothTrajectory(c, 3.0)) EXPECT_NEAR((p - Vec3d(1, 2, 3)).norm(), 0, 1e-12);
  auto s = SmoothTrajectory(line, 2.0);
  for (int i = 0; i < 40; ++i) EXPECT_NEAR(s[i].x(), i * 0.1, 1e-12);  // odd reflection keeps lines
  // A step is smoothed: the middle lies between the plateaus.
  std::vector<Vec3d> step;
  for (int i = 0; i < 40; ++i) step.emplace_back(i < 20 ? 0.0 : 1.0, 0, 0);
  auto t = SmoothTrajectory(step, 3.0);
  EXPECT_GT(t[19].x(), 0.2);
  EXPECT_LT(t[19].x(), 0.8);
}

TEST(CameraPath, BadParametersThrow) {
  auto boxes = FrameBoxes(Walk());
  CameraPathParams p = Params(CameraMode::kFollow);
  p.fov_x_rad = 0;
  EXPECT_THROW(ComputeCameraPath(boxes, p), ValueError);
  EXPECT_THROW(ComputeCameraPath({}, Params(CameraMode::kFollow)), ValueError);
}

}  // namespace
}  // namespace paw4d::gen
