#include "eval/chamfer.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <string_view>

#include "core/errors.h"
#include "core/random.h"
#include "geometry/kdtree.h"

namespace paw4d::eval {

using geometry::NearestSquaredDistances;
using geometry::PointGrid3;

uint64_t DeriveSeed(uint64_t seed, const std::string_view& sequence, int frame, int side) {
  uint64_t h = SplitMix64Hash(seed);
  for (unsigned char c : sequence) h = SplitMix64Hash(h ^ c);
  h = SplitMix64Hash(h ^ static_cast<uint64_t>(static_cast<uint32_t>(frame)));
  return SplitMix64Hash(h ^ static_cast<uint64_t>(side));
}

ChamferResult ChamferFromDistances(const std::vector<double>& pred_to_gt_d2, const std::vector<double>& gt_to_pred_d2,
                                   const std::vector<double>& thresholds) {
  PAW4D_CHECK(!pred_to_gt_d2.empty() && !gt_to_pred_d2.empty(), "empty sample sets");
  ChamferResult r;
  double acc = 0, comp = 0, acc2 = 0, comp2 = 0;
  for (double d2 : pred_to_gt_d2) acc += std::sqrt(d2), acc2 += d2;
  for (double d2 : gt_to_pred_d2) comp += std::sqrt(d2), comp2 += d2;
  const double np = static_cast<double>(pred_to_gt_d2.size()), ng = static_cast<double>(gt_to_pred_d2.size());
  r.accuracy = acc / np;
  r.completeness = comp / ng;
  r.chamfer = 0.5 * (r.accuracy + r.completeness);
  r.chamfer_sq = acc2 / np + comp2 / ng;
  r.thresholds = thresholds;
  for (double t : thresholds) {
    const double t2 = t * t;
    const double precision =
        std::count_if(pred_to_gt_d2.begin(), pred_to_gt_d2.end(), [&](double d2) { return d2 < t2; }) / np;
    const double recall =
        std::count_if(gt_to_pred_d2.begin(), gt_to_pred_d2.end(), [&](double d2) { return d2 < t2; }) / ng;
    r.fscore.push_back(precision + recall > 0 ? 2 * precision * recall / (precision + recall) : 0.0);
  }
  return r;
}

namespace {
// Grids and distance buffers reused across calls: rebuilding into warm buffers avoids the page
// faults of fresh allocations, which cost as much as the queries themselves at 10k samples.
// A pool (not thread_local): a TBB worker blocked in a nested parallel_for may run another
// frame's Chamfer on the same thread while the first still holds its workspace.
struct ChamferWorkspace {
  PointGrid3 pred_grid, gt_grid;
  std::vector<double> pred_to_gt, gt_to_pred;
};
class WorkspacePool {
 public:
  std::unique_ptr<ChamferWorkspace> Acquire() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.empty()) return std::make_unique<ChamferWorkspace>();
    auto w = std::move(free_.back());
    free_.pop_back();
    return w;
  }
  void Release(std::unique_ptr<ChamferWorkspace> w) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (free_.size() < 64) free_.push_back(std::move(w));
  }

 private:
  std::mutex mutex_;
  std::vector<std::unique_ptr<ChamferWorkspace>> free_;
};
WorkspacePool& Pool() {
  static WorkspacePool* pool = new WorkspacePool;  // never destroyed: usable during exit
  return *pool;
}
}  // namespace

ChamferResult ChamferFromSamples(const MatX3d& pred, const MatX3d& gt, const std::vector<double>& thresholds) {
  std::unique_ptr<ChamferWorkspace> w = Pool().Acquire();
  // Each grid serves as the target of one direction and as the coherent query order of the other.
  w->gt_grid.Build(gt);
  w->pred_grid.Build(pred);
  NearestSquaredDistances(w->pred_grid, w->gt_grid, &w->pred_to_gt);
  NearestSquaredDistances(w->gt_grid, w->pred_grid, &w->gt_to_pred);
  ChamferResult r = ChamferFromDistances(w->pred_to_gt, w->gt_to_pred, thresholds);
  Pool().Release(std::move(w));
  return r;
}

}  // namespace paw4d::eval
