#include "geometry/winding.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

namespace paw4d::geometry {

namespace {
constexpr double kFourPi = 4.0 * std::numbers::pi;
constexpr int kLeafSize = 2;
}  // namespace

double TriangleSolidAngle(const Vec3d& a0, const Vec3d& b0, const Vec3d& c0, const Vec3d& q) {
  const Vec3d a = a0 - q, b = b0 - q, c = c0 - q;
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double numerator = a.dot(b.cross(c));
  const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  if (numerator == 0 && denominator <= 0) return 0.0;  // q on the triangle's plane outside it / on it
  return 2.0 * std::atan2(numerator, denominator);
}

double WindingNumberBrute(const MatX3d& vertices, const MatX3i& faces, const Vec3d& q) {
  double sum = 0;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    sum += TriangleSolidAngle(vertices.row(faces(f, 0)), vertices.row(faces(f, 1)), vertices.row(faces(f, 2)), q);
  return sum / kFourPi;
}

FastWindingNumber::FastWindingNumber(const MatX3d& vertices, const MatX3i& faces, double beta_coarse, double beta_precise)
    : beta_coarse_(beta_coarse), beta_precise_(beta_precise) {
  const int nf = static_cast<int>(faces.rows());
  a_.resize(nf);
  b_.resize(nf);
  c_.resize(nf);
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0);
  std::vector<Vec3d> centroids(nf);
  for (int f = 0; f < nf; ++f) {
    a_[f] = vertices.row(faces(f, 0));
    b_[f] = vertices.row(faces(f, 1));
    c_[f] = vertices.row(faces(f, 2));
    centroids[f] = (a_[f] + b_[f] + c_[f]) / 3.0;
  }
  bbox_lo_ = Vec3d::Constant(std::numeric_limits<double>::infinity());
  bbox_hi_ = -bbox_lo_;
  if (nf == 0) return;
  nodes_.reserve(2 * (nf / kLeafSize + 1) + 1);
  Build(0, nf, centroids);
  std::vector<Vec3d> a(nf), b(nf), c(nf);
  for (int i = 0; i < nf; ++i) a[i] = a_[order_[i]], b[i] = b_[order_[i]], c[i] = c_[order_[i]];
  a_.swap(a);
  b_.swap(b);
  c_.swap(c);
  bbox_lo_ = nodes_[0].lo;
  bbox_hi_ = nodes_[0].hi;
}

int FastWindingNumber::Build(int begin, int end, std::vector<Vec3d>& centroids) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  Node node;
  node.begin = begin;
  node.end = end;
  node.lo = Vec3d::Constant(std::numeric_limits<double>::infinity());
  node.hi = -node.lo;
  node.normal_sum.setZero();
  node.moment.setZero();
  Vec3d weighted = Vec3d::Zero();
  double area_total = 0;
  for (int i = begin; i < end; ++i) {
    const int f = order_[i];
    for (const Vec3d* v : {&a_[f], &b_[f], &c_[f]}) {
      node.lo = node.lo.cwiseMin(*v);
      node.hi = node.hi.cwiseMax(*v);
    }
    const Vec3d area_vector = 0.5 * (b_[f] - a_[f]).cross(c_[f] - a_[f]);
    const double area = area_vector.norm();
    node.normal_sum += area_vector;
    weighted += area * centroids[f];
    area_total += area;
  }
  node.center = area_total > 0 ? Vec3d(weighted / area_total) : Vec3d(0.5 * (node.lo + node.hi));
  for (int i = begin; i < end; ++i) {
    const int f = order_[i];
    const Vec3d area_vector = 0.5 * (b_[f] - a_[f]).cross(c_[f] - a_[f]);
    node.moment += (centroids[f] - node.center) * area_vector.transpose();
    for (const Vec3d* v : {&a_[f], &b_[f], &c_[f]}) node.radius = std::max(node.radius, (*v - node.center).norm());
  }
  if (end - begin > kLeafSize) {
    int axis = 0;
    const Vec3d extent = node.hi - node.lo;
    extent.maxCoeff(&axis);
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int x, int y) {
      return centroids[x][axis] < centroids[y][axis] || (centroids[x][axis] == centroids[y][axis] && x < y);
    });
    node.left = Build(begin, mid, centroids);
    node.right = Build(mid, end, centroids);
  }
  nodes_[id] = node;
  return id;
}

double FastWindingNumber::Eval(int id, const Vec3d& q, double beta2) const {
  const Node& node = nodes_[id];
  const Vec3d r = node.center - q;  // from the query to the cluster
  const double d2 = r.squaredNorm();
  if (d2 > beta2 * node.radius * node.radius) {
    // Far field: Σ a n · f(p), f(p) = (p − q) / |p − q|³, expanded to first order about center.
    const double d = std::sqrt(d2), inv3 = 1.0 / (d2 * d), inv5 = inv3 / d2;
    const double order1 = node.normal_sum.dot(r) * inv3;
    const double order2 = node.moment.trace() * inv3 - 3.0 * r.dot(node.moment * r) * inv5;
    return (order1 + order2) / kFourPi;
  }
  if (node.left < 0) {
    double sum = 0;
    for (int i = node.begin; i < node.end; ++i) sum += TriangleSolidAngle(a_[i], b_[i], c_[i], q);
    return sum / kFourPi;
  }
  return Eval(node.left, q, beta2) + Eval(node.right, q, beta2);
}


bool FastWindingNumber::Overlaps(int id, const Vec3d& lo, const Vec3d& hi) const {
  const Node& node = nodes_[id];
  if ((node.lo.array() > hi.array()).any() || (node.hi.array() < lo.array()).any()) return false;
  if (node.left < 0) {
    for (int i = node.begin; i < node.end; ++i) {
      const Vec3d tlo = a_[i].cwiseMin(b_[i]).cwiseMin(c_[i]), thi = a_[i].cwiseMax(b_[i]).cwiseMax(c_[i]);
      if (!((tlo.array() > hi.array()).any() || (thi.array() < lo.array()).any())) return true;
    }
    return false;
  }
  return Overlaps(node.left, lo, hi) || Overlaps(node.right, lo, hi);
}

bool FastWindingNumber::AnyTriangleBoxOverlaps(const Vec3d& lo, const Vec3d& hi) const {
  return !nodes_.empty() && Overlaps(0, lo, hi);
}

}  // namespace paw4d::geometry
