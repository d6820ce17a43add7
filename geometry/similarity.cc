#include "geometry/similarity.h"

#include <Eigen/SVD>

#include "core/errors.h"

namespace paw4d::geometry {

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

}  // namespace paw4d::geometry
