#pragma once
// A compact static kd-tree over 3-D points for exact nearest-neighbour queries (Chamfer,
// F-score, ICP). Built once by median splits along the widest axis; leaves hold up to
// kLeafSize points. Queries are exact (not approximate) and thread-safe (const).
#include <cstdint>
#include <vector>

#include "core/types.h"

namespace paw4d::eval {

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
// Same by brute force (for tests and benchmarks).
std::vector<double> NearestSquaredDistancesBrute(const MatX3d& queries, const MatX3d& targets);

}  // namespace paw4d::eval
