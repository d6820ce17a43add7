#pragma once
// Signed-distance primitives and their smooth union: the one implicit-modelling vocabulary of
// the toolkit (the built-in model's body and the procedural animals are lists of these).
//
// A primitive is a base shape in its own local coordinates q (a round cone from the origin to
// `cone_end` with end radii ra, rb, or an axis-aligned ellipsoid with semi-axes `radii`),
// placed in the world by x = anchor + L q, L = world_from_local (a rotation, possibly composed
// with squashes along world axes). Its value at x is base(L⁻¹ (x − anchor)) · σ_min(L): exact
// for unsquashed round cones, a close bound otherwise. Negative inside; units: those of the
// caller (metres in the toolkit). Everything here is pure and thread-safe.
#include <functional>
#include <vector>

#include "core/types.h"

namespace paw4d::geometry {

// Inigo Quilez's exact signed distance of a round cone: sphere ra at a, sphere rb at b, joined
// by their common tangent cone. Degenerate inputs (a = b, or one sphere inside the other) give
// the distance to the larger sphere.
double RoundConeDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b, double ra, double rb);

// Ellipsoid with semi-axes r centred at the origin, axis-aligned: Quilez's bound k0 (k0 − 1) / k1
// (exact on the surface and at the centre's sign; a close bound elsewhere).
double EllipsoidDistance(const Vec3d& q, const Vec3d& r);

// Polynomial smooth minimum with radius k (k ≤ 0: min). Equals min(a, b) when |a − b| ≥ k.
double SmoothMin(double a, double b, double k);

// Central-difference gradient of f at p with step h (6 evaluations).
Vec3d CentralDifferenceGradient(const std::function<double(const Vec3d&)>& f, const Vec3d& p, double h);

// Orthonormal frame (columns) whose first column is `dir` and whose second is as close as
// possible to `hint`.
Mat3d FrameAlong(const Vec3d& dir, const Vec3d& hint);

struct SdfPrimitive {
  enum class Kind { kRoundCone, kEllipsoid };
  Kind kind = Kind::kRoundCone;
  Vec3d anchor = Vec3d::Zero();  // world position of the local origin (cone start, ellipsoid centre)
  Mat3d world_from_local = Mat3d::Identity();
  Vec3d cone_end = Vec3d::Zero();  // round cone: end point in local coordinates
  double ra = 0, rb = 0;           // round cone: radii at the local origin and at cone_end
  Vec3d radii = Vec3d::Ones();     // ellipsoid: semi-axes along the local axes
  double blend = 0;                // smooth-union radius with the union of the earlier primitives
  int tag = -1;                    // caller's label (the joint that owns the part)

  // Round cone from a (radius ra) to b (radius rb), world frame.
  static SdfPrimitive RoundCone(const Vec3d& a, const Vec3d& b, double ra, double rb, double blend, int tag);
  // Ellipsoid at `center` with semi-axes `radii` along the columns of `rotation` (world_from_local).
  static SdfPrimitive Ellipsoid(const Vec3d& center, const Vec3d& radii, double blend, int tag,
                                const Mat3d& rotation = Mat3d::Identity());
  // Squashes the primitive as it stands by `factor` (0 < factor ≤ 1) along the world direction
  // `axis`, about its anchor. Composable.
  SdfPrimitive& Squash(const Vec3d& axis, double factor);

  double Eval(const Vec3d& p) const;
  // Axis-aligned bounds (exact for the placed spheres / ellipsoid, hence conservative).
  void Bounds(Vec3d* lo, Vec3d* hi) const;
  // Scales the whole primitive (positions, radii, blend) by s about the world origin.
  void Scale(double s);

 private:
  friend class SdfUnion;
  void Update();              // caches local_from_world and the distance scale
  Mat3d local_from_world_ = Mat3d::Identity();
  double distance_scale_ = 1;  // smallest singular value of world_from_local
  double cull_scale_ = 1;      // value ≥ cull_scale_ · (distance to the bounding box)
};

// The smooth union of primitives in insertion order, optionally intersected with the half-space
// z ≥ ground_z (flat soles on the ground plane).
class SdfUnion {
 public:
  void Add(SdfPrimitive primitive);
  const std::vector<SdfPrimitive>& primitives() const { return primitives_; }
  void ClipBelow(double ground_z);
  // Scales every primitive and the clip plane by s about the world origin.
  void Scale(double s);

  double Eval(const Vec3d& p) const;
  // Tag of the primitive with the smallest value at p (-1 when empty).
  int NearestTag(const Vec3d& p) const;
  // Central-difference gradient with step h.
  Vec3d Gradient(const Vec3d& p, double h) const;
  // Bounds of all primitives (clip plane included), grown by `margin`.
  void Bounds(Vec3d* lo, Vec3d* hi, double margin) const;

 private:
  // Lower bound of primitive i's value at p outside its box: the box distance times its cull
  // scale (for squashed primitives and ellipsoid bounds the value is below the true distance);
  // 0 inside the box, where it bounds nothing.
  double ValueLowerBound(size_t i, const Vec3d& p) const;
  std::vector<SdfPrimitive> primitives_;
  std::vector<Vec3d> box_lo_, box_hi_;
  bool clip_ = false;
  double ground_z_ = 0;
};

}  // namespace paw4d::geometry
