#include "reconstruct/instance_offsets.h"

#include <algorithm>
#include <vector>

#include "core/errors.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {

SparseRowMatrix UniformLaplacian(int num_vertices, const MatX3i& faces) {
  std::vector<std::vector<int>> ring(num_vertices);
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = faces(f, c), b = faces(f, (c + 1) % 3);
      if (a < 0 || a >= num_vertices || b < 0 || b >= num_vertices)
        throw ValueError("", fmt::format("face {} has a vertex outside [0, {})", f, num_vertices), "check the model's faces");
      ring[a].push_back(b);
      ring[b].push_back(a);
    }
  std::vector<Eigen::Triplet<double>> entries;
  for (int i = 0; i < num_vertices; ++i) {
    std::vector<int>& n = ring[i];
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
    entries.emplace_back(i, i, 1.0);
    for (int j : n) entries.emplace_back(i, j, -1.0 / static_cast<double>(n.size()));
  }
  SparseRowMatrix laplacian(num_vertices, num_vertices);
  laplacian.setFromTriplets(entries.begin(), entries.end());
  return laplacian;
}

double OffsetsLaplacianLoss(const SparseRowMatrix& laplacian, const MatX3d& change, double weight, MatX3d* grad) {
  PAW4D_CHECK(laplacian.cols() == change.rows() && (!grad || grad->rows() == laplacian.cols()),
              "offsets Laplacian: {} columns, {} change rows, {} gradient rows", laplacian.cols(), change.rows(),
              grad ? grad->rows() : 0);
  // No change (the offsets before their first step): L·D = 0, the value is 0, the gradient term 0.
  if ((change.array() == 0.0).all()) return 0.0;
  // The operations of Eigen's `laplacian * change` and `grad += (2w) · (laplacianᵀ · ld)` for a
  // row-major sparse matrix and row-major V×3 matrices, in its order (the same values, bit for
  // bit), with the three columns in one pass: (L·D)_i = Σ_k L_ik D_k over row i's entries from
  // 0; the gradient scatters (2w·L_ji)·(L·D)_j to row i, rows j in order.
  const int n = static_cast<int>(laplacian.rows());
  MatX3d ld(n, 3);
  for (int i = 0; i < n; ++i) {
    double x = 0, y = 0, z = 0;
    for (SparseRowMatrix::InnerIterator it(laplacian, i); it; ++it) {
      const double l = it.value();
      const Eigen::Index k = it.index();
      x += l * change(k, 0);
      y += l * change(k, 1);
      z += l * change(k, 2);
    }
    ld(i, 0) = x, ld(i, 1) = y, ld(i, 2) = z;
  }
  if (grad) {
    const double alpha = 2.0 * weight;
    for (int j = 0; j < n; ++j) {
      const double x = ld(j, 0), y = ld(j, 1), z = ld(j, 2);
      for (SparseRowMatrix::InnerIterator it(laplacian, j); it; ++it) {
        const double l = alpha * it.value();
        const Eigen::Index i = it.index();
        (*grad)(i, 0) += l * x;
        (*grad)(i, 1) += l * y;
        (*grad)(i, 2) += l * z;
      }
    }
  }
  return ld.squaredNorm();
}

double OffsetsMagnitudeLoss(const MatX3d& change, double weight, MatX3d* grad) {
  if (grad) *grad += (2.0 * weight) * change;
  return change.squaredNorm();
}

void AccumulateOffsetsGradient(const model::ArticulatedModel& model, const model::ModelOutput& forward,
                               const MatX3d& d_vertices, MatX3d* grad_offsets) {
  const int nv = model.num_vertices();
  PAW4D_CHECK(d_vertices.rows() == nv && grad_offsets->rows() == nv, "offsets gradient: {} / {} rows for {} vertices",
              d_vertices.rows(), grad_offsets->rows(), nv);
  for (int i = 0; i < nv; ++i) {
    if (d_vertices(i, 0) == 0 && d_vertices(i, 1) == 0 && d_vertices(i, 2) == 0) continue;  // adds zeros
    grad_offsets->row(i) += (VertexLinearPart(model, forward, i).transpose() * d_vertices.row(i).transpose()).transpose();
  }
}

}  // namespace paw4d::recon
