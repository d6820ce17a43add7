#include "eval/iou3d.h"

#include <cmath>
#include <mutex>
#include <vector>

#include <openvdb/openvdb.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "eval/winding.h"

namespace paw4d::eval {

namespace {

constexpr int kBlock = 8;  // == openvdb::BoolTree::LeafNodeType::DIM

struct Lattice {
  double h;
  Vec3d Center(int i, int j, int k) const { return Vec3d((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h); }
  // Index range of voxel centres inside [lo - pad, hi + pad].
  void Range(const Vec3d& lo, const Vec3d& hi, Eigen::Vector3i* first, Eigen::Vector3i* last) const {
    for (int a = 0; a < 3; ++a) {
      (*first)[a] = static_cast<int>(std::floor(lo[a] / h - 0.5)) - 1;
      (*last)[a] = static_cast<int>(std::ceil(hi[a] / h - 0.5)) + 1;
    }
  }
};

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

struct BlockResult {
  enum Kind { kEmpty, kFull, kVoxels } kind = kEmpty;
  std::vector<openvdb::Coord> voxels;  // kVoxels: occupied voxels
  int64_t evaluated = 0, ambiguous = 0;
};

void EnsureOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

openvdb::BoolGrid::Ptr Voxelise(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice,
                                VoxelStats* stats) {
  auto grid = openvdb::BoolGrid::create(false);
  if (faces.rows() == 0) return grid;
  const FastWindingNumber winding(vertices, faces);
  Eigen::Vector3i first, last;
  lattice.Range(winding.bbox_min(), winding.bbox_max(), &first, &last);
  Eigen::Vector3i b0, b1, nb;
  for (int a = 0; a < 3; ++a) {
    b0[a] = FloorDiv(first[a], kBlock);
    b1[a] = FloorDiv(last[a], kBlock);
    nb[a] = b1[a] - b0[a] + 1;
  }
  const int64_t num_blocks = static_cast<int64_t>(nb[0]) * nb[1] * nb[2];
  std::vector<BlockResult> blocks(num_blocks);
  const double h = lattice.h;
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, num_blocks, 4), [&](const tbb::blocked_range<int64_t>& range) {
    for (int64_t id = range.begin(); id != range.end(); ++id) {
      const int bx = b0[0] + static_cast<int>(id % nb[0]);
      const int by = b0[1] + static_cast<int>((id / nb[0]) % nb[1]);
      const int bz = b0[2] + static_cast<int>(id / (static_cast<int64_t>(nb[0]) * nb[1]));
      const int x0 = bx * kBlock, y0 = by * kBlock, z0 = bz * kBlock;
      BlockResult& out = blocks[id];
      const Vec3d lo = lattice.Center(x0, y0, z0) - Vec3d::Constant(0.5 * h);
      const Vec3d hi = lattice.Center(x0 + kBlock - 1, y0 + kBlock - 1, z0 + kBlock - 1) + Vec3d::Constant(0.5 * h);
      // Outside the mesh's bounding box the winding number is < ½ (the surface lies in a
      // half-space that does not contain the point).
      if ((hi.array() < winding.bbox_min().array()).any() || (lo.array() > winding.bbox_max().array()).any()) continue;
      if (!winding.AnyTriangleBoxOverlaps(lo, hi)) {
        const int c = kBlock - 1;
        const int probes[9][3] = {{0, 0, 0}, {c, 0, 0}, {0, c, 0}, {c, c, 0}, {0, 0, c},
                                  {c, 0, c}, {0, c, c}, {c, c, c}, {kBlock / 2, kBlock / 2, kBlock / 2}};
        int inside = 0, outside = 0;
        for (const auto& p : probes) {
          const double w = winding.Coarse(lattice.Center(x0 + p[0], y0 + p[1], z0 + p[2]));
          if (w > 0.75) ++inside;
          else if (w < 0.25) ++outside;
        }
        out.evaluated += 9;
        if (inside == 9) {
          out.kind = BlockResult::kFull;
          continue;
        }
        if (outside == 9) continue;
      }
      out.kind = BlockResult::kVoxels;
      for (int k = 0; k < kBlock; ++k)
        for (int j = 0; j < kBlock; ++j)
          for (int i = 0; i < kBlock; ++i) {
            double w;
            const bool inside = winding.Classify(lattice.Center(x0 + i, y0 + j, z0 + k), &w);
            ++out.evaluated;
            if (w > 0.25 && w < 0.75) ++out.ambiguous;
            if (inside) out.voxels.emplace_back(x0 + i, y0 + j, z0 + k);
          }
    }
  });
  // Serial insertion in block order: the grid (and every count) is independent of threading.
  auto accessor = grid->getAccessor();
  for (int64_t id = 0; id < num_blocks; ++id) {
    const BlockResult& block = blocks[id];
    stats->evaluated += block.evaluated;
    stats->ambiguous += block.ambiguous;
    if (block.kind == BlockResult::kFull) {
      const int bx = b0[0] + static_cast<int>(id % nb[0]);
      const int by = b0[1] + static_cast<int>((id / nb[0]) % nb[1]);
      const int bz = b0[2] + static_cast<int>(id / (static_cast<int64_t>(nb[0]) * nb[1]));
      accessor.addTile(1, openvdb::Coord(bx * kBlock, by * kBlock, bz * kBlock), true, true);
    } else if (block.kind == BlockResult::kVoxels) {
      for (const auto& c : block.voxels) accessor.setValueOn(c, true);
    }
  }
  stats->occupied = static_cast<int64_t>(grid->activeVoxelCount());
  return grid;
}

}  // namespace

double BoundingBoxDiagonal(const MatX3d& vertices) {
  if (vertices.rows() == 0) return 0;
  return (vertices.colwise().maxCoeff() - vertices.colwise().minCoeff()).norm();
}

IoU3dResult VoxelIoU3d(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                       const MatX3i& gt_faces, double voxel_size) {
  PAW4D_CHECK_VALUE(voxel_size > 0 && std::isfinite(voxel_size), "voxel size must be positive, got {}", voxel_size);
  EnsureOpenVdb();
  const Lattice lattice{voxel_size};
  IoU3dResult result;
  result.voxel_size = voxel_size;
  auto pred = Voxelise(pred_vertices, pred_faces, lattice, &result.pred);
  auto gt = Voxelise(gt_vertices, gt_faces, lattice, &result.gt);
  auto intersection = pred->deepCopy();
  intersection->topologyIntersection(*gt);
  auto union_grid = pred->deepCopy();
  union_grid->topologyUnion(*gt);
  result.intersection = static_cast<int64_t>(intersection->activeVoxelCount());
  result.union_count = static_cast<int64_t>(union_grid->activeVoxelCount());
  result.iou = result.union_count > 0 ? static_cast<double>(result.intersection) / result.union_count : 1.0;
  return result;
}

IoU3dResult VoxelIoU3dBrute(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                            const MatX3i& gt_faces, double voxel_size) {
  const Lattice lattice{voxel_size};
  MatX3d all(pred_vertices.rows() + gt_vertices.rows(), 3);
  all << pred_vertices, gt_vertices;
  Eigen::Vector3i first, last;
  lattice.Range(all.colwise().minCoeff().transpose(), all.colwise().maxCoeff().transpose(), &first, &last);
  IoU3dResult result;
  result.voxel_size = voxel_size;
  for (int k = first[2]; k <= last[2]; ++k)
    for (int j = first[1]; j <= last[1]; ++j)
      for (int i = first[0]; i <= last[0]; ++i) {
        const Vec3d q = lattice.Center(i, j, k);
        const bool p = WindingNumberBrute(pred_vertices, pred_faces, q) >= 0.5;
        const bool g = WindingNumberBrute(gt_vertices, gt_faces, q) >= 0.5;
        result.pred.occupied += p;
        result.gt.occupied += g;
        result.intersection += p && g;
        result.union_count += p || g;
      }
  result.iou = result.union_count > 0 ? static_cast<double>(result.intersection) / result.union_count : 1.0;
  return result;
}

}  // namespace paw4d::eval
