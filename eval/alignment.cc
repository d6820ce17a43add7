#include "eval/alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace paw4d::eval {

using geometry::AlignMode;
using geometry::PointErrors;
using geometry::Similarity;
using geometry::Umeyama;

double ProcrustesAlignedError(const MatX3d& pred, const MatX3d& gt) {
  const Similarity t = Umeyama(pred, gt, AlignMode::kSim3);
  const auto e = PointErrors(pred, gt, t);
  double sum = 0;
  for (double v : e) sum += v;
  return 1000.0 * sum / static_cast<double>(e.size());
}

ErrorStats ComputeStats(const std::vector<double>& errors) {
  ErrorStats s;
  if (errors.empty()) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return {nan, nan, nan, nan, nan, nan, nan};
  }
  const double n = static_cast<double>(errors.size());
  double sum = 0, sse = 0;
  for (double e : errors) sum += e, sse += e * e;
  s.mean = sum / n;
  s.sse = sse;
  s.rmse = std::sqrt(sse / n);
  double var = 0;
  for (double e : errors) var += (e - s.mean) * (e - s.mean);
  s.std = std::sqrt(var / n);
  std::vector<double> sorted = errors;
  std::sort(sorted.begin(), sorted.end());
  const size_t m = sorted.size();
  s.median = m % 2 ? sorted[m / 2] : 0.5 * (sorted[m / 2 - 1] + sorted[m / 2]);
  s.min = sorted.front();
  s.max = sorted.back();
  return s;
}

TrajectoryResult TrajectoryError(const MatX3d& pred, const MatX3d& gt, AlignMode mode) {
  PAW4D_CHECK_VALUE(pred.rows() == gt.rows(), "trajectories of different lengths: {} and {}", pred.rows(), gt.rows());
  TrajectoryResult r;
  r.alignment = Umeyama(pred, gt, mode);
  r.errors = PointErrors(pred, gt, r.alignment);
  r.stats = ComputeStats(r.errors);
  return r;
}

double Jitter(const MatX3d& x, double fps) {
  if (x.rows() < 4) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  for (Eigen::Index t = 0; t + 3 < x.rows(); ++t)
    sum += (x.row(t + 3) - 3 * x.row(t + 2) + 3 * x.row(t + 1) - x.row(t)).norm();
  return sum / static_cast<double>(x.rows() - 3) * fps * fps * fps;
}

}  // namespace paw4d::eval
