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
  const MatX3d ld = laplacian * change;
  if (grad) grad->noalias() += (2.0 * weight) * (laplacian.transpose() * ld);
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
  for (int i = 0; i < nv; ++i)
    grad_offsets->row(i) += (VertexLinearPart(model, forward, i).transpose() * d_vertices.row(i).transpose()).transpose();
}

}  // namespace paw4d::recon
