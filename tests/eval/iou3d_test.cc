// IoU3D voxelisation: the exact ray-crossing path for closed oriented meshes against the
// brute-force winding number voxel by voxel, its tie rule on rows through vertices and edges,
// orientation, nested and overlapping shells, and the winding-number path for open meshes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>
#include <tuple>

#include <tbb/global_control.h>

#include "core/errors.h"
#include "core/mesh.h"
#include "eval/evaluate.h"
#include "eval/iou3d.h"
#include "geometry/winding.h"
#include "tests/eval/fixture.h"
#include "tests/eval/test_meshes.h"
#include "tests/test_util.h"

namespace paw4d::eval {
namespace {

using geometry::WindingNumberBrute;
using testing::Box;
using testing::Icosphere;
using testing::TriMesh;

TriMesh Transformed(const TriMesh& m, const Mat3d& a, const Vec3d& t) {
  TriMesh out = m;
  for (Eigen::Index i = 0; i < m.v.rows(); ++i) out.v.row(i) = (a * m.v.row(i).transpose() + t).transpose();
  return out;
}

TriMesh Flipped(const TriMesh& m) {
  TriMesh out = m;
  out.f.col(1).swap(out.f.col(2));
  return out;
}

TriMesh Concat(const TriMesh& a, const TriMesh& b) {
  TriMesh out;
  out.v.resize(a.v.rows() + b.v.rows(), 3);
  out.v << a.v, b.v;
  out.f.resize(a.f.rows() + b.f.rows(), 3);
  out.f << a.f, (b.f.array() + static_cast<int>(a.v.rows())).matrix();
  return out;
}

// Every face gets its own three vertices (a "soup" of a closed mesh: nothing shared by index).
TriMesh Unwelded(const TriMesh& m) {
  TriMesh out;
  out.v.resize(3 * m.f.rows(), 3);
  out.f.resize(m.f.rows(), 3);
  for (Eigen::Index f = 0; f < m.f.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      out.v.row(3 * f + c) = m.v.row(m.f(f, c));
      out.f(f, c) = static_cast<int>(3 * f + c);
    }
  return out;
}

// Regular octahedron |x − c|₁ ≤ a, outward-oriented.
TriMesh Octahedron(const Vec3d& c, double a) {
  TriMesh m;
  m.v.resize(6, 3);
  m.v << c.x() + a, c.y(), c.z(), c.x() - a, c.y(), c.z(), c.x(), c.y() + a, c.z(), c.x(), c.y() - a, c.z(), c.x(), c.y(),
      c.z() + a, c.x(), c.y(), c.z() - a;
  m.f.resize(8, 3);
  int row = 0;
  for (int sx : {0, 1})
    for (int sy : {2, 3})
      for (int sz : {4, 5}) {
        // Corners (sx, sy, sz) counter-clockwise seen from outside: flip when an odd number of
        // the axes points negative.
        const bool odd = ((sx == 1) + (sy == 3) + (sz == 5)) % 2 == 1;
        if (odd) m.f.row(row++) << sx, sz, sy;
        else m.f.row(row++) << sx, sy, sz;
      }
  return m;
}

Mat3d RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  return Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
}

using VoxelSet = std::set<std::tuple<int, int, int>>;

VoxelSet ToSet(const std::vector<Eigen::Vector3i>& voxels) {
  VoxelSet s;
  for (const auto& v : voxels) s.insert({v[0], v[1], v[2]});
  return s;
}

// Brute force: |w| ≥ ½ at every voxel centre of the mesh's padded bounding box. `min_margin`
// receives the smallest ||w| − ½| seen (how far the reference is from a tie).
VoxelSet BruteVoxels(const TriMesh& m, double h, double* min_margin) {
  const Vec3d lo = m.v.colwise().minCoeff(), hi = m.v.colwise().maxCoeff();
  VoxelSet s;
  *min_margin = 1;
  for (int k = static_cast<int>(std::floor(lo.z() / h - 0.5)) - 1; k <= static_cast<int>(std::ceil(hi.z() / h - 0.5)) + 1; ++k)
    for (int j = static_cast<int>(std::floor(lo.y() / h - 0.5)) - 1; j <= static_cast<int>(std::ceil(hi.y() / h - 0.5)) + 1; ++j)
      for (int i = static_cast<int>(std::floor(lo.x() / h - 0.5)) - 1; i <= static_cast<int>(std::ceil(hi.x() / h - 0.5)) + 1; ++i) {
        const double w = WindingNumberBrute(m.v, m.f, Vec3d((i + 0.5) * h, (j + 0.5) * h, (k + 0.5) * h));
        *min_margin = std::min(*min_margin, std::abs(std::abs(w) - 0.5));
        if (std::abs(w) >= 0.5) s.insert({i, j, k});
      }
  return s;
}

// The ray path is taken and agrees with the brute-force winding number at every voxel.
void ExpectRayEqualsBrute(const TriMesh& m, double h, const std::string& what) {
  VoxelStats stats;
  const VoxelSet ray = ToSet(OccupiedVoxels(m.v, m.f, h, IoU3dPath::kAuto, &stats));
  EXPECT_EQ(stats.method, VoxelMethod::kRayCrossing) << what;
  EXPECT_EQ(stats.evaluated, 0) << what;
  EXPECT_GT(stats.crossings, 0) << what;
  double margin;
  const VoxelSet brute = BruteVoxels(m, h, &margin);
  ASSERT_GT(margin, 1e-6) << what << ": a voxel centre lies on the surface; the comparison would be a tie";
  EXPECT_EQ(ray.size(), brute.size()) << what;
  int diff = 0;
  for (const auto& v : brute) diff += !ray.count(v);
  for (const auto& v : ray) diff += !brute.count(v);
  EXPECT_EQ(diff, 0) << what << ": voxels classified differently";
  EXPECT_EQ(static_cast<int64_t>(ray.size()), stats.occupied) << what;
}

TEST(IoU3dClosed, DetectsClosedOrientedSurfaces) {
  const auto sphere = Icosphere(1.0, Vec3d(0, 0, 0), 2);
  const auto box = Box(Vec3d(0, 0, 0), Vec3d(1, 2, 3));
  EXPECT_TRUE(IsClosedOriented(sphere.v, sphere.f));
  EXPECT_TRUE(IsClosedOriented(box.v, box.f));
  EXPECT_TRUE(IsClosedOriented(Flipped(box).v, Flipped(box).f));
  EXPECT_TRUE(IsClosedOriented(Unwelded(sphere).v, Unwelded(sphere).f));  // welded by position
  const auto two = Concat(sphere, Box(Vec3d(0.5, 0.5, 0.5), Vec3d(2, 2, 2)));
  EXPECT_TRUE(IsClosedOriented(two.v, two.f));  // self-intersecting union
  // Two boxes sharing one edge: four faces on it, two in each direction (non-manifold, closed).
  const auto edge = Concat(Box(Vec3d(0, 0, 0), Vec3d(1, 1, 1)), Box(Vec3d(1, 1, 0), Vec3d(2, 2, 1)));
  EXPECT_TRUE(IsClosedOriented(edge.v, edge.f));
  // Open: a face removed; inconsistent: one face flipped.
  EXPECT_FALSE(IsClosedOriented(box.v, MatX3i(box.f.bottomRows(11))));
  MatX3i one_flipped = box.f;
  std::swap(one_flipped(3, 1), one_flipped(3, 2));
  EXPECT_FALSE(IsClosedOriented(box.v, one_flipped));
  // A face with a repeated corner is ignored (zero area), the rest stays closed.
  MatX3i with_degenerate(box.f.rows() + 1, 3);
  with_degenerate << box.f, 0, 0, 5;
  EXPECT_TRUE(IsClosedOriented(box.v, with_degenerate));
}

TEST(IoU3dClosed, RandomIcospheresMatchBruteForceVoxelByVoxel) {
  std::mt19937_64 rng(20261213);
  std::uniform_real_distribution<double> u(-1, 1), s(0.6, 1.6);
  for (int trial = 0; trial < 5; ++trial) {
    const Mat3d a = RandomRotation(rng) * Vec3d(s(rng), s(rng), s(rng)).asDiagonal() * RandomRotation(rng);
    const auto m = Transformed(Icosphere(0.5, Vec3d(0, 0, 0), 2), a, Vec3d(u(rng), u(rng), u(rng)));
    ExpectRayEqualsBrute(m, 0.06 + 0.01 * trial, "random ellipsoid " + std::to_string(trial));
    ExpectRayEqualsBrute(Flipped(m), 0.06 + 0.01 * trial, "inverted ellipsoid " + std::to_string(trial));
  }
}

TEST(IoU3dClosed, OverlappingNestedAndTouchingShells) {
  std::mt19937_64 rng(7);
  const double h = 0.07;
  // Two overlapping spheres in one mesh: w = 2 where they overlap (still inside).
  const auto a = Transformed(Icosphere(0.5, Vec3d(0, 0, 0), 2), RandomRotation(rng), Vec3d(0.013, 0.021, -0.017));
  const auto b = Transformed(Icosphere(0.4, Vec3d(0, 0, 0), 2), RandomRotation(rng), Vec3d(0.42, 0.11, 0.05));
  ExpectRayEqualsBrute(Concat(a, b), h, "self-intersecting union");
  // A sphere with a cavity: outer shell outward, inner shell inverted (w = 0 in the hole).
  const auto inner = Flipped(Transformed(Icosphere(0.25, Vec3d(0, 0, 0), 2), RandomRotation(rng), Vec3d(0.03, 0.0, 0.02)));
  const auto hollow = Concat(a, inner);
  ExpectRayEqualsBrute(hollow, h, "nested inverted shell");
  VoxelStats solid_stats, hollow_stats;
  OccupiedVoxels(a.v, a.f, h, IoU3dPath::kAuto, &solid_stats);
  OccupiedVoxels(hollow.v, hollow.f, h, IoU3dPath::kAuto, &hollow_stats);
  EXPECT_LT(hollow_stats.occupied, solid_stats.occupied - 100);  // the cavity (≈ 190 voxels) is empty
  // Mixed orientation: an outward and a disjoint inward sphere, w = +1 and −1, both inside.
  ExpectRayEqualsBrute(Concat(a, Flipped(Transformed(b, Mat3d::Identity(), Vec3d(1.5, 0, 0)))), h, "mixed orientation");
  // Non-manifold: two boxes sharing an edge.
  const auto edge = Concat(Box(Vec3d(0.013, 0.027, 0.031), Vec3d(0.613, 0.527, 0.431)),
                           Box(Vec3d(0.613, 0.527, 0.031), Vec3d(1.013, 0.927, 0.431)));
  ExpectRayEqualsBrute(edge, h, "boxes sharing an edge");
  // The same sphere as a soup (no shared vertex indices).
  ExpectRayEqualsBrute(Unwelded(a), h, "unwelded sphere");
}

TEST(IoU3dClosed, RowsThroughVerticesAndEdgesOfAnOctahedron) {
  // Centre x on a voxel boundary, y and z on a row centre, a = 5 h: rows pass exactly through
  // both apexes on the x axis, graze the four other vertices and run through the edges in the
  // planes y = c_y and z = c_z; every crossing lies on a voxel boundary in x, so no voxel
  // centre is on the surface (|x|₁ is a half-integer multiple of h at every centre).
  const double h = 1.0 / 16;
  for (const Vec3d& c : {Vec3d(10 * h, 3.5 * h, -2.5 * h), Vec3d(-7 * h, 0.5 * h, 0.5 * h)}) {
    for (double a : {5 * h, 4 * h}) {
      const auto m = Octahedron(c, a);
      ASSERT_TRUE(IsClosedOriented(m.v, m.f));
      ExpectRayEqualsBrute(m, h, "octahedron");
      ExpectRayEqualsBrute(Flipped(m), h, "inverted octahedron");
    }
  }
}

TEST(IoU3dClosed, CubeWithVerticesOnRowCentresCountsEachRowOnce) {
  // y and z faces on row centres, x faces on voxel boundaries. The rows along the cube's
  // x-parallel edges and across the diagonals of its x faces (shared by two triangles) are
  // ties. The perturbation rule takes the rows of [y0, y1) × [z0, z1): exactly (L/h)³ voxels.
  // Counting a shared edge twice on one side (or neither) would unbalance the row: w ≠ 0 past
  // the cube, and the count or the path would change; an inclusive rule gives (L/h)(L/h + 1)².
  const double h = 1.0 / 32;
  const int n = 12;
  for (const Vec3d& lo : {Vec3d(0, 0.5 * h, 0.5 * h), Vec3d(-5 * h, -3.5 * h, 7.5 * h)}) {
    const auto cube = Box(lo, lo + Vec3d::Constant(n * h));
    for (const auto& m : {cube, Flipped(cube), Unwelded(cube)}) {
      VoxelStats stats;
      const auto voxels = OccupiedVoxels(m.v, m.f, h, IoU3dPath::kAuto, &stats);
      EXPECT_EQ(stats.method, VoxelMethod::kRayCrossing);
      ASSERT_EQ(static_cast<int64_t>(voxels.size()), int64_t{n} * n * n);
      // Exactly the half-open box of voxels.
      const int i0 = static_cast<int>(std::lround(lo.x() / h)), j0 = static_cast<int>(std::lround(lo.y() / h - 0.5)),
                k0 = static_cast<int>(std::lround(lo.z() / h - 0.5));
      for (const auto& v : voxels) {
        EXPECT_TRUE(v[0] >= i0 && v[0] < i0 + n && v[1] >= j0 && v[1] < j0 + n && v[2] >= k0 && v[2] < k0 + n) << v.transpose();
      }
    }
  }
}

TEST(IoU3dClosed, OpenMeshTakesTheWindingPath) {
  const auto box = Box(Vec3d(0.01, 0.02, 0.03), Vec3d(1.01, 1.02, 1.03));
  const MatX3i open = box.f.bottomRows(10);  // no z = lo face
  VoxelStats stats;
  const auto voxels = OccupiedVoxels(box.v, open, 1.0 / 16, IoU3dPath::kAuto, &stats);
  EXPECT_EQ(stats.method, VoxelMethod::kWindingNumber);
  EXPECT_GT(stats.evaluated, 0);
  EXPECT_GT(stats.ambiguous, 0);
  EXPECT_EQ(stats.crossings, 0);  // not even tried
  EXPECT_GT(voxels.size(), 0.8 * 16 * 16 * 16);
  const auto r = VoxelIoU3d(box.v, open, box.v, box.f, 1.0 / 16);
  EXPECT_EQ(r.pred.method, VoxelMethod::kWindingNumber);
  EXPECT_EQ(r.gt.method, VoxelMethod::kRayCrossing);
  EXPECT_EQ(VoxelMethodName(r.pred.method), "winding_number");
  EXPECT_EQ(VoxelMethodName(r.gt.method), "ray_crossing");
  MatX3i none(0, 3);
  EXPECT_EQ(VoxelIoU3d(box.v, none, box.v, box.f, 1.0 / 16).pred.method, VoxelMethod::kEmpty);
}

TEST(IoU3dClosed, RayAndWindingPathsAgreeOnClosedMeshes) {
  // Same voxels from both paths (winding path forced), also for an inverted mesh: both count
  // |w| ≥ ½ as inside.
  std::mt19937_64 rng(3);
  const auto m = Transformed(Icosphere(0.6, Vec3d(0, 0, 0), 3), RandomRotation(rng) * Vec3d(1.3, 0.8, 1).asDiagonal(),
                             Vec3d(0.011, -0.02, 0.03));
  for (const auto& mesh : {m, Flipped(m)}) {
    VoxelStats ray_stats, winding_stats;
    const auto ray = OccupiedVoxels(mesh.v, mesh.f, 0.03, IoU3dPath::kAuto, &ray_stats);
    const auto winding = OccupiedVoxels(mesh.v, mesh.f, 0.03, IoU3dPath::kWindingNumber, &winding_stats);
    EXPECT_EQ(ray_stats.method, VoxelMethod::kRayCrossing);
    EXPECT_EQ(winding_stats.method, VoxelMethod::kWindingNumber);
    EXPECT_EQ(ray, winding);
  }
}

TEST(IoU3dClosed, AnalyticCasesOnTheRayPath) {
  // Offset cubes on a lattice-aligned grid: exactly 1/3.
  const auto a = Box(Vec3d(0, 0, 0), Vec3d(1, 1, 1)), b = Box(Vec3d(0.5, 0, 0), Vec3d(1.5, 1, 1));
  const auto r = VoxelIoU3d(a.v, a.f, b.v, b.f, 1.0 / 32);
  EXPECT_EQ(r.pred.method, VoxelMethod::kRayCrossing);
  EXPECT_EQ(r.intersection, 16 * 32 * 32);
  EXPECT_EQ(r.union_count, 48 * 32 * 32);
  // Concentric spheres (r = 0.5, 1): within the stated voxelisation bound of the mesh volumes'
  // ratio, and the same IoU from the flipped prediction.
  const auto inner = Icosphere(0.5, Vec3d(0.01, 0.02, 0.03), 4), outer = Icosphere(1.0, Vec3d(0.01, 0.02, 0.03), 4);
  const double h = 2.0 / 64;
  const auto s = VoxelIoU3d(inner.v, inner.f, outer.v, outer.f, h);
  EXPECT_EQ(s.pred.method, VoxelMethod::kRayCrossing);
  EXPECT_EQ(s.gt.method, VoxelMethod::kRayCrossing);
  const double exact_mesh = testing::MeshVolume(inner) / testing::MeshVolume(outer);
  const double bound = std::sqrt(3.0) * h / 2 * (3 / 0.5 + 3 / 1.0);
  EXPECT_NEAR(s.iou, exact_mesh, exact_mesh * bound);
  EXPECT_EQ(s.intersection, s.pred.occupied);  // inner ⊂ outer
  const auto flipped = Flipped(inner);
  EXPECT_EQ(VoxelIoU3d(flipped.v, flipped.f, outer.v, outer.f, h).iou, s.iou);
  // Against the brute-force IoU (counts) on a coarser grid.
  const auto small_inner = Icosphere(0.5, Vec3d(0.01, 0.02, 0.03), 2), small_outer = Icosphere(1.0, Vec3d(0.01, 0.02, 0.03), 2);
  const auto brute = VoxelIoU3dBrute(small_inner.v, small_inner.f, small_outer.v, small_outer.f, 0.1);
  const auto fast = VoxelIoU3d(small_inner.v, small_inner.f, small_outer.v, small_outer.f, 0.1);
  EXPECT_GT(brute.intersection, 300);
  EXPECT_EQ(fast.intersection, brute.intersection);
  EXPECT_EQ(fast.union_count, brute.union_count);
}

TEST(IoU3dClosed, SameResultForAnyThreadCount) {
  const auto m = Icosphere(0.5, Vec3d(0.01, 0.02, 0.03), 3);
  const auto g = Box(Vec3d(-0.3, -0.4, -0.2), Vec3d(0.4, 0.35, 0.5));
  MatX3i open = m.f.topRows(m.f.rows() - 7);
  IoU3dResult one, many;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = VoxelIoU3d(m.v, open, g.v, g.f, 0.035);
  }
  many = VoxelIoU3d(m.v, open, g.v, g.f, 0.035);
  EXPECT_EQ(one.intersection, many.intersection);
  EXPECT_EQ(one.union_count, many.union_count);
  EXPECT_EQ(one.pred.evaluated, many.pred.evaluated);
  EXPECT_EQ(one.pred.ambiguous, many.pred.ambiguous);
  EXPECT_EQ(one.gt.crossings, many.gt.crossings);
}

TEST(IoU3dClosed, TooFineGridsAreRefused) {
  const auto box = Box(Vec3d(0, 0, 0), Vec3d(1, 1, 1));
  // Ray path: 10⁸ rows (> 2^26) is refused; 2.6·10⁵ rows of 512 voxels are fine (runs, not
  // voxels, are stored).
  EXPECT_THROW(VoxelIoU3d(box.v, box.f, box.v, box.f, 1e-4), ValueError);
  const auto fine = VoxelIoU3d(box.v, box.f, box.v, box.f, 1.0 / 512);
  EXPECT_EQ(fine.pred.occupied, int64_t{512} * 512 * 512);
  EXPECT_EQ(fine.iou, 1.0);
  // Winding path (open mesh): h = 1/1100 would need 1.3·10⁹ dense voxels (> 2^30).
  EXPECT_THROW(VoxelIoU3d(box.v, MatX3i(box.f.bottomRows(10)), box.v, box.f, 1.0 / 1100), ValueError);
  EXPECT_THROW(VoxelIoU3d(box.v, box.f, box.v, box.f, 0.0), ValueError);
}

TEST(IoU3dClosed, ResultsReportWhichInsideTestRan) {
  paw4d::testing::TempDir tmp;
  testing::WriteDataset(tmp / "gt");
  testing::WritePrediction(tmp / "pred", {});
  EvalOptions o;
  o.pred_dir = tmp / "pred";
  o.gt_dir = tmp / "gt";
  o.samples = 500;
  o.voxel_rel = 1.0 / 48;
  auto diagnostics = [&] {
    const Json r = Evaluate(o);
    for (const Json& seq : r["sequences"])
      if (seq["name"] == "foxA_walk_follow") return seq["diagnostics"];
    return Json();
  };
  const Json closed = diagnostics();
  EXPECT_EQ(closed["pred_ray_crossing_fraction"], 1.0);
  EXPECT_EQ(closed["gt_ray_crossing_fraction"], 1.0);
  EXPECT_TRUE(closed["pred_winding_ambiguous_fraction"].is_null());  // no winding evaluations
  // Open one predicted frame (drop 20 faces): that frame takes the winding path.
  const fs::path frame = tmp / "pred" / "foxA_walk_follow" / "mesh" / "000002.ply";
  Mesh m = ReadMesh(frame);
  m.faces = MatX3i(m.faces.topRows(m.faces.rows() - 20));
  WritePly(frame, m, true);
  const Json open = diagnostics();
  EXPECT_NEAR(open["pred_ray_crossing_fraction"].get<double>(), 1.0 - 1.0 / testing::kFrames, 1e-12);
  EXPECT_EQ(open["gt_ray_crossing_fraction"], 1.0);
  EXPECT_FALSE(open["pred_winding_ambiguous_fraction"].is_null());
}

}  // namespace
}  // namespace paw4d::eval
