#pragma once
// Volumetric IoU on a shared voxel grid (docs/metrics.md, "IoU3D").
//
// Both meshes are voxelised on one lattice: voxel (i, j, k) has its centre at
// ((i + ½) h, (j + ½) h, (k + ½) h) in the (aligned) world frame, h = voxel size in metres.
// A voxel is occupied when the winding number w of the mesh at its centre has |w| ≥ ½
// (outward- and inward-oriented meshes alike). Two ways to get w, chosen per mesh:
//
//  * Ray crossings (exact), for meshes whose oriented edges cancel (IsClosedOriented): w is an
//    integer there, the signed number of surface crossings of a ray. One ray per voxel row
//    (along +x through the row's centres): each triangle is projected onto the (y, z) plane
//    and the row centres inside it are found with exact fixed-point edge functions and a
//    symbolic-perturbation tie rule (a row through a shared edge or vertex is counted by
//    exactly one triangle of each side); the crossings of a row are swept once. O(F + rows +
//    crossings + voxels).
//  * Generalised winding number (FastWindingNumber::Classify), for open, non-manifold or
//    inconsistently oriented meshes: w is evaluated at every voxel whose centre is within
//    √3/2·h of a triangle, and at the boundary voxels of each 6-connected component of the
//    remaining voxels; a component whose boundary voxels all agree (all w ≥ ½, all w ≤ −½ or
//    all |w| < ½) takes their class as a whole (w is harmonic there: maximum principle), any
//    other component is evaluated voxel by voxel. Outside its bounding box a mesh counts as
//    empty.
//
// Each mesh's occupancy is kept as runs of occupied voxels per row of its padded bounding box
// on the shared lattice; |P ∩ G| merges the runs of the rows both boxes share,
// |P ∪ G| = |P| + |G| − |P ∩ G|.
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/types.h"

namespace paw4d::eval {

enum class VoxelMethod {
  kEmpty,          // no faces: nothing occupied
  kRayCrossing,    // closed oriented mesh: exact signed ray-crossing count per voxel row
  kWindingNumber,  // anything else: fast generalised winding number
};
// "empty", "ray_crossing", "winding_number".
std::string_view VoxelMethodName(VoxelMethod method);

// Which inside test VoxelIoU3d may use. kAuto: ray crossings for closed oriented meshes, the
// winding number otherwise. kWindingNumber: always the winding number (tests, benchmarks).
enum class IoU3dPath { kAuto, kWindingNumber };

struct VoxelStats {
  VoxelMethod method = VoxelMethod::kEmpty;
  int64_t occupied = 0;          // voxels with |w| ≥ ½
  int64_t evaluated = 0;         // voxel centres where the winding number was evaluated (winding path)
  int64_t ambiguous = 0;         // evaluated voxels with ¼ < |w| < ¾ (open / bad meshes)
  int64_t crossings = 0;         // ray–triangle crossings (ray path)
};

struct IoU3dResult {
  double iou = 0;                // |P ∩ G| / |P ∪ G| in voxels (1 if both are empty)
  int64_t intersection = 0, union_count = 0;
  double voxel_size = 0;         // metres
  VoxelStats pred, gt;
};

// `pred_*` and `gt_*` in the same frame (metres). voxel_size > 0. Face indices must be valid.
// Throws ValueError when a mesh's bounding box has more than 2^26 voxel rows (y × z), or, for a
// mesh that needs the winding path, more than 2^30 voxels.
IoU3dResult VoxelIoU3d(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                       const MatX3i& gt_faces, double voxel_size, IoU3dPath path = IoU3dPath::kAuto);

// Occupied voxels (i, j, k) of one mesh on the lattice of VoxelIoU3d, sorted by (k, j, i); the
// same voxelisation VoxelIoU3d uses. `stats` may be null.
std::vector<Eigen::Vector3i> OccupiedVoxels(const MatX3d& vertices, const MatX3i& faces, double voxel_size,
                                            IoU3dPath path = IoU3dPath::kAuto, VoxelStats* stats = nullptr);

// Reference implementation for tests: brute-force winding number at every voxel centre of
// the union bounding box (occupied when |w| ≥ ½), IoU counted directly (no OpenVDB, no
// adaptivity, no ray casting).
IoU3dResult VoxelIoU3dBrute(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                            const MatX3i& gt_faces, double voxel_size);

// True when the faces form a closed oriented surface (a 2-cycle): after merging vertices with
// identical coordinates and ignoring faces with a repeated corner, every undirected edge is
// used as often in one direction as in the other. This holds for a consistently oriented
// closed manifold (each edge in two faces with opposite orientation), also when it
// self-intersects or has several (nested, overlapping) components, and for non-manifold edges
// whose faces pair up. Then the winding number is an integer off the surface. O(F log F).
bool IsClosedOriented(const MatX3d& vertices, const MatX3i& faces);

// Length of the diagonal of the axis-aligned bounding box of `vertices` (metres).
double BoundingBoxDiagonal(const MatX3d& vertices);

}  // namespace paw4d::eval
