#include "eval/iou3d.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "geometry/winding.h"

namespace paw4d::eval {

using geometry::FastWindingNumber;
using geometry::WindingNumberBrute;

namespace {

constexpr int64_t kMaxBoxVoxels = int64_t{1} << 30;  // winding path: dense per-voxel arrays
constexpr int64_t kMaxBoxRows = int64_t{1} << 26;    // ray path: per-row offsets (16 B a row)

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

// Occupancy of one mesh on the lattice, inside the box of voxels first + [0, n): per row
// (j, k) (row index k · ny + j) the sorted, disjoint runs [begin, end) of occupied voxel
// indices i (box-relative). O(rows + runs) memory whatever the grid resolution.
struct Occupancy {
  Eigen::Vector3i first = Eigen::Vector3i::Zero();
  int nx = 0, ny = 0, nz = 0;
  struct Run {
    int32_t begin, end;
  };
  std::vector<int64_t> row_start;  // rows + 1 offsets into runs
  std::vector<Run> runs;
  int64_t Count() const {
    int64_t n = 0;
    for (const Run& r : runs) n += r.end - r.begin;
    return n;
  }
};

// The padded lattice box of the corners of `faces` (Lattice::Range), checked for size.
void MeshBox(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice, Occupancy* occ) {
  Vec3d lo = Vec3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const Vec3d p = vertices.row(faces(f, c));
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  PAW4D_CHECK_VALUE(lo.allFinite() && hi.allFinite(), "IoU3D: mesh has non-finite vertex coordinates");
  const Vec3d extent = (hi - lo) / lattice.h;
  PAW4D_CHECK_VALUE(extent.maxCoeff() < 1e6 && std::abs(lo.cwiseAbs().maxCoeff() / lattice.h) < 1e9 &&
                        std::abs(hi.cwiseAbs().maxCoeff() / lattice.h) < 1e9,
                    "IoU3D: voxel size {} m is too small for a mesh of extent {} m (hint: a larger --voxel-size "
                    "or --voxel-rel)",
                    lattice.h, (hi - lo).maxCoeff());
  Eigen::Vector3i last;
  lattice.Range(lo, hi, &occ->first, &last);
  occ->nx = last[0] - occ->first[0] + 1;
  occ->ny = last[1] - occ->first[1] + 1;
  occ->nz = last[2] - occ->first[2] + 1;
  PAW4D_CHECK_VALUE(static_cast<int64_t>(occ->ny) * occ->nz <= kMaxBoxRows,
                    "IoU3D: a mesh's bounding box spans {}×{} voxel rows of {} m, more than 2^26 (hint: a larger "
                    "--voxel-size or --voxel-rel)",
                    occ->ny, occ->nz, lattice.h);
}

// ---------------------------------------------------------------------------------------
// Ray crossings (closed oriented meshes).
//
// Lattice units: u = p / h − ½ − first, so voxel centre (first + (i, j, k)) is at u = (i, j, k).
// The (y, z) lattice coordinates of the vertices are snapped to 2^−30 voxel (int64); every
// vertex snaps by the same function of its coordinates, so faces sharing an edge share it
// exactly. A row (j, k) is the line through (j, k) along x. Whether a row meets a projected
// triangle is decided for the row perturbed to (j + ε, k + ε²), ε → 0⁺: for small enough ε
// that point lies on no edge line (ε² ≠ (dz/dy)·ε for every direction d ≠ 0), so it is inside
// exactly the projected triangles a generic nearby point is inside, and every closed fan or
// shared edge counts once. Per edge
// (p → q) with E(r) = (q − p) × (r − p) (triangle oriented so that its area is positive):
// inside iff E > 0, or E = 0 and −dz > 0, or E = 0, dz = 0 and dy > 0 (d = q − p).
// The sign of the projected area is the sign of the face normal's x component; the crossing's
// x comes from the exact barycentrics applied to the unsnapped x lattice coordinates.
// Along a row, w(x) = −Σ_{crossings x_c < x} sign(n_x): the ray from the voxel centre towards
// −x counts +1 where it leaves through a face whose normal points along it. A voxel centre
// exactly on a crossing counts as beyond it (half-open along x too).
constexpr double kSnap = 1073741824.0;  // 2^30 steps per voxel
constexpr int64_t kSnapInt = int64_t{1} << 30;
__extension__ typedef __int128 Int128;

Int128 FloorDiv(Int128 a, Int128 b) {  // b > 0
  Int128 q = a / b;
  if (a % b != 0 && a < 0) --q;
  return q;
}
Int128 CeilDiv(Int128 a, Int128 b) { return -FloorDiv(-a, b); }  // b > 0

struct Crossing {
  int32_t row;    // k · ny + j
  int32_t first;  // first voxel index i whose centre lies beyond the crossing (0..nx)
  int32_t delta;  // change of w for voxels i ≥ first: −sign(n_x)
};

// Returns false (and leaves occ's runs unspecified) if some row's crossings do not sum to
// zero, which cannot happen for a closed oriented mesh: the caller then uses the winding path.
bool RayVoxelise(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice, Occupancy* occ,
                 VoxelStats* stats) {
  const int nx = occ->nx, ny = occ->ny, nz = occ->nz;
  const double h = lattice.h;
  const Eigen::Index nv = vertices.rows();
  std::vector<double> ux(nv);
  std::vector<int64_t> sy(nv), sz(nv);
  for (Eigen::Index v = 0; v < nv; ++v) {
    ux[v] = vertices(v, 0) / h - 0.5 - occ->first[0];
    // Clamped only for vertices no face uses (the box holds every used one).
    auto snap = [&](double u) { return std::llround(std::clamp(u, -2147483648.0, 2147483648.0) * kSnap); };
    sy[v] = snap(vertices(v, 1) / h - 0.5 - occ->first[1]);
    sz[v] = snap(vertices(v, 2) / h - 0.5 - occ->first[2]);
  }
  std::vector<Crossing> crossings;
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    int c[3] = {faces(f, 0), faces(f, 1), faces(f, 2)};
    const Int128 area = static_cast<Int128>(sy[c[1]] - sy[c[0]]) * (sz[c[2]] - sz[c[0]]) -
                        static_cast<Int128>(sz[c[1]] - sz[c[0]]) * (sy[c[2]] - sy[c[0]]);
    if (area == 0) continue;  // edge-on to x (or degenerate): no crossing
    const int32_t delta = area > 0 ? -1 : 1;
    if (area < 0) std::swap(c[1], c[2]);
    const Int128 positive_area = area > 0 ? area : -area;
    const int64_t ymin = std::min({sy[c[0]], sy[c[1]], sy[c[2]]}), ymax = std::max({sy[c[0]], sy[c[1]], sy[c[2]]});
    const int64_t zmin = std::min({sz[c[0]], sz[c[1]], sz[c[2]]}), zmax = std::max({sz[c[0]], sz[c[1]], sz[c[2]]});
    const int64_t j0 = std::max<int64_t>(0, static_cast<int64_t>(CeilDiv(ymin, kSnapInt)));
    const int64_t j1 = std::min<int64_t>(ny - 1, static_cast<int64_t>(FloorDiv(ymax, kSnapInt)));
    const int64_t k0 = std::max<int64_t>(0, static_cast<int64_t>(CeilDiv(zmin, kSnapInt)));
    const int64_t k1 = std::min<int64_t>(nz - 1, static_cast<int64_t>(FloorDiv(zmax, kSnapInt)));
    if (j0 > j1 || k0 > k1) continue;
    // Edge e runs from corner e to corner e + 1; its function is the barycentric weight of
    // corner e + 2 times the area.
    Int128 ey[3], ez[3];
    int64_t py[3], pz[3];
    int64_t bias[3];
    for (int e = 0; e < 3; ++e) {
      const int p = c[e], q = c[(e + 1) % 3];
      py[e] = sy[p];
      pz[e] = sz[p];
      ey[e] = sy[q] - sy[p];
      ez[e] = sz[q] - sz[p];
      const bool tie_inside = ez[e] < 0 || (ez[e] == 0 && ey[e] > 0);
      bias[e] = tie_inside ? 0 : 1;  // inside iff E ≥ bias
    }
    const double x_of[3] = {ux[c[2]], ux[c[0]], ux[c[1]]};  // corner weighted by edge e's function
    for (int64_t k = k0; k <= k1; ++k) {
      const Int128 rz = static_cast<Int128>(k) * kSnapInt;
      // E_e(j) = ey (rz − pz) − ez (j·S − py) = a j + b
      Int128 a[3], b[3];
      Int128 jmin = j0, jmax = j1;  // bounds compared in 128 bits: a quotient may exceed int64
      for (int e = 0; e < 3 && jmin <= jmax; ++e) {
        a[e] = -ez[e] * kSnapInt;
        b[e] = ey[e] * (rz - pz[e]) + ez[e] * py[e];
        if (a[e] > 0) jmin = std::max(jmin, CeilDiv(bias[e] - b[e], a[e]));
        else if (a[e] < 0) jmax = std::min(jmax, FloorDiv(b[e] - bias[e], -a[e]));
        else if (b[e] < bias[e]) jmax = jmin - 1;
      }
      if (jmin > jmax) continue;  // else both lie in [j0, j1]
      for (int64_t j = static_cast<int64_t>(jmin); j <= static_cast<int64_t>(jmax); ++j) {
        double x = 0;
        for (int e = 0; e < 3; ++e) x += static_cast<double>(a[e] * j + b[e]) * x_of[e];
        x /= static_cast<double>(positive_area);
        const double first = std::floor(x) + 1;  // first voxel centre beyond x
        const int32_t i = static_cast<int32_t>(std::clamp(first, 0.0, static_cast<double>(nx)));
        crossings.push_back({static_cast<int32_t>(k * ny + j), i, delta});
      }
    }
  }
  stats->crossings = static_cast<int64_t>(crossings.size());
  // Bucket by row (counting sort: the result does not depend on the order of the faces beyond
  // the order within a row, which the sweep sorts).
  const int64_t rows = static_cast<int64_t>(ny) * nz;
  std::vector<int64_t> start(rows + 1, 0);
  for (const Crossing& x : crossings) ++start[x.row + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<Crossing> sorted(crossings.size());
  {
    std::vector<int64_t> fill(start.begin(), start.end() - 1);
    for (const Crossing& x : crossings) sorted[fill[x.row]++] = x;
  }
  std::vector<Crossing>().swap(crossings);  // peak memory: fine grids have many crossings
  // Sweep each row (in parallel; rows are independent): runs where w ≠ 0. A row has at most
  // one run per crossing, so row r writes its runs into slots start[r].. of `slots`.
  std::vector<Occupancy::Run> slots(sorted.size());
  std::vector<int32_t> run_count(rows, 0);
  std::atomic<bool> consistent{true};
  tbb::parallel_for(tbb::blocked_range<int64_t>(0, rows, 256), [&](const tbb::blocked_range<int64_t>& r) {
    for (int64_t row = r.begin(); row != r.end(); ++row) {
      if (start[row] == start[row + 1]) continue;
      Crossing* begin = sorted.data() + start[row];
      Crossing* end = sorted.data() + start[row + 1];
      std::sort(begin, end, [](const Crossing& p, const Crossing& q) {
        return p.first < q.first || (p.first == q.first && p.delta < q.delta);
      });
      Occupancy::Run* out = slots.data() + start[row];
      int32_t n = 0;
      int w = 0;
      int32_t open = 0;
      for (const Crossing* x = begin; x != end; ++x) {
        const int next = w + x->delta;
        if (w == 0 && next != 0) open = x->first;
        if (w != 0 && next == 0 && x->first > open) out[n++] = {open, x->first};
        w = next;
      }
      run_count[row] = n;
      if (w != 0) consistent = false;
    }
  });
  if (!consistent) return false;
  occ->row_start.assign(rows + 1, 0);
  for (int64_t row = 0; row < rows; ++row) occ->row_start[row + 1] = occ->row_start[row] + run_count[row];
  occ->runs.resize(occ->row_start[rows]);
  for (int64_t row = 0; row < rows; ++row)
    std::copy(slots.begin() + start[row], slots.begin() + start[row] + run_count[row], occ->runs.begin() + occ->row_start[row]);
  stats->method = VoxelMethod::kRayCrossing;
  return true;
}

// ---------------------------------------------------------------------------------------
// Winding number (any mesh).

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

// Class of a winding number value: +1 (w ≥ ½), −1 (w ≤ −½), 0 (outside).
int8_t WindingClass(double w) { return w >= 0.5 ? 1 : w <= -0.5 ? -1 : 0; }

// Dense occupancy of one mesh from the generalised winding number.
//  1. "Surface" voxels: centre within √3/2·h of a triangle (the cell may touch the surface).
//  2. The other voxels split into 6-connected components, which no surface crosses, so the
//     winding number is harmonic inside each of them: constant for a closed mesh, smooth for
//     an open one. A component is classified by evaluating w at its voxels that touch a
//     surface voxel (its boundary; maximum principle), the box border counting as outside
//     (it lies outside the bounding box); if they disagree, every voxel of the component is
//     evaluated.
//  3. Every surface voxel is evaluated.
void WindingVoxelise(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice, Occupancy* occ,
                     VoxelStats* stats) {
  stats->method = VoxelMethod::kWindingNumber;
  const FastWindingNumber winding(vertices, faces);
  const Eigen::Vector3i first = occ->first;
  const int nx = occ->nx, ny = occ->ny, nz = occ->nz;
  const int64_t n = static_cast<int64_t>(nx) * ny * nz;
  PAW4D_CHECK_VALUE(n <= kMaxBoxVoxels,
                    "IoU3D: the bounding box of an open or non-manifold mesh spans {}×{}×{} voxels of {} m, more "
                    "than 2^30 (hint: a larger --voxel-size or --voxel-rel)",
                    nx, ny, nz, lattice.h);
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
  std::vector<int8_t> cls(n, 0);
  std::vector<uint8_t> evaluated(n, 0);
  auto evaluate = [&](const std::vector<int64_t>& ids) {
    std::vector<double> w(ids.size());
    tbb::parallel_for(tbb::blocked_range<size_t>(0, ids.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
      for (size_t x = r.begin(); x != r.end(); ++x) winding.Classify(center(ids[x]), &w[x]);
    });
    for (size_t x = 0; x < ids.size(); ++x) {
      cls[ids[x]] = WindingClass(w[x]);
      evaluated[ids[x]] = 1;
      stats->ambiguous += std::abs(w[x]) > 0.25 && std::abs(w[x]) < 0.75;
    }
    stats->evaluated += static_cast<int64_t>(ids.size());
  };
  evaluate(todo);
  // Components: uniform boundary → uniform component; mixed → evaluate all of its voxels.
  constexpr int8_t kMixed = 2;
  std::vector<int8_t> component_class(components, 0);
  for (int32_t c = 0; c < components; ++c) {
    int8_t common = touches_border[c] ? 0 : boundary[c].empty() ? kMixed : cls[boundary[c][0]];
    for (int64_t id : boundary[c])
      if (cls[id] != common) common = kMixed;
    component_class[c] = common;
  }
  std::vector<int64_t> mixed;
  for (int64_t id = 0; id < n; ++id) {
    if (surface[id] || evaluated[id]) continue;
    const int8_t c = component_class[label[id]];
    if (c == kMixed) mixed.push_back(id);
    else cls[id] = c;
  }
  evaluate(mixed);
  // Dense classes → runs per row.
  const int64_t rows = static_cast<int64_t>(ny) * nz;
  occ->row_start.assign(rows + 1, 0);
  occ->runs.clear();
  for (int64_t row = 0; row < rows; ++row) {
    const int8_t* line = cls.data() + row * nx;
    for (int32_t i = 0; i < nx;) {
      if (line[i] == 0) {
        ++i;
        continue;
      }
      const int32_t begin = i;
      while (i < nx && line[i] != 0) ++i;
      occ->runs.push_back({begin, i});
    }
    occ->row_start[row + 1] = static_cast<int64_t>(occ->runs.size());
  }
}

// True when every undirected edge of `tris` (corner ids < nv) is used as often in each
// direction. Edges are bucketed by their smaller corner (counting sort), then each small
// bucket is sorted: O(F) plus tiny sorts.
bool BalancedEdges(const std::vector<Eigen::Vector3i>& tris, Eigen::Index nv) {
  std::vector<int64_t> start(nv + 1, 0);
  for (const auto& t : tris)
    for (int e = 0; e < 3; ++e) ++start[std::min(t[e], t[(e + 1) % 3]) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<int64_t> fill(start.begin(), start.end() - 1);
  std::vector<int64_t> other(3 * tris.size());  // (larger corner << 1) | (direction: from the smaller)
  for (const auto& t : tris)
    for (int e = 0; e < 3; ++e) {
      const int32_t u = t[e], v = t[(e + 1) % 3];
      other[fill[std::min(u, v)]++] = static_cast<int64_t>(std::max(u, v)) << 1 | (u < v ? 1 : 0);
    }
  for (Eigen::Index v = 0; v < nv; ++v) {
    int64_t* begin = other.data() + start[v];
    int64_t* end = other.data() + start[v + 1];
    std::sort(begin, end);
    for (int64_t* x = begin; x != end;) {
      int64_t balance = 0;
      int64_t* y = x;
      while (y != end && (*y >> 1) == (*x >> 1)) balance += (*y++ & 1) ? 1 : -1;
      if (balance != 0) return false;
      x = y;
    }
  }
  return true;
}

// Faces with no repeated corner, corners renumbered so that equal coordinates share an id.
// Returns false if a coordinate is not finite.
bool WeldedFaces(const MatX3d& vertices, const MatX3i& faces, std::vector<Eigen::Vector3i>* welded) {
  const Eigen::Index nv = vertices.rows();
  if (!vertices.allFinite()) return false;
  std::vector<int32_t> order(nv), canon(nv);
  std::iota(order.begin(), order.end(), 0);
  auto less = [&](int32_t a, int32_t b) {
    for (int d = 0; d < 3; ++d)
      if (vertices(a, d) != vertices(b, d)) return vertices(a, d) < vertices(b, d);
    return a < b;
  };
  std::sort(order.begin(), order.end(), less);
  for (Eigen::Index x = 0; x < nv; ++x) {
    const int32_t v = order[x];
    canon[v] = x > 0 && vertices.row(v) == vertices.row(order[x - 1]) ? canon[order[x - 1]] : v;
  }
  welded->clear();
  welded->reserve(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3i t(canon[faces(f, 0)], canon[faces(f, 1)], canon[faces(f, 2)]);
    if (t[0] != t[1] && t[1] != t[2] && t[2] != t[0]) welded->push_back(t);
  }
  return true;
}

// |A ∩ B| over the rows the two boxes share (runs merged per row).
int64_t CountIntersection(const Occupancy& a, const Occupancy& b) {
  if (a.runs.empty() || b.runs.empty()) return 0;
  const int dx = a.first[0] - b.first[0];  // box-relative index in b = index in a + dx
  int64_t count = 0;
  for (int z = std::max(a.first[2], b.first[2]); z < std::min(a.first[2] + a.nz, b.first[2] + b.nz); ++z)
    for (int y = std::max(a.first[1], b.first[1]); y < std::min(a.first[1] + a.ny, b.first[1] + b.ny); ++y) {
      const int64_t ra = static_cast<int64_t>(z - a.first[2]) * a.ny + (y - a.first[1]);
      const int64_t rb = static_cast<int64_t>(z - b.first[2]) * b.ny + (y - b.first[1]);
      const Occupancy::Run *pa = a.runs.data() + a.row_start[ra], *ea = a.runs.data() + a.row_start[ra + 1];
      const Occupancy::Run *pb = b.runs.data() + b.row_start[rb], *eb = b.runs.data() + b.row_start[rb + 1];
      while (pa != ea && pb != eb) {
        const int64_t lo = std::max<int64_t>(pa->begin + dx, pb->begin), hi = std::min<int64_t>(pa->end + dx, pb->end);
        if (hi > lo) count += hi - lo;
        if (pa->end + dx < pb->end) ++pa;
        else ++pb;
      }
    }
  return count;
}

Occupancy Voxelise(const MatX3d& vertices, const MatX3i& faces, const Lattice& lattice, IoU3dPath path,
                   VoxelStats* stats) {
  Occupancy occ;
  *stats = VoxelStats{};
  if (faces.rows() == 0) return occ;
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      PAW4D_CHECK_VALUE(faces(f, c) >= 0 && faces(f, c) < vertices.rows(),
                        "IoU3D: face {} uses vertex {}, the mesh has {} vertices", f, faces(f, c), vertices.rows());
  MeshBox(vertices, faces, lattice, &occ);
  const bool ray = path == IoU3dPath::kAuto && IsClosedOriented(vertices, faces) &&
                   RayVoxelise(vertices, faces, lattice, &occ, stats);
  if (!ray) {
    const int64_t crossings = stats->crossings;
    WindingVoxelise(vertices, faces, lattice, &occ, stats);
    stats->crossings = crossings;
  }
  stats->occupied = occ.Count();
  return occ;
}

}  // namespace

std::string_view VoxelMethodName(VoxelMethod method) {
  switch (method) {
    case VoxelMethod::kEmpty: return "empty";
    case VoxelMethod::kRayCrossing: return "ray_crossing";
    case VoxelMethod::kWindingNumber: return "winding_number";
  }
  return "unknown";
}

bool IsClosedOriented(const MatX3d& vertices, const MatX3i& faces) {
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c)
      PAW4D_CHECK_VALUE(faces(f, c) >= 0 && faces(f, c) < vertices.rows(),
                        "face {} uses vertex {}, the mesh has {} vertices", f, faces(f, c), vertices.rows());
  // By index first (the usual, welded mesh); if that fails, by position: balanced edges stay
  // balanced when vertices merge (and a face that collapses has two opposite edges left).
  std::vector<Eigen::Vector3i> tris;
  tris.reserve(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    const Eigen::Vector3i t = faces.row(f).transpose();
    if (t[0] != t[1] && t[1] != t[2] && t[2] != t[0]) tris.push_back(t);
  }
  if (BalancedEdges(tris, vertices.rows())) return true;
  return WeldedFaces(vertices, faces, &tris) && BalancedEdges(tris, vertices.rows());
}

double BoundingBoxDiagonal(const MatX3d& vertices) {
  if (vertices.rows() == 0) return 0;
  return (vertices.colwise().maxCoeff() - vertices.colwise().minCoeff()).norm();
}

IoU3dResult VoxelIoU3d(const MatX3d& pred_vertices, const MatX3i& pred_faces, const MatX3d& gt_vertices,
                       const MatX3i& gt_faces, double voxel_size, IoU3dPath path) {
  PAW4D_CHECK_VALUE(voxel_size > 0 && std::isfinite(voxel_size), "voxel size must be positive, got {}", voxel_size);
  const Lattice lattice{voxel_size};
  IoU3dResult result;
  result.voxel_size = voxel_size;
  const Occupancy pred_occ = Voxelise(pred_vertices, pred_faces, lattice, path, &result.pred);
  const Occupancy gt_occ = Voxelise(gt_vertices, gt_faces, lattice, path, &result.gt);
  // Counted directly on the shared lattice: |P ∪ G| = |P| + |G| − |P ∩ G|.
  result.intersection = CountIntersection(pred_occ, gt_occ);
  result.union_count = result.pred.occupied + result.gt.occupied - result.intersection;
  result.iou = result.union_count > 0 ? static_cast<double>(result.intersection) / result.union_count : 1.0;
  return result;
}

std::vector<Eigen::Vector3i> OccupiedVoxels(const MatX3d& vertices, const MatX3i& faces, double voxel_size,
                                            IoU3dPath path, VoxelStats* stats) {
  PAW4D_CHECK_VALUE(voxel_size > 0 && std::isfinite(voxel_size), "voxel size must be positive, got {}", voxel_size);
  VoxelStats local;
  const Occupancy occ = Voxelise(vertices, faces, Lattice{voxel_size}, path, stats ? stats : &local);
  std::vector<Eigen::Vector3i> out;
  for (int k = 0; k < occ.nz; ++k)
    for (int j = 0; j < occ.ny; ++j) {
      const int64_t row = static_cast<int64_t>(k) * occ.ny + j;
      for (int64_t r = occ.row_start[row]; r < occ.row_start[row + 1]; ++r)
        for (int i = occ.runs[r].begin; i < occ.runs[r].end; ++i) out.push_back(occ.first + Eigen::Vector3i(i, j, k));
    }
  return out;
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
  result.pred.method = result.gt.method = VoxelMethod::kWindingNumber;
  for (int k = first[2]; k <= last[2]; ++k)
    for (int j = first[1]; j <= last[1]; ++j)
      for (int i = first[0]; i <= last[0]; ++i) {
        const Vec3d q = lattice.Center(i, j, k);
        const bool p = std::abs(WindingNumberBrute(pred_vertices, pred_faces, q)) >= 0.5;
        const bool g = std::abs(WindingNumberBrute(gt_vertices, gt_faces, q)) >= 0.5;
        result.pred.occupied += p;
        result.gt.occupied += g;
        result.intersection += p && g;
        result.union_count += p || g;
      }
  result.pred.evaluated = result.gt.evaluated = static_cast<int64_t>(last[0] - first[0] + 1) *
                                                (last[1] - first[1] + 1) * (last[2] - first[2] + 1);
  result.iou = result.union_count > 0 ? static_cast<double>(result.intersection) / result.union_count : 1.0;
  return result;
}

}  // namespace paw4d::eval
