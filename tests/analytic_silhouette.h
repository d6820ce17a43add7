#pragma once
// Ground-truth silhouettes that do not come from a rasteriser: the exact silhouette of an
// ellipsoid under a pinhole camera, decided per pixel centre (the integer coordinate,
// docs/conventions.md) by the closed-form ray / ellipsoid intersection. Used where a test would
// otherwise score a rasterised mask against a mask rasterised by the same code.
//
// A polyhedron inscribed in an ellipsoid (an icosphere mapped onto it) lies between the
// ellipsoid shrunk about its centre by the polyhedron's in-radius ratio and the ellipsoid itself;
// both are convex, so its silhouette lies between theirs, pixel by pixel. IouBracket turns that
// into bounds that any correct rasteriser + IoU must meet.
#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/types.h"

namespace paw4d::testing {

// Ellipsoid {x : |diag(1/semi_axes) · rotationᵀ (x − centre)| ≤ 1}, world metres.
struct Ellipsoid {
  Vec3d centre = Vec3d::Zero();
  Vec3d semi_axes = Vec3d::Ones();
  Mat3d rotation = Mat3d::Identity();  // world_from_ellipsoid axes
  Ellipsoid Scaled(double s) const { return {centre, s * semi_axes, rotation}; }
};

// The ray from the camera centre through pixel centre (u, v), x(s) = o + s·d with d the
// world direction of camera ray (x', y', 1) (so s is the planar depth), in the frame where `el` is
// the unit ball: q = E(o − c), e = E d.
struct UnitBallRay {
  Vec3d q, e;
};
inline UnitBallRay RayInUnitBallFrame(const Camera& camera, double u, double v, const Ellipsoid& el) {
  const Intrinsics& k = camera.intrinsics;
  const Vec3d dir_cam((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  const Vec3d dir = camera.world_from_camera.linear() * dir_cam;
  const Vec3d inv_axes = el.semi_axes.cwiseInverse();
  return {inv_axes.cwiseProduct(el.rotation.transpose() * (camera.center_in_world() - el.centre)),
          inv_axes.cwiseProduct(el.rotation.transpose() * dir)};
}

// True when the ray through pixel centre (u, v) meets `el` in front of the camera: |q + s e|² = 1
// has a root s > 0 iff (q·e)² ≥ |e|² (|q|² − 1) and (q·e < 0 or |q| ≤ 1).
inline bool RayHitsEllipsoid(const Camera& camera, double u, double v, const Ellipsoid& el) {
  const auto [q, e] = RayInUnitBallFrame(camera, u, v, el);
  const double qe = q.dot(e), qq = q.squaredNorm() - 1.0;
  if (qq <= 0) return true;  // the camera is inside
  return qe < 0 && qe * qe >= e.squaredNorm() * qq;
}

// Planar depth (metres) of the nearest surface point of `el` seen through pixel centre (u, v), or 0
// when the ray misses it (camera outside `el`): the smaller root of |q + s e|² = 1 when positive.
inline double EllipsoidDepth(const Camera& camera, double u, double v, const Ellipsoid& el) {
  const auto [q, e] = RayInUnitBallFrame(camera, u, v, el);
  const double a = e.squaredNorm(), b = q.dot(e), disc = b * b - a * (q.squaredNorm() - 1.0);
  if (disc < 0) return 0;
  const double s = (-b - std::sqrt(disc)) / a;
  return s > 0 ? s : 0;
}

// 8-bit mask (255 = a ray through the pixel centre meets one of the ellipsoids).
inline cv::Mat EllipsoidSilhouette(const Camera& camera, const std::vector<Ellipsoid>& ellipsoids) {
  const Intrinsics& k = camera.intrinsics;
  cv::Mat mask(k.height, k.width, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < k.height; ++v)
    for (int u = 0; u < k.width; ++u)
      for (const Ellipsoid& el : ellipsoids)
        if (RayHitsEllipsoid(camera, u, v, el)) {
          mask.at<uint8_t>(v, u) = 255;
          break;
        }
  return mask;
}

// Points of the unit sphere (rows) mapped onto `el`: x ↦ centre + rotation · diag(semi_axes) · x.
inline MatX3d OnEllipsoid(const MatX3d& unit_points, const Ellipsoid& el) {
  const Mat3d m = el.rotation * el.semi_axes.asDiagonal();
  return (unit_points * m.transpose()).rowwise() + el.centre.transpose();
}

// Smallest distance from the centre of a unit-sphere polyhedron (rows of `unit_vertices` on the
// unit sphere, closed triangle mesh `faces`) to its face planes: the polyhedron contains the ball
// of this radius and is contained in the unit ball.
inline double InRadiusRatio(const MatX3d& unit_vertices, const MatX3i& faces) {
  double r = 1.0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Vec3d a = unit_vertices.row(faces(f, 0)), b = unit_vertices.row(faces(f, 1)), c = unit_vertices.row(faces(f, 2));
    r = std::min(r, std::abs((b - a).cross(c - a).normalized().dot(a)));
  }
  return r;
}

// Bounds on IoU(P, G) for any P with inner ⊆ P ⊆ outer (masks 0/255, same size):
// |inner ∩ G| / |outer ∪ G| ≤ IoU ≤ |outer ∩ G| / |inner ∪ G|.
struct IouBounds {
  double lo = 0, hi = 1;
};
inline IouBounds IouBracket(const cv::Mat& inner, const cv::Mat& outer, const cv::Mat& gt) {
  auto count = [](const cv::Mat& m) { return static_cast<double>(cv::countNonZero(m)); };
  cv::Mat a, b;
  cv::bitwise_and(inner, gt, a);
  cv::bitwise_or(outer, gt, b);
  const double lo = count(a) / std::max(1.0, count(b));
  cv::bitwise_and(outer, gt, a);
  cv::bitwise_or(inner, gt, b);
  const double hi = count(a) / std::max(1.0, count(b));
  return {lo, hi};
}

}  // namespace paw4d::testing
