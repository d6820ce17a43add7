#include "geometry/kdtree.h"

#include <algorithm>
#include <limits>
#include <numeric>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/errors.h"

namespace paw4d::geometry {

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

// ---------------------------------------------------------------------------------------------
// PointGrid3

PointGrid3::PointGrid3(const MatX3d& points) { Build(points); }

void PointGrid3::Build(const MatX3d& points) {
  const int n = static_cast<int>(points.rows());
  for (int k = 0; k < 3; ++k) origin_[k] = 0, dims_[k] = 1;
  cell_ = inv_cell_ = 1;
  margin_ = 0;
  start_.assign(2, 0);
  x_.clear(), y_.clear(), z_.clear(), index_.clear();
  if (n == 0) return;
  PAW4D_CHECK_VALUE(points.allFinite(), "nearest-neighbour grid: {} points include a non-finite coordinate", n);
  double lo[3], hi[3], max_abs = 0;
  for (int k = 0; k < 3; ++k) {
    lo[k] = points.col(k).minCoeff();
    hi[k] = points.col(k).maxCoeff();
    max_abs = std::max({max_abs, std::abs(lo[k]), std::abs(hi[k])});
  }
  const double extent_max = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  const int64_t max_cells = 4 * static_cast<int64_t>(n) + 64;
  if (extent_max > 0) {
    // Cell side from the bbox volume (flat axes floored at 1/1000 of the largest extent) for
    // ~8 points per cell in volume; surface samples then get ~20 per non-empty cell (measured
    // fastest on 10k body samples: per-run overhead outweighs the extra points scanned).
    double volume = 1;
    for (int k = 0; k < 3; ++k) volume *= std::max(hi[k] - lo[k], extent_max * 1e-3);
    cell_ = std::cbrt(volume / std::max(1.0, n / 8.0));
    for (;;) {
      int64_t total = 1;
      for (int k = 0; k < 3; ++k) {
        const double cells = std::floor((hi[k] - lo[k]) / cell_) + 1;
        dims_[k] = static_cast<int>(std::min(cells, 1e9));
        total *= dims_[k];
        if (total > max_cells) break;
      }
      if (total <= max_cells) break;
      cell_ *= 1.25;
    }
  }
  inv_cell_ = 1 / cell_;
  // Slack on every cell bound: far above the rounding of cell assignment and range arithmetic.
  margin_ = 1e-6 * cell_ + 1e-13 * max_abs;
  for (int k = 0; k < 3; ++k) origin_[k] = lo[k];
  const int64_t total = static_cast<int64_t>(dims_[0]) * dims_[1] * dims_[2];
  // Counting sort by cell (stable: within a cell, original order). Buffers keep their capacity
  // across Build calls.
  cell_of_.resize(n);
  start_.assign(total + 1, 0);
  for (int i = 0; i < n; ++i) {
    const int cx = CellCoord(points(i, 0), 0), cy = CellCoord(points(i, 1), 1), cz = CellCoord(points(i, 2), 2);
    cell_of_[i] = cx + dims_[0] * (cy + dims_[1] * cz);
    ++start_[cell_of_[i] + 1];
  }
  for (int64_t c = 0; c < total; ++c) start_[c + 1] += start_[c];
  x_.resize(n);
  y_.resize(n);
  z_.resize(n);
  index_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int j = start_[cell_of_[i]]++;  // start_[c] walks to the end of cell c
    x_[j] = points(i, 0);
    y_[j] = points(i, 1);
    z_[j] = points(i, 2);
    index_[j] = i;
  }
  for (int64_t c = total; c > 0; --c) start_[c] = start_[c - 1];
  start_[0] = 0;
}

namespace {
// Lower bound of |v - w| over w in slab k of an axis (slab widened by `margin` both sides).
inline double SlabDistance(double v, double origin, double cell, double margin, int k) {
  const double lo = origin + k * cell - margin, hi = origin + (k + 1) * cell + margin;
  return v < lo ? lo - v : (v > hi ? v - hi : 0.0);
}
}  // namespace

// Scans reordered points [a, b) for one closer than (b2, bj). kTies: exact tie rule (equal
// distance → lower original index) for Nearest(). Distance-only searches (kTies false) use the
// SIMD running minimum in SearchImpl instead where SSE2 exists; this scalar loop otherwise.
template <bool kTies>
inline __attribute__((always_inline)) void PointGrid3::Scan(int a, int b, const double* q, int* bj, double* b2) const {
  const double qx = q[0], qy = q[1], qz = q[2];
  int j = a;
#if defined(__SSE2__)
  if constexpr (kTies) {
    const __m128d vx = _mm_set1_pd(qx), vy = _mm_set1_pd(qy), vz = _mm_set1_pd(qz);
    __m128d vb = _mm_set1_pd(*b2);
    for (; j + 2 <= b; j += 2) {
      const __m128d dx = _mm_sub_pd(_mm_loadu_pd(&x_[j]), vx);
      const __m128d dy = _mm_sub_pd(_mm_loadu_pd(&y_[j]), vy);
      const __m128d dz = _mm_sub_pd(_mm_loadu_pd(&z_[j]), vz);
      // Same operation order as the scalar loop below: (dx² + dy²) + dz².
      const __m128d d2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
      const int mask = _mm_movemask_pd(_mm_cmple_pd(d2, vb));
      if (mask) {
        alignas(16) double v[2];
        _mm_store_pd(v, d2);
        for (int l = 0; l < 2; ++l)
          if ((mask >> l & 1) && (v[l] < *b2 || (v[l] == *b2 && index_[j + l] < index_[*bj]))) *b2 = v[l], *bj = j + l;
        vb = _mm_set1_pd(*b2);
      }
    }
  }
#endif
  for (; j < b; ++j) {
    const double dx = x_[j] - qx, dy = y_[j] - qy, dz = z_[j] - qz;
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 < *b2 || (kTies && d2 == *b2 && index_[j] < index_[*bj])) *b2 = d2, *bj = j;
  }
}

template <bool kTies>
void PointGrid3::SearchImpl(const double* q, int* best, double* best_d2) const {
  const double qx = q[0], qy = q[1], qz = q[2];
  int bj = *best;
  double b2 = *best_d2;
  const int cx = CellCoord(qx, 0), cy = CellCoord(qy, 1), cz = CellCoord(qz, 2);
  if (bj < 0 || !(b2 < std::numeric_limits<double>::infinity())) {
    // Starting bound: the first point of the query's (clamped) cell, else point 0.
    const int64_t c = cx + static_cast<int64_t>(dims_[0]) * (cy + static_cast<int64_t>(dims_[1]) * cz);
    bj = start_[c] < start_[c + 1] ? start_[c] : 0;
    const double dx = x_[bj] - qx, dy = y_[bj] - qy, dz = z_[bj] - qz;
    b2 = dx * dx + dy * dy + dz * dz;
  }
  const double m = margin_, c = cell_;
#if defined(__SSE2__)
  // Distance-only searches keep the running minimum in two SIMD lanes across all the runs of
  // the query (one horizontal minimum per run for pruning, the index resolved once at the end).
  const __m128d vx = _mm_set1_pd(qx), vy = _mm_set1_pd(qy), vz = _mm_set1_pd(qz);
  const __m128d kTwo = _mm_set1_pd(2.0);
  __m128d vb = _mm_set1_pd(b2), vi = _mm_set1_pd(bj);
#endif
  auto scan = [&](int a, int e) {
#if defined(__SSE2__)
    if constexpr (!kTies) {
      __m128d vj = _mm_set_pd(a + 1, a);
      auto step = [&](__m128d px, __m128d py, __m128d pz) {
        const __m128d dx = _mm_sub_pd(px, vx), dy = _mm_sub_pd(py, vy), dz = _mm_sub_pd(pz, vz);
        const __m128d d2 = _mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)), _mm_mul_pd(dz, dz));
        const __m128d lt = _mm_cmplt_pd(d2, vb);
        vb = _mm_min_pd(d2, vb);
        vi = _mm_or_pd(_mm_and_pd(lt, vj), _mm_andnot_pd(lt, vi));
        vj = _mm_add_pd(vj, kTwo);
      };
      int k = a;
      for (; k + 2 <= e; k += 2) step(_mm_loadu_pd(&x_[k]), _mm_loadu_pd(&y_[k]), _mm_loadu_pd(&z_[k]));
      if (k < e)  // odd tail: the upper lane at +inf never wins
        step(_mm_setr_pd(x_[k], std::numeric_limits<double>::infinity()), _mm_setr_pd(y_[k], 0.0),
             _mm_setr_pd(z_[k], 0.0));
      b2 = _mm_cvtsd_f64(_mm_min_sd(vb, _mm_unpackhi_pd(vb, vb)));
      return;
    }
#endif
    Scan<kTies>(a, e, q, &bj, &b2);
  };
  // Cell runs of one grid row (ky, kz) within the current ball. The query's own row goes first,
  // its own cell before the rest, so that the bound is tight before the other rows are pruned.
  auto row = [&](int ky, int kz, double dyz2) {
    const int64_t base = static_cast<int64_t>(dims_[0]) * (ky + static_cast<int64_t>(dims_[1]) * kz);
    if (ky == cy && kz == cz) {
      scan(start_[base + cx], start_[base + cx + 1]);
      if (b2 < dyz2) return;  // (query outside the grid) nothing in this row can be closer
      const int kx1 = CellCoord(qx + std::sqrt(b2 - dyz2) + m, 0);
      if (kx1 > cx) scan(start_[base + cx + 1], start_[base + kx1 + 1]);
      if (b2 < dyz2) return;
      const int kx0 = CellCoord(qx - std::sqrt(b2 - dyz2) - m, 0);
      if (kx0 < cx) scan(start_[base + kx0], start_[base + cx]);
    } else {
      const double rx = std::sqrt(b2 - dyz2) + m;
      scan(start_[base + CellCoord(qx - rx, 0)], start_[base + CellCoord(qx + rx, 0) + 1]);
    }
  };
  // Rows of one z slab, outward from the query's row; a row whose slab distance exceeds the
  // bound ends that direction (slab distances only grow outward).
  auto plane = [&](int kz, double dz2) {
    for (int ky = cy; ky < dims_[1]; ++ky) {
      const double dy = SlabDistance(qy, origin_[1], c, m, ky), dyz2 = dz2 + dy * dy;
      if (dyz2 > b2) break;
      row(ky, kz, dyz2);
    }
    for (int ky = cy - 1; ky >= 0; --ky) {
      const double dy = SlabDistance(qy, origin_[1], c, m, ky), dyz2 = dz2 + dy * dy;
      if (dyz2 > b2) break;
      row(ky, kz, dyz2);
    }
  };
  for (int kz = cz; kz < dims_[2]; ++kz) {
    const double dz = SlabDistance(qz, origin_[2], c, m, kz);
    if (dz * dz > b2) break;
    plane(kz, dz * dz);
  }
  for (int kz = cz - 1; kz >= 0; --kz) {
    const double dz = SlabDistance(qz, origin_[2], c, m, kz);
    if (dz * dz > b2) break;
    plane(kz, dz * dz);
  }
#if defined(__SSE2__)
  if constexpr (!kTies) {
    alignas(16) double v[2], idx[2];
    _mm_store_pd(v, vb);
    _mm_store_pd(idx, vi);
    const int lane = v[1] < v[0] ? 1 : 0;
    b2 = v[lane];
    bj = static_cast<int>(idx[lane]);
  }
#endif
  *best = bj;
  *best_d2 = b2;
}

void PointGrid3::Search(const double* q, int* best, double* best_d2) const { SearchImpl<false>(q, best, best_d2); }

int PointGrid3::Nearest(const double* q, double* squared_distance) const {
  PAW4D_CHECK(size() > 0, "nearest-neighbour query on an empty point set");
  int best = -1;
  double d2 = std::numeric_limits<double>::infinity();
  SearchImpl<true>(q, &best, &d2);
  if (squared_distance) *squared_distance = d2;
  return index_[best];
}

std::vector<double> NearestSquaredDistances(const PointGrid3& queries, const PointGrid3& targets) {
  std::vector<double> out;
  NearestSquaredDistances(queries, targets, &out);
  return out;
}

void NearestSquaredDistances(const PointGrid3& queries, const PointGrid3& targets, std::vector<double>* out_vector) {
  const int n = queries.size();
  out_vector->resize(n);
  if (n == 0) return;
  double* out = out_vector->data();
  PAW4D_CHECK(targets.size() > 0, "nearest-neighbour query on an empty point set");
  const double *qx = queries.x(), *qy = queries.y(), *qz = queries.z();
  const int32_t* original = queries.original_index().data();
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 512), [&](const tbb::blocked_range<int>& range) {
    int best = -1;
    double d2 = std::numeric_limits<double>::infinity();
    for (int i = range.begin(); i != range.end(); ++i) {
      const double q[3] = {qx[i], qy[i], qz[i]};
      if (best >= 0) {  // the previous query's answer bounds this one's
        const double dx = targets.x()[best] - q[0], dy = targets.y()[best] - q[1], dz = targets.z()[best] - q[2];
        d2 = dx * dx + dy * dy + dz * dz;
      }
      targets.Search(q, &best, &d2);
      out[original[i]] = d2;
    }
  });
}

std::vector<double> NearestSquaredDistances(const MatX3d& queries, const PointGrid3& targets) {
  return NearestSquaredDistances(PointGrid3(queries), targets);
}

std::vector<double> NearestSquaredDistancesBrute(const MatX3d& queries, const MatX3d& targets) {
  std::vector<double> out(queries.rows(), std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < queries.rows(); ++i)
    for (Eigen::Index j = 0; j < targets.rows(); ++j)
      out[i] = std::min(out[i], (queries.row(i) - targets.row(j)).squaredNorm());
  return out;
}

}  // namespace paw4d::geometry
