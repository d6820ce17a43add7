#pragma once
// Shared rest-frame per-vertex instance offsets fitted in the motion stage (`fit_offsets`,
// docs/reconstruction.md "Fitted instance offsets"): the SMALify/BARC-style vertex deformation
// that lets the silhouettes of all frames widen a tail or an ear that no shape coefficient makes.
// The offsets δ (V×3, model units, rest frame) are model::ModelParams::offsets, added to v_posed
// after the joint regression, so they move no joint; the posed offset of vertex i is A_i·δ_i with
// A_i = s·Σ_k w_ik·Rg_k (VertexLinearPart). Their regularisers, on the fitted change
// D = δ − δ_input (δ_input: the input shape's offsets, or zero):
//   offsets_lap: Σ_i ‖(L D)_i‖²,  L = I − N⁻¹Adj, the uniform (umbrella) Laplacian of the mesh
//                 (each row: the vertex minus the mean of its one-ring), model units²;
//   offsets_l2:  Σ_i ‖D_i‖², model units².
// Both are 0 with zero gradient at D = 0.
#include <Eigen/SparseCore>

#include "core/types.h"
#include "model/model.h"

namespace paw4d::recon {

using SparseRowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

// The uniform Laplacian L (V×V) of a triangle mesh: L_ii = 1, L_ij = −1/|N(i)| for the one-ring
// neighbours j of i (vertices sharing an edge); a vertex on no face has the row e_iᵀ.
// ValueError when a face index is outside [0, num_vertices).
SparseRowMatrix UniformLaplacian(int num_vertices, const MatX3i& faces);

// offsets_lap = Σ_i ‖(L·D)_i‖²; when `grad` is given adds weight·2·Lᵀ(L·D) to it (V×3).
double OffsetsLaplacianLoss(const SparseRowMatrix& laplacian, const MatX3d& change, double weight, MatX3d* grad);
// offsets_l2 = Σ_i ‖D_i‖²; when `grad` is given adds weight·2·D to it.
double OffsetsMagnitudeLoss(const MatX3d& change, double weight, MatX3d* grad);

// Adds dL/dδ = A_iᵀ·dL/dvertex_i (world-frame vertex gradient of `forward`, the output of
// model::Forward with these offsets) to `grad_offsets` (V×3): the exact chain through the LBS
// map, which is affine in δ_i with linear part A_i.
void AccumulateOffsetsGradient(const model::ArticulatedModel& model, const model::ModelOutput& forward,
                               const MatX3d& d_vertices, MatX3d* grad_offsets);

}  // namespace paw4d::recon
