#pragma once
// A compact static kd-tree over 3-D points for exact nearest-neighbour queries (Chamfer,
// F-score, ICP). Built once by median splits along the widest axis; leaves hold up to
// kLeafSize points. Queries are exact (not approximate) and thread-safe (const).
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace paw4d::geometry {

class KdTree3 {
 public:
  static constexpr int kLeafSize = 12;

  KdTree3() = default;
  // `points` #N×3 (any frame, metres); the tree keeps its own float64 copy.
  explicit KdTree3(const MatX3d& points);

  int size() const { return static_cast<int>(points_.size() / 3); }
  // Index of the nearest point to `q` and its squared Euclidean distance. Ties go to the
  // lower index. Requires size() > 0.
  int Nearest(const double* q, double* squared_distance) const;

 private:
  struct Node {
    double lo[3], hi[3];  // bounding box of the node's points
    int32_t begin, end;   // range in order_
    int32_t left = -1, right = -1;
  };
  int Build(int begin, int end);
  void Search(int node, const double* q, int* best, double* best_d2) const;

  std::vector<double> points_;  // reordered xyz, leaf-contiguous
  std::vector<int32_t> order_;  // original index of each reordered point
  std::vector<Node> nodes_;
};

// For every row of `queries`, the squared distance to the nearest row of `targets` (kd-tree,
// TBB-parallel; output identical for any thread count).
std::vector<double> NearestSquaredDistances(const MatX3d& queries, const KdTree3& targets);

// A uniform grid over 3-D points for exact nearest-neighbour queries on surface samples
// (Chamfer / F-score): cells of side ~ cbrt(bbox volume / (N / 8)) (capped at 4N cells), points
// reordered by cell (x fastest) into float64 structure-of-arrays so that every grid row's cell
// run is one contiguous range. A query enumerates only the cell runs that intersect its current
// ball (the radius shrinks while scanning) and starts from an upper bound (the previous query's
// answer, in NearestSquaredDistances), so coherent queries touch a few dozen points. Exact:
// returns the same squared distance as brute force (same formula, conservative cell bounds).
class PointGrid3 {
 public:
  PointGrid3() = default;
  // `points` #N×3 (any frame, metres; finite). The grid keeps its own reordered copy.
  explicit PointGrid3(const MatX3d& points);
  // Rebuilds over new points, reusing this grid's buffers (no allocation once warmed up).
  void Build(const MatX3d& points);

  int size() const { return static_cast<int>(index_.size()); }
  // Index (row of the constructor's `points`) of the nearest point to `q` and its squared
  // Euclidean distance. Ties go to the lower index. Requires size() > 0.
  int Nearest(const double* q, double* squared_distance) const;

  // Points in cell order (reordered; coherent traversal order) and their original rows.
  const double* x() const { return x_.data(); }
  const double* y() const { return y_.data(); }
  const double* z() const { return z_.data(); }
  const std::vector<int32_t>& original_index() const { return index_; }

  // Nearest point search from the upper bound `*best_d2` attained by reordered point `*best`
  // (or +inf / -1): on return the exact minimum squared distance and a reordered index that
  // attains it (any one of tied points; Nearest() applies the tie rule).
  void Search(const double* q, int* best, double* best_d2) const;

 private:
  // Cell coordinate of `v` along `axis`, clamped to the grid (monotone in v; NaN → 0).
  int CellCoord(double v, int axis) const {
    const double c = (v - origin_[axis]) * inv_cell_;
    if (!(c > 0)) return 0;
    return c >= dims_[axis] - 1 ? dims_[axis] - 1 : static_cast<int>(c);  // truncation = floor here
  }

  template <bool kTies>
  void SearchImpl(const double* q, int* best, double* best_d2) const;
  template <bool kTies>
  void Scan(int a, int b, const double* q, int* bj, double* b2) const;

  double origin_[3] = {0, 0, 0};
  double cell_ = 1, inv_cell_ = 1, margin_ = 0;
  int dims_[3] = {1, 1, 1};
  std::vector<int32_t> start_;  // cell c's points: [start_[c], start_[c + 1])
  std::vector<double> x_, y_, z_;
  std::vector<int32_t> index_;  // original row of each reordered point
  std::vector<int32_t> cell_of_;  // build scratch
};

// For every row of `queries` (or every point of a query grid), the squared distance to the
// nearest target point, exact. Queries are visited in grid-cell order and each starts from the
// previous query's answer as an upper bound; TBB-parallel over blocks of that order (output
// identical for any thread count). Output indexed by the original query rows.
std::vector<double> NearestSquaredDistances(const MatX3d& queries, const PointGrid3& targets);
std::vector<double> NearestSquaredDistances(const PointGrid3& queries, const PointGrid3& targets);
// Same into `out` (resized; its capacity is reused).
void NearestSquaredDistances(const PointGrid3& queries, const PointGrid3& targets, std::vector<double>* out);

// Same by brute force (for tests and benchmarks).
std::vector<double> NearestSquaredDistancesBrute(const MatX3d& queries, const MatX3d& targets);

}  // namespace paw4d::geometry
