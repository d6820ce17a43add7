#include "geometry/icp.h"

#include <cmath>
#include <limits>

#include "core/option_checks.h"
#include "geometry/kdtree.h"

namespace paw4d::geometry {

std::vector<Mat3d> CubeRotations() {
  std::vector<Mat3d> out;
  const int perms[6][3] = {{0, 1, 2}, {1, 2, 0}, {2, 0, 1}, {0, 2, 1}, {2, 1, 0}, {1, 0, 2}};
  for (const auto& p : perms)
    for (int signs = 0; signs < 8; ++signs) {
      Mat3d r = Mat3d::Zero();
      for (int row = 0; row < 3; ++row) r(row, p[row]) = (signs >> row) & 1 ? -1.0 : 1.0;
      if (r.determinant() > 0) out.push_back(r);
    }
  return out;  // identity is first: perm {0,1,2}, signs 0
}

namespace {

struct Problem {
  const MatX3d& pred;
  const MatX3d& gt;
  const KdTree3& pred_tree;  // over the first n_pred rows of pred
  const KdTree3& gt_tree;    // over the first n_gt rows of gt
  int n_pred, n_gt;
  bool with_scale;
};

// One symmetric ICP step; returns the new transform and the symmetric mean distance before it.
Similarity Step(const Problem& p, const Similarity& t, double* mean_distance) {
  const int n = p.n_pred + p.n_gt;
  MatX3d src(n, 3), dst(n, 3);
  double sum_pred = 0, sum_gt = 0;
  for (int i = 0; i < p.n_pred; ++i) {
    const Vec3d x = t.Apply(Vec3d(p.pred.row(i).transpose()));
    double d2;
    const int j = p.gt_tree.Nearest(x.data(), &d2);
    sum_pred += std::sqrt(d2);
    src.row(i) = p.pred.row(i);
    dst.row(i) = p.gt.row(j);
  }
  const Mat3d inverse_rotation = t.rotation.transpose();
  for (int i = 0; i < p.n_gt; ++i) {
    const Vec3d y = p.gt.row(i).transpose();
    const Vec3d y_in_pred = inverse_rotation * (y - t.translation) / t.scale;
    double d2;
    const int j = p.pred_tree.Nearest(y_in_pred.data(), &d2);
    sum_gt += std::sqrt(d2) * t.scale;  // distance measured in the GT frame
    src.row(p.n_pred + i) = p.pred.row(j);
    dst.row(p.n_pred + i) = y.transpose();
  }
  *mean_distance = 0.5 * (sum_pred / p.n_pred + sum_gt / p.n_gt);
  return Umeyama(src, dst, p.with_scale ? AlignMode::kSim3 : AlignMode::kSe3);
}

double Run(const Problem& p, Similarity* t, int iterations) {
  double last = std::numeric_limits<double>::infinity();
  for (int it = 0; it < iterations; ++it) {
    double d;
    const Similarity next = Step(p, *t, &d);
    if (d > last) break;  // ICP should not increase the error; keep the better transform
    *t = next;
    if (last - d <= 1e-9 * std::max(1.0, d)) {
      last = d;
      break;
    }
    last = d;
  }
  // Score of the final transform.
  double d;
  Step(p, *t, &d);
  return d;
}

}  // namespace

IcpResult AlignSimilarityIcp(const MatX3d& pred, const MatX3d& gt, const IcpOptions& options) {
  options.Check();
  const int nc_pred = std::min<int>(options.coarse_points, static_cast<int>(pred.rows()));
  const int nc_gt = std::min<int>(options.coarse_points, static_cast<int>(gt.rows()));
  const KdTree3 pred_coarse_tree(pred.topRows(nc_pred)), gt_coarse_tree(gt.topRows(nc_gt));
  const KdTree3 pred_tree(pred), gt_tree(gt);
  const Vec3d mu_p = pred.colwise().mean().transpose(), mu_g = gt.colwise().mean().transpose();
  const double rp = std::sqrt((pred.rowwise() - mu_p.transpose()).rowwise().squaredNorm().mean());
  const double rg = std::sqrt((gt.rowwise() - mu_g.transpose()).rowwise().squaredNorm().mean());
  const double s0 = options.with_scale && rp > 0 ? rg / rp : 1.0;

  const Problem coarse{pred, gt, pred_coarse_tree, gt_coarse_tree, nc_pred, nc_gt, options.with_scale};
  IcpResult best;
  best.residual = std::numeric_limits<double>::infinity();
  Similarity best_t;
  const auto rotations = CubeRotations();
  for (size_t k = 0; k < rotations.size(); ++k) {
    Similarity t;
    t.scale = s0;
    t.rotation = rotations[k];
    t.translation = mu_g - s0 * rotations[k] * mu_p;
    const double d = Run(coarse, &t, options.coarse_iterations);
    if (d < best.residual) {
      best.residual = d;
      best.best_start = static_cast<int>(k);
      best_t = t;
    }
  }
  const Problem fine{pred, gt, pred_tree, gt_tree, static_cast<int>(pred.rows()), static_cast<int>(gt.rows()),
                     options.with_scale};
  best.residual = Run(fine, &best_t, options.fine_iterations);
  best.transform = best_t;
  return best;
}

void IcpOptions::Check() const {
  // Umeyama needs 3 points per start; 0 iterations keep the start (coarse) or the coarse result (fine).
  RequireAtLeast("IcpOptions.coarse_points", coarse_points, 3);
  RequireAtLeast("IcpOptions.coarse_iterations", coarse_iterations, 0);
  RequireAtLeast("IcpOptions.fine_iterations", fine_iterations, 0);
}

}  // namespace paw4d::geometry
