// Signed-distance primitives and smooth unions. See geometry/sdf.h.
#include "geometry/sdf.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>

namespace paw4d::geometry {

double RoundConeDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b, double ra, double rb) {
  // Inigo Quilez, "Round cone - exact" (MIT).
  const Vec3d ba = b - a;
  const double l2 = ba.squaredNorm();
  if (l2 < 1e-20) return (p - a).norm() - std::max(ra, rb);
  const double rr = ra - rb;
  const double a2 = l2 - rr * rr;
  // One sphere contains the other: the larger one is the shape.
  if (a2 <= 0) return ra > rb ? (p - a).norm() - ra : (p - b).norm() - rb;
  const double il2 = 1.0 / l2;
  const Vec3d pa = p - a;
  const double y = pa.dot(ba);
  const double z = y - l2;
  const double x2 = (pa * l2 - ba * y).squaredNorm();
  const double y2 = y * y * l2;
  const double z2 = z * z * l2;
  const double k = (rr > 0 ? 1.0 : -1.0) * rr * rr * x2;  // rr = 0: k = 0 whatever the sign
  if ((z > 0 ? 1.0 : -1.0) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - rb;
  if ((y > 0 ? 1.0 : -1.0) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - ra;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - ra;
}

double EllipsoidDistance(const Vec3d& q, const Vec3d& r) {
  const double k0 = q.cwiseQuotient(r).norm();
  const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
  if (k1 < 1e-300) return -r.minCoeff();  // the centre
  return k0 * (k0 - 1.0) / k1;
}

double SmoothMin(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

Vec3d CentralDifferenceGradient(const std::function<double(const Vec3d&)>& f, const Vec3d& p, double h) {
  Vec3d g;
  for (int c = 0; c < 3; ++c) {
    Vec3d e = Vec3d::Zero();
    e[c] = h;
    g[c] = (f(p + e) - f(p - e)) / (2 * h);
  }
  return g;
}

Mat3d FrameAlong(const Vec3d& dir, const Vec3d& hint) {
  const Vec3d x = dir.normalized();
  Vec3d y = hint - hint.dot(x) * x;
  if (y.norm() < 1e-9) y = (std::abs(x.z()) < 0.9 ? Vec3d::UnitZ() : Vec3d::UnitY()).cross(x);
  y.normalize();
  Mat3d frame;
  frame.col(0) = x;
  frame.col(1) = y;
  frame.col(2) = x.cross(y);
  return frame;
}

// ---- SdfPrimitive -------------------------------------------------------------------------

SdfPrimitive SdfPrimitive::RoundCone(const Vec3d& a, const Vec3d& b, double ra, double rb, double blend, int tag) {
  SdfPrimitive p;
  p.kind = Kind::kRoundCone;
  p.anchor = a;
  p.cone_end = b - a;
  p.ra = ra;
  p.rb = rb;
  p.blend = blend;
  p.tag = tag;
  p.Update();
  return p;
}

SdfPrimitive SdfPrimitive::Ellipsoid(const Vec3d& center, const Vec3d& radii, double blend, int tag,
                                     const Mat3d& rotation) {
  SdfPrimitive p;
  p.kind = Kind::kEllipsoid;
  p.anchor = center;
  p.world_from_local = rotation;
  p.radii = radii;
  p.blend = blend;
  p.tag = tag;
  p.Update();
  return p;
}

SdfPrimitive& SdfPrimitive::Squash(const Vec3d& axis, double factor) {
  const Vec3d u = axis.normalized();
  world_from_local = (Mat3d::Identity() + (factor - 1.0) * u * u.transpose()) * world_from_local;
  Update();
  return *this;
}

void SdfPrimitive::Update() {
  local_from_world_ = world_from_local.inverse();
  // Singular values of L: square roots of the eigenvalues of LᵀL (ascending).
  const Vec3d eig = Eigen::SelfAdjointEigenSolver<Mat3d>(world_from_local.transpose() * world_from_local,
                                                          Eigen::EigenvaluesOnly).eigenvalues();
  distance_scale_ = std::sqrt(std::max(eig[0], 0.0));
  // value ≥ σ_min · (local distance) ≥ (σ_min / σ_max) · (world distance); the ellipsoid bound
  // is at least r_min / r_max of the distance in its local frame.
  cull_scale_ = distance_scale_ / std::sqrt(eig[2]);
  if (kind == Kind::kEllipsoid) cull_scale_ *= radii.minCoeff() / radii.maxCoeff();
}

void SdfPrimitive::Scale(double s) {
  anchor *= s;
  cone_end *= s;
  ra *= s;
  rb *= s;
  radii *= s;
  blend *= s;
}

double SdfPrimitive::Eval(const Vec3d& p) const {
  const Vec3d q = local_from_world_ * (p - anchor);
  const double d = kind == Kind::kRoundCone ? RoundConeDistance(q, Vec3d::Zero(), cone_end, ra, rb)
                                            : EllipsoidDistance(q, radii);
  return d * distance_scale_;
}

void SdfPrimitive::Bounds(Vec3d* lo, Vec3d* hi) const {
  // The image of a local sphere of radius r is an ellipsoid with half-extents r·‖row_i(L)‖;
  // a round cone is the convex hull of its two end spheres.
  const Vec3d row_norms = world_from_local.rowwise().norm();
  if (kind == Kind::kRoundCone) {
    const Vec3d b = anchor + world_from_local * cone_end;
    *lo = (anchor - ra * row_norms).cwiseMin(b - rb * row_norms);
    *hi = (anchor + ra * row_norms).cwiseMax(b + rb * row_norms);
  } else {
    const Vec3d half = (world_from_local * radii.asDiagonal()).rowwise().norm();
    *lo = anchor - half;
    *hi = anchor + half;
  }
}

// ---- SdfUnion -----------------------------------------------------------------------------

void SdfUnion::Add(SdfPrimitive primitive) {
  primitive.Update();
  Vec3d lo, hi;
  primitive.Bounds(&lo, &hi);
  primitives_.push_back(primitive);
  box_lo_.push_back(lo);
  box_hi_.push_back(hi);
}

void SdfUnion::ClipBelow(double ground_z) {
  clip_ = true;
  ground_z_ = ground_z;
}

void SdfUnion::Scale(double s) {
  std::vector<SdfPrimitive> old;
  old.swap(primitives_);
  box_lo_.clear();
  box_hi_.clear();
  for (SdfPrimitive& p : old) {
    p.Scale(s);
    Add(p);
  }
  ground_z_ *= s;
}

double SdfUnion::ValueLowerBound(size_t i, const Vec3d& p) const {
  return primitives_[i].cull_scale_ * (box_lo_[i] - p).cwiseMax(p - box_hi_[i]).cwiseMax(0.0).norm();
}

double SdfUnion::Eval(const Vec3d& p) const {
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < primitives_.size(); ++i) {
    const SdfPrimitive& prim = primitives_[i];
    // The smooth minimum equals min(d, x) when x ≥ d + blend: a primitive farther than that
    // cannot change the union. (The bound holds outside the box only: 0 inside it.)
    const double lower = ValueLowerBound(i, p);
    if (lower > 0 && lower > d + prim.blend) continue;
    d = SmoothMin(d, prim.Eval(p), prim.blend);
  }
  if (clip_) d = std::max(d, ground_z_ - p.z());
  return d;
}

int SdfUnion::NearestTag(const Vec3d& p) const {
  double best = std::numeric_limits<double>::infinity();
  int tag = -1;
  for (size_t i = 0; i < primitives_.size(); ++i) {
    const double lower = ValueLowerBound(i, p);
    if (lower > 0 && lower >= best) continue;
    const double d = primitives_[i].Eval(p);
    if (d < best) {
      best = d;
      tag = primitives_[i].tag;
    }
  }
  return tag;
}

Vec3d SdfUnion::Gradient(const Vec3d& p, double h) const {
  return CentralDifferenceGradient([this](const Vec3d& x) { return Eval(x); }, p, h);
}

void SdfUnion::Bounds(Vec3d* lo, Vec3d* hi, double margin) const {
  *lo = Vec3d::Constant(std::numeric_limits<double>::infinity());
  *hi = -*lo;
  for (size_t i = 0; i < primitives_.size(); ++i) {
    *lo = lo->cwiseMin(box_lo_[i]);
    *hi = hi->cwiseMax(box_hi_[i]);
  }
  if (clip_) lo->z() = std::max(lo->z(), ground_z_);
  *lo = lo->array() - margin;
  *hi = hi->array() + margin;
}

}  // namespace paw4d::geometry
