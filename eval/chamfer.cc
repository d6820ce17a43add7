#include "eval/chamfer.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <random>
#include <string_view>

#include "core/errors.h"
#include "eval/kdtree.h"

namespace paw4d::eval {

namespace {
uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

uint64_t DeriveSeed(uint64_t seed, const std::string_view& sequence, int frame, int side) {
  uint64_t h = SplitMix64(seed);
  for (unsigned char c : sequence) h = SplitMix64(h ^ c);
  h = SplitMix64(h ^ static_cast<uint64_t>(static_cast<uint32_t>(frame)));
  return SplitMix64(h ^ static_cast<uint64_t>(side));
}

MatX3d SampleSurface(const MatX3d& vertices, const MatX3i& faces, int count, uint64_t seed) {
  PAW4D_CHECK_VALUE(count > 0, "sample count must be positive, got {}", count);
  const Eigen::Index nf = faces.rows();
  std::vector<double> cdf(nf);
  double total = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cdf[f] = total;
  }
  if (!(total > 0) || !std::isfinite(total))
    throw ValueError("", fmt::format("cannot sample a surface of area {} ({} faces)", total, nf),
                     "the mesh is empty, degenerate or has non-finite vertices");
  // Face lookup = std::upper_bound(cdf, r) (the first face with cdf > r), found by a guide
  // table: guide[b] = upper_bound of bucket b's lower edge b·total/B. Starting one bucket early
  // keeps the start at or before the answer whatever the rounding, then a short forward scan.
  const Eigen::Index buckets = std::max<Eigen::Index>(1, nf);
  std::vector<int32_t> guide(buckets);
  {
    Eigen::Index f = 0;
    for (Eigen::Index b = 0; b < buckets; ++b) {
      const double edge = static_cast<double>(b) * total / static_cast<double>(buckets);
      while (f < nf && cdf[f] <= edge) ++f;
      guide[b] = static_cast<int32_t>(f);
    }
  }
  const double bucket_scale = static_cast<double>(buckets) / total;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  MatX3d out(count, 3);
  for (int i = 0; i < count; ++i) {
    const double r = uniform(rng) * total;
    const Eigen::Index bucket = std::clamp<Eigen::Index>(static_cast<Eigen::Index>(r * bucket_scale) - 1, 0, buckets - 1);
    Eigen::Index f = guide[bucket];
    while (f < nf && cdf[f] <= r) ++f;
    if (f >= nf) f = nf - 1;
    double r1 = std::sqrt(uniform(rng)), r2 = uniform(rng);
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    out.row(i) = (1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c;
  }
  return out;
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
