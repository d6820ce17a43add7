#pragma once
// `paw4d-eval --voxels-out DIR`: the IoU3D occupancy of every scored frame as OpenVDB files,
// for looking at what IoU3D counted (Blender opens them as Volume objects: docs/evaluation.md).
//
// Per sequence and frame t, three files DIR/<sequence>/{gt,pred,intersection}_<t:06d>.vdb, each
// holding one float grid "density" (fog volume: 1 in occupied voxels, background 0) on the
// IoU3D lattice of that frame: voxel (i, j, k) is centred at ((i + ½) h, (j + ½) h, (k + ½) h)
// in the GT world frame (metres), h = the frame's voxel size; "pred" is the prediction after
// the evaluator's 3D alignment. The occupancy is eval::OccupiedVoxels, the voxelisation
// VoxelIoU3d counts, so |intersection| and |gt| + |pred| − |intersection| are IoU3D's
// numerator and denominator. File metadata: paw4d_sequence, paw4d_frame, paw4d_voxel_size_m,
// paw4d_role (gt | pred | intersection). OpenVDB stamps every file with a random UUID, so the
// bytes differ between runs while the grids do not.
#include <cstdint>
#include <string>

#include "core/fs.h"
#include "core/types.h"

namespace paw4d::eval {

struct VoxelFramePaths {
  fs::path gt, pred, intersection;
};
VoxelFramePaths VoxelFrameFiles(const fs::path& dir, const std::string& sequence, int frame);

struct VoxelFrameCounts {
  int64_t gt = 0, pred = 0, intersection = 0;  // occupied voxels written to each file
};

// Voxelises both meshes (same frame, metres) and writes the three files atomically.
// Throws ValueError for a bad voxel size or mesh, IoError when a file cannot be written.
VoxelFrameCounts WriteFrameVoxels(const fs::path& dir, const std::string& sequence, int frame,
                                  const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                                  const MatX3i& gt_faces, double voxel_size);

}  // namespace paw4d::eval
