#include "eval/kdtree.h"

#include <algorithm>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace paw4d::eval {

KdTree3::KdTree3(const MatX3d& points) {
  const int n = static_cast<int>(points.rows());
  points_.assign(points.data(), points.data() + 3 * static_cast<size_t>(n));
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0);
  if (n == 0) return;
  nodes_.reserve(2 * (n / kLeafSize + 1) + 1);
  Build(0, n);
  // Reorder the coordinates so that leaves are contiguous in memory.
  std::vector<double> reordered(points_.size());
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) reordered[3 * i + k] = points(order_[i], k);
  points_.swap(reordered);
}

int KdTree3::Build(int begin, int end) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({});
  Node node;
  node.begin = begin;
  node.end = end;
  for (int k = 0; k < 3; ++k) {
    node.lo[k] = std::numeric_limits<double>::infinity();
    node.hi[k] = -std::numeric_limits<double>::infinity();
  }
  for (int i = begin; i < end; ++i)
    for (int k = 0; k < 3; ++k) {
      const double v = points_[3 * order_[i] + k];
      node.lo[k] = std::min(node.lo[k], v);
      node.hi[k] = std::max(node.hi[k], v);
    }
  if (end - begin > kLeafSize) {
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (node.hi[k] - node.lo[k] > node.hi[axis] - node.lo[axis]) axis = k;
    const int mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end, [&](int a, int b) {
      const double va = points_[3 * a + axis], vb = points_[3 * b + axis];
      return va < vb || (va == vb && a < b);
    });
    node.left = Build(begin, mid);
    node.right = Build(mid, end);
  }
  nodes_[id] = node;
  return id;
}

namespace {
inline double BoxDistance2(const double* lo, const double* hi, const double* q) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = q[k] < lo[k] ? lo[k] - q[k] : (q[k] > hi[k] ? q[k] - hi[k] : 0.0);
    d2 += d * d;
  }
  return d2;
}
}  // namespace

void KdTree3::Search(int node_id, const double* q, int* best, double* best_d2) const {
  const Node& node = nodes_[node_id];
  if (node.left < 0) {
    for (int i = node.begin; i < node.end; ++i) {
      const double* p = &points_[3 * i];
      const double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
      const double d2 = dx * dx + dy * dy + dz * dz;
      if (d2 < *best_d2 || (d2 == *best_d2 && order_[i] < *best)) {
        *best_d2 = d2;
        *best = order_[i];
      }
    }
    return;
  }
  const Node& a = nodes_[node.left];
  const Node& b = nodes_[node.right];
  const double da = BoxDistance2(a.lo, a.hi, q), db = BoxDistance2(b.lo, b.hi, q);
  const int first = da <= db ? node.left : node.right;
  const int second = da <= db ? node.right : node.left;
  const double d_first = std::min(da, db), d_second = std::max(da, db);
  if (d_first <= *best_d2) Search(first, q, best, best_d2);
  if (d_second <= *best_d2) Search(second, q, best, best_d2);
}

int KdTree3::Nearest(const double* q, double* squared_distance) const {
  int best = std::numeric_limits<int>::max();
  double best_d2 = std::numeric_limits<double>::infinity();
  if (!nodes_.empty()) Search(0, q, &best, &best_d2);
  if (squared_distance) *squared_distance = best_d2;
  return best;
}

std::vector<double> NearestSquaredDistances(const MatX3d& queries, const KdTree3& targets) {
  std::vector<double> out(queries.rows());
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, queries.rows(), 256), [&](const auto& range) {
    for (Eigen::Index i = range.begin(); i != range.end(); ++i) {
      const double q[3] = {queries(i, 0), queries(i, 1), queries(i, 2)};
      targets.Nearest(q, &out[i]);
    }
  });
  return out;
}

std::vector<double> NearestSquaredDistancesBrute(const MatX3d& queries, const MatX3d& targets) {
  std::vector<double> out(queries.rows(), std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < queries.rows(); ++i)
    for (Eigen::Index j = 0; j < targets.rows(); ++j)
      out[i] = std::min(out[i], (queries.row(i) - targets.row(j)).squaredNorm());
  return out;
}

}  // namespace paw4d::eval
