#include "dataset_gen/camera_path.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace paw4d::gen {

std::vector<FrameBox> FrameBoxes(const std::vector<MatX3d>& frames_in_world) {
  std::vector<FrameBox> boxes;
  boxes.reserve(frames_in_world.size());
  for (const auto& x : frames_in_world) {
    PAW4D_CHECK(x.rows() > 0, "empty frame");
    boxes.push_back({x.colwise().minCoeff().transpose(), x.colwise().maxCoeff().transpose()});
  }
  return boxes;
}

std::vector<Vec3d> SmoothTrajectory(const std::vector<Vec3d>& points, double sigma_frames) {
  if (sigma_frames <= 0 || points.size() < 2) return points;
  const int n = static_cast<int>(points.size());
  const int radius = static_cast<int>(std::ceil(3 * sigma_frames));
  // Odd reflection at both ends (p[-k] = 2 p[0] - p[k]): straight-line motion is kept exactly,
  // so the tracked point does not lag at the start and end of the sequence.
  auto at = [&](int j) -> Vec3d {
    if (j < 0) return 2.0 * points[0] - points[std::min(-j, n - 1)];
    if (j >= n) return 2.0 * points[n - 1] - points[std::max(2 * (n - 1) - j, 0)];
    return points[j];
  };
  std::vector<Vec3d> out(n);
  for (int i = 0; i < n; ++i) {
    Vec3d sum = Vec3d::Zero();
    double wsum = 0;
    for (int j = i - radius; j <= i + radius; ++j) {
      double w = std::exp(-0.5 * (j - i) * (j - i) / (sigma_frames * sigma_frames));
      sum += w * at(j);
      wsum += w;
    }
    out[i] = sum / wsum;
  }
  return out;
}

ViewCheck CheckInView(const CameraSequence& cameras, const std::vector<FrameBox>& boxes, double near) {
  PAW4D_CHECK(cameras.frames.size() == boxes.size(), "{} cameras for {} frames", cameras.frames.size(), boxes.size());
  ViewCheck check;
  check.min_border_px = std::numeric_limits<double>::infinity();
  for (size_t f = 0; f < boxes.size(); ++f) {
    const Camera& cam = cameras.frames[f];
    const int w = cam.intrinsics.width, h = cam.intrinsics.height;
    for (int c = 0; c < 8; ++c) {
      Vec3d p((c & 1) ? boxes[f].hi.x() : boxes[f].lo.x(), (c & 2) ? boxes[f].hi.y() : boxes[f].lo.y(),
              (c & 4) ? boxes[f].hi.z() : boxes[f].lo.z());
      Vec3d xc = cam.CameraFromWorld(p);
      double border;
      if (xc.z() < near) {
        check.all_in_front = false;
        border = -std::numeric_limits<double>::infinity();
      } else {
        Vec2d uv = cam.ProjectFromCamera(xc);
        // Pixel centres run from 0 to W-1; the image edge is at -0.5 and W-0.5.
        border = std::min({uv.x() + 0.5, (w - 0.5) - uv.x(), uv.y() + 0.5, (h - 0.5) - uv.y()});
      }
      if (border < check.min_border_px) {
        check.min_border_px = border;
        check.worst_frame = static_cast<int>(f);
      }
    }
  }
  return check;
}

namespace {

Mat3d RotationFromAxisAngle(const Vec3d& w) {
  double angle = w.norm();
  if (angle < 1e-15) return Mat3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

}  // namespace

CameraPath ComputeCameraPath(const std::vector<FrameBox>& boxes, const CameraPathParams& p) {
  if (boxes.empty()) throw ValueError("", "camera path for zero frames", "the sequence has no frames");
  if (!(p.fov_x_rad > 0 && p.fov_x_rad < 3.0) || !(p.fill > 0) || p.width <= 0 || p.height <= 0 || !(p.fps > 0))
    throw ValueError("", "camera path parameters out of range (fov_x, fill, size, fps)", "check the plan");
  const int n = static_cast<int>(boxes.size());
  Intrinsics K = Intrinsics::FromHorizontalFov(p.fov_x_rad, p.width, p.height);

  FrameBox all = boxes[0];
  for (const auto& b : boxes) {
    all.lo = all.lo.cwiseMin(b.lo);
    all.hi = all.hi.cwiseMax(b.hi);
  }
  const bool fixed = p.mode == CameraMode::kFixed;
  const double extent = fixed ? (all.hi - all.lo).norm() : (boxes[0].hi - boxes[0].lo).norm();
  PAW4D_CHECK(extent > 0, "zero extent");
  const Vec3d offset(p.target_offset.x() * extent, p.target_offset.y() * extent, 0.0);

  CameraPath path;
  path.targets.resize(n);
  if (fixed) {
    for (int f = 0; f < n; ++f) path.targets[f] = all.center() + offset;
  } else {
    std::vector<Vec3d> centers(n);
    for (int f = 0; f < n; ++f) centers[f] = boxes[f].center();
    auto smooth = SmoothTrajectory(centers, p.smoothing_s * p.fps);
    for (int f = 0; f < n; ++f) path.targets[f] = smooth[f] + offset;
  }

  // Width-limited start distance; the aspect ratio and the margin are handled by enlargement.
  path.start_distance = extent / (p.fill * 2.0 * std::tan(0.5 * p.fov_x_rad));
  // Jitter noise: fixed per frame and component, independent of the distance.
  std::vector<Vec3d> jitter_rot(n, Vec3d::Zero()), jitter_trans(n, Vec3d::Zero());
  if (p.mode != CameraMode::kOrbit)
    for (int f = 0; f < n; ++f)
      for (int c = 0; c < 3; ++c) {
        jitter_rot[f][c] = p.jitter_rotation_sigma_rad * HashNormal(fmt::format("{}/jitter/{}/r{}", p.jitter_key, f, c));
        jitter_trans[f][c] = p.jitter_translation_sigma * HashNormal(fmt::format("{}/jitter/{}/t{}", p.jitter_key, f, c));
      }

  const double margin_px = p.margin * std::min(p.width, p.height);
  double distance = path.start_distance;
  for (int attempt = 0; attempt <= 80; ++attempt) {
    CameraSequence seq;
    std::vector<Isometry3d> base(n);
    for (int f = 0; f < n; ++f) {
      double az = p.azimuth_rad;
      if (p.mode == CameraMode::kOrbit && n > 1) az += p.orbit_angle_rad * f / (n - 1.0);
      Vec3d dir(std::cos(p.elevation_rad) * std::cos(az), std::cos(p.elevation_rad) * std::sin(az),
                std::sin(p.elevation_rad));
      // Fixed: every frame uses frame 0's pose (targets are all equal anyway).
      Vec3d target = path.targets[fixed ? 0 : f];
      Camera cam = LookAt(target + distance * dir, target, K);
      base[f] = cam.world_from_camera;
      // Jitter: rotate about the camera centre (camera axes) and shift the centre (world).
      Isometry3d jittered = cam.world_from_camera;
      jittered.linear() = cam.world_from_camera.linear() * RotationFromAxisAngle(jitter_rot[f]);
      jittered.translation() += distance * jitter_trans[f];
      cam.world_from_camera = jittered;
      seq.frames.push_back(cam);
    }
    ViewCheck check = CheckInView(seq, boxes, p.near);
    if (check.all_in_front && check.min_border_px >= margin_px) {
      path.cameras = std::move(seq);
      path.base_poses = std::move(base);
      path.distance = distance;
      path.enlargements = attempt;
      return path;
    }
    distance *= 1.05;
  }
  throw ValueError("", fmt::format("no camera distance up to {:.1f} m keeps the animal in view", distance),
                   "lower the fill range or raise the field of view in the plan");
}

}  // namespace paw4d::gen
