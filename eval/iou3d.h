#pragma once
// Volumetric IoU on a shared voxel grid (docs/metrics.md, "IoU3D").
//
// Both meshes are voxelised on one lattice: voxel (i, j, k) has its centre at
// ((i + ½) h, (j + ½) h, (k + ½) h) in the (aligned) world frame, h = voxel size in metres.
// A voxel is occupied when the generalised winding number of the mesh at its centre is ≥ ½
// (FastWindingNumber::Classify), which is right for closed meshes and robust for open or
// self-intersecting ones. Occupancy is stored in OpenVDB BoolGrids, combined with
// topologyIntersection / topologyUnion and counted with activeVoxelCount().
//
// Speed: w is evaluated at every voxel whose centre is within √3/2·h of a triangle, and at
// the boundary voxels of each 6-connected component of the remaining voxels; a component
// whose boundary voxels all agree takes their class as a whole (w is harmonic there: maximum
// principle), any other component is evaluated voxel by voxel. Outside its bounding box a
// mesh's w is < ½ (the surface lies in a half-space without the point).
#include <cstdint>

#include "core/types.h"

namespace paw4d::eval {

struct VoxelStats {
  int64_t occupied = 0;          // voxels with w ≥ ½
  int64_t evaluated = 0;         // voxel centres where w was evaluated
  int64_t ambiguous = 0;         // evaluated voxels with 0.25 < w < 0.75 (open / bad meshes)
};

struct IoU3dResult {
  double iou = 0;                // |P ∩ G| / |P ∪ G| in voxels (1 if both are empty)
  int64_t intersection = 0, union_count = 0;
  double voxel_size = 0;         // metres
  VoxelStats pred, gt;
};

// `pred_*` and `gt_*` in the same frame (metres). voxel_size > 0.
IoU3dResult VoxelIoU3d(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                       const MatX3i& gt_faces, double voxel_size);

// Reference implementation for tests: brute-force winding number at every voxel centre of
// the union bounding box, IoU counted directly (no OpenVDB, no adaptivity).
IoU3dResult VoxelIoU3dBrute(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                            const MatX3i& gt_faces, double voxel_size);

// Length of the diagonal of the axis-aligned bounding box of `vertices` (metres).
double BoundingBoxDiagonal(const MatX3d& vertices);

}  // namespace paw4d::eval
