#include "eval/alignment.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/SVD>

#include "core/errors.h"

namespace paw4d::eval {

MatX3d Similarity::Apply(const MatX3d& x) const {
  MatX3d out(x.rows(), 3);
  for (Eigen::Index i = 0; i < x.rows(); ++i) out.row(i) = Apply(Vec3d(x.row(i).transpose())).transpose();
  return out;
}

AlignMode ParseAlignMode(const std::string& text) {
  if (text == "none") return AlignMode::kNone;
  if (text == "se3") return AlignMode::kSe3;
  if (text == "sim3") return AlignMode::kSim3;
  throw UsageError("", fmt::format("unknown alignment '{}'", text), "use none, se3 or sim3");
}

const char* AlignModeName(AlignMode mode) {
  switch (mode) {
    case AlignMode::kNone: return "none";
    case AlignMode::kSe3: return "se3";
    case AlignMode::kSim3: return "sim3";
  }
  return "?";
}

Similarity Umeyama(const MatX3d& src, const MatX3d& dst, AlignMode mode) {
  Similarity t;
  if (mode == AlignMode::kNone) return t;
  PAW4D_CHECK_VALUE(src.rows() == dst.rows(), "Umeyama needs corresponding points, got {} and {}", src.rows(),
                    dst.rows());
  if (src.rows() < 3)
    throw ValueError("", fmt::format("alignment needs at least 3 corresponding points, got {}", src.rows()),
                     "use --traj-align none for such short sequences");
  const double n = static_cast<double>(src.rows());
  const Vec3d mu_x = src.colwise().mean().transpose(), mu_y = dst.colwise().mean().transpose();
  double sigma_x = 0;
  Mat3d cov = Mat3d::Zero();
  for (Eigen::Index i = 0; i < src.rows(); ++i) {
    const Vec3d dx = src.row(i).transpose() - mu_x, dy = dst.row(i).transpose() - mu_y;
    sigma_x += dx.squaredNorm();
    cov += dy * dx.transpose();
  }
  sigma_x /= n;
  cov /= n;
  Eigen::JacobiSVD<Mat3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3d s = Mat3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) s(2, 2) = -1;
  t.rotation = svd.matrixU() * s * svd.matrixV().transpose();
  if (mode == AlignMode::kSim3) {
    if (!(sigma_x > 0))
      throw ValueError("", "similarity alignment of a degenerate point set (all points equal)",
                       "the prediction does not move or has a single point; use se3 or none");
    t.scale = (svd.singularValues().asDiagonal() * s).trace() / sigma_x;
  }
  t.translation = mu_y - t.scale * t.rotation * mu_x;
  return t;
}

std::vector<double> PointErrors(const MatX3d& src, const MatX3d& dst, const Similarity& transform) {
  std::vector<double> e(src.rows());
  for (Eigen::Index i = 0; i < src.rows(); ++i)
    e[i] = (transform.Apply(Vec3d(src.row(i).transpose())) - dst.row(i).transpose()).norm();
  return e;
}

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
