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

void EnsureOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Squared distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection 5.1.5).
double PointTriangleDistance2(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c) {
  const Vec3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const Vec3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).squaredNorm();
  const Vec3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).squaredNorm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).squaredNorm();
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return (p - (a + ab * v + ac * w)).squaredNorm();
}

// Dense occupancy of one mesh on the lattice inside its padded bounding box.
//  1. "Surface" voxels: centre within √3/2·h of a triangle (the cell may touch the surface).
//  2. The other voxels split into 6-connected components, which no surface crosses, so the
//     winding number is harmonic inside each of them: constant for a closed mesh, smooth for
//     an open one. A component is classified by evaluating w at its voxels that touch a
//     surface voxel (its boundary; maximum principle), the box border counting as outside
//     (it lies outside the bounding box, where w < ½); if they disagree, every voxel of the
//     component is evaluated.
//  3. Every surface voxel is evaluated.
openvdb::BoolGrid::Ptr Voxelise(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice,
                                VoxelStats* stats) {
  auto grid = openvdb::BoolGrid::create(false);
  if (faces.rows() == 0) return grid;
  const FastWindingNumber winding(vertices, faces);
  Eigen::Vector3i first, last;
  lattice.Range(winding.bbox_min(), winding.bbox_max(), &first, &last);
  const int nx = last[0] - first[0] + 1, ny = last[1] - first[1] + 1, nz = last[2] - first[2] + 1;
  const int64_t n = static_cast<int64_t>(nx) * ny * nz;
  auto index = [&](int i, int j, int k) { return (static_cast<int64_t>(k) * ny + j) * nx + i; };
  auto center = [&](int64_t id) {
    const int i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny), k = static_cast<int>(id / (static_cast<int64_t>(nx) * ny));
    return lattice.Center(first[0] + i, first[1] + j, first[2] + k);
  };
  const double h = lattice.h, reach = 0.5 * std::sqrt(3.0) * h * (1 + 1e-9);
  // 1. Surface voxels (serial over triangles: a byte per voxel, order-independent result).
  std::vector<uint8_t> surface(n, 0);
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    const Vec3d lo = a.cwiseMin(b).cwiseMin(c).array() - reach, hi = a.cwiseMax(b).cwiseMax(c).array() + reach;
    int i0[3], i1[3];
    for (int d = 0; d < 3; ++d) {
      i0[d] = std::max(0, static_cast<int>(std::ceil(lo[d] / h - 0.5)) - first[d]);
      i1[d] = std::min((d == 0 ? nx : d == 1 ? ny : nz) - 1, static_cast<int>(std::floor(hi[d] / h - 0.5)) - first[d]);
    }
    for (int k = i0[2]; k <= i1[2]; ++k)
      for (int j = i0[1]; j <= i1[1]; ++j)
        for (int i = i0[0]; i <= i1[0]; ++i) {
          const int64_t id = index(i, j, k);
          if (surface[id]) continue;
          if (PointTriangleDistance2(center(id), a, b, c) <= reach * reach) surface[id] = 1;
        }
  }
  // 2. Components of non-surface voxels (BFS in scan order: deterministic labels).
  std::vector<int32_t> label(n, -1);
  std::vector<std::vector<int64_t>> boundary;  // per component: voxels next to a surface voxel
  std::vector<uint8_t> touches_border;         // per component
  std::vector<int64_t> queue;
  int32_t components = 0;
  for (int64_t seed = 0; seed < n; ++seed) {
    if (surface[seed] || label[seed] >= 0) continue;
    boundary.emplace_back();
    touches_border.push_back(0);
    queue.assign(1, seed);
    label[seed] = components;
    for (size_t q = 0; q < queue.size(); ++q) {
      const int64_t id = queue[q];
      const int i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny), k = static_cast<int>(id / (static_cast<int64_t>(nx) * ny));
      // The box border lies a voxel outside the bounding box: known outside, never evaluated.
      if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1) touches_border.back() = 1;
      bool on_boundary = false;
      const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
      for (const auto& m : nb) {
        if (m[0] < 0 || m[1] < 0 || m[2] < 0 || m[0] >= nx || m[1] >= ny || m[2] >= nz) continue;
        const int64_t other = index(m[0], m[1], m[2]);
        if (surface[other]) {
          on_boundary = true;
        } else if (label[other] < 0) {
          label[other] = components;
          queue.push_back(other);
        }
      }
      if (on_boundary) boundary.back().push_back(id);
    }
    ++components;
  }
  // 3. Evaluate: boundary voxels of every component and all surface voxels.
  std::vector<int64_t> todo;
  for (const auto& b : boundary) todo.insert(todo.end(), b.begin(), b.end());
  for (int64_t id = 0; id < n; ++id)
    if (surface[id]) todo.push_back(id);
  std::vector<uint8_t> inside(n, 0), evaluated(n, 0);
  std::vector<double> wvalue(todo.size());
  auto evaluate = [&](const std::vector<int64_t>& ids) {
    std::vector<double> w(ids.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, ids.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t x = r.begin(); x != r.end(); ++x) winding.Classify(center(ids[x]), &w[x]);
    });
    for (size_t x = 0; x < ids.size(); ++x) {
      inside[ids[x]] = w[x] >= 0.5;
      evaluated[ids[x]] = 1;
      stats->ambiguous += w[x] > 0.25 && w[x] < 0.75;
    }
    stats->evaluated += static_cast<int64_t>(ids.size());
  };
  evaluate(todo);
  // Components: uniform boundary → uniform component; mixed → evaluate all of its voxels.
  std::vector<int8_t> component_class(components, -1);  // 0 out, 1 in, 2 mixed
  for (int32_t c = 0; c < components; ++c) {
    int in = 0;
    for (int64_t id : boundary[c]) in += inside[id];
    const bool all_in = in == static_cast<int>(boundary[c].size()) && !touches_border[c] && in > 0;
    component_class[c] = in == 0 ? 0 : all_in ? 1 : 2;
  }
  std::vector<int64_t> mixed;
  for (int64_t id = 0; id < n; ++id) {
    if (surface[id] || evaluated[id]) continue;
    const int8_t cls = component_class[label[id]];
    if (cls == 2) mixed.push_back(id);
    else inside[id] = cls;
  }
  evaluate(mixed);
  // 4. Into the OpenVDB grid.
  auto accessor = grid->getAccessor();
  for (int64_t id = 0; id < n; ++id) {
    if (!inside[id]) continue;
    const int i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny), k = static_cast<int>(id / (static_cast<int64_t>(nx) * ny));
    accessor.setValueOn(openvdb::Coord(first[0] + i, first[1] + j, first[2] + k), true);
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
