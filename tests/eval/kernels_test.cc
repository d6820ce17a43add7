// Metric kernels against analytic values and brute-force references.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/errors.h"
#include "eval/alignment.h"
#include "eval/chamfer.h"
#include "eval/iou3d.h"
#include "geometry/sampling.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::eval {
namespace {

using geometry::AlignMode;
using geometry::Similarity;
using testing::Box;
using testing::Icosphere;
using testing::RandomPoints;
using testing::RandomSimilarity;

TEST(Chamfer, KnownPointSets) {
  MatX3d gt(2, 3), pred(3, 3);
  gt << 0, 0, 0, 1, 0, 0;
  pred << 0, 0, 0.1, 1, 0, 0.3, 0.5, 0, 0;
  // pred→gt: 0.1, 0.3, 0.5 ; gt→pred: 0.1, 0.3
  const auto r = ChamferFromSamples(pred, gt, {0.2, 0.4});
  EXPECT_NEAR(r.accuracy, 0.3, 1e-12);
  EXPECT_NEAR(r.completeness, 0.2, 1e-12);
  EXPECT_NEAR(r.chamfer, 0.25, 1e-12);
  EXPECT_NEAR(r.chamfer_sq, (0.01 + 0.09 + 0.25) / 3 + (0.01 + 0.09) / 2, 1e-12);
  // τ = 0.2: P = 1/3, R = 1/2 → F = 0.4; τ = 0.4: P = 2/3, R = 1 → F = 0.8
  EXPECT_NEAR(r.fscore[0], 0.4, 1e-12);
  EXPECT_NEAR(r.fscore[1], 0.8, 1e-12);
}

TEST(Chamfer, GridPathEqualsBruteForceDistances) {
  const auto a = Icosphere(0.5, Vec3d(0.1, 0, 0), 3), b = Icosphere(0.45, Vec3d(0, 0.05, 0), 3);
  const MatX3d pa = geometry::SampleSurface(a.v, a.f, 4000, 1), pb = geometry::SampleSurface(b.v, b.f, 3000, 2);
  // Brute force with the grid's formula ((dx² + dy²) + dz²), so the results are identical.
  auto brute = [](const MatX3d& queries, const MatX3d& targets) {
    std::vector<double> out(queries.rows(), std::numeric_limits<double>::infinity());
    for (Eigen::Index i = 0; i < queries.rows(); ++i)
      for (Eigen::Index j = 0; j < targets.rows(); ++j) {
        const double dx = targets(j, 0) - queries(i, 0), dy = targets(j, 1) - queries(i, 1),
                     dz = targets(j, 2) - queries(i, 2);
        out[i] = std::min(out[i], dx * dx + dy * dy + dz * dz);
      }
    return out;
  };
  const std::vector<double> t = {0.01, 0.02, 0.05};
  const ChamferResult fast = ChamferFromSamples(pb, pa, t);
  const ChamferResult reference = ChamferFromDistances(brute(pb, pa), brute(pa, pb), t);
  EXPECT_EQ(fast.accuracy, reference.accuracy);
  EXPECT_EQ(fast.completeness, reference.completeness);
  EXPECT_EQ(fast.chamfer_sq, reference.chamfer_sq);
  EXPECT_EQ(fast.fscore, reference.fscore);
  EXPECT_GT(fast.fscore[2], 0.2);  // the spheres are 5 cm apart: F-scores neither 0 nor 1
  EXPECT_LT(fast.fscore[2], 1.0);
}

TEST(SeedDerivation, DependsOnEveryInput) {
  const uint64_t a = DeriveSeed(0, "seq", 3, 0);
  EXPECT_EQ(a, DeriveSeed(0, "seq", 3, 0));
  EXPECT_NE(a, DeriveSeed(1, "seq", 3, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq2", 3, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq", 4, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq", 3, 1));
}

TEST(IoU3d, OffsetCubesExact) {
  // Unit cubes offset by ½ along x; h = 1/32 puts the faces on voxel boundaries, so the
  // voxelisation is exact: IoU = ½ / (3/2) = 1/3.
  const auto a = Box(Vec3d(0, 0, 0), Vec3d(1, 1, 1)), b = Box(Vec3d(0.5, 0, 0), Vec3d(1.5, 1, 1));
  const auto r = VoxelIoU3d(a.v, a.f, b.v, b.f, 1.0 / 32);
  EXPECT_EQ(r.pred.occupied, 32 * 32 * 32);
  EXPECT_EQ(r.gt.occupied, 32 * 32 * 32);
  EXPECT_EQ(r.intersection, 16 * 32 * 32);
  EXPECT_NEAR(r.iou, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(r.pred.ambiguous, 0);
  // Disjoint cubes.
  const auto c = Box(Vec3d(3, 0, 0), Vec3d(4, 1, 1));
  EXPECT_EQ(VoxelIoU3d(a.v, a.f, c.v, c.f, 1.0 / 16).iou, 0.0);
}

TEST(IoU3d, ConcentricSpheresWithinVoxelError) {
  // Closed form (r1 / r2)³ = 0.125. Stated error bound (docs/metrics.md): voxelisation changes
  // each volume by at most (surface area × h/2 × √3)/volume relative; the icosphere's own
  // volume deficit is removed by comparing with the mesh volumes.
  const auto inner = Icosphere(0.5, Vec3d(0.01, 0.02, 0.03), 4), outer = Icosphere(1.0, Vec3d(0.01, 0.02, 0.03), 4);
  const double h = 2.0 / 64;
  const auto r = VoxelIoU3d(inner.v, inner.f, outer.v, outer.f, h);
  const double exact_mesh = testing::MeshVolume(inner) / testing::MeshVolume(outer);
  const double bound = std::sqrt(3.0) * h / 2 * (3 / 0.5 + 3 / 1.0);  // relative volume errors (A/V = 3/r)
  EXPECT_NEAR(r.iou, exact_mesh, exact_mesh * bound);
  EXPECT_NEAR(r.iou, 0.125, 0.125 * bound + 0.01);
  EXPECT_NEAR(r.pred.occupied * h * h * h, 4.0 / 3 * M_PI * 0.125, 4.0 / 3 * M_PI * 0.125 * 0.05);
}

TEST(IoU3d, FastMatchesBruteForceVoxelByVoxel) {
  const auto s = Icosphere(0.4, Vec3d(0.05, 0, 0), 2);
  const auto b = Box(Vec3d(-0.3, -0.35, -0.2), Vec3d(0.35, 0.3, 0.45));
  const double h = 0.05;
  const auto fast = VoxelIoU3d(s.v, s.f, b.v, b.f, h);
  const auto brute = VoxelIoU3dBrute(s.v, s.f, b.v, b.f, h);
  EXPECT_EQ(fast.pred.occupied, brute.pred.occupied);
  EXPECT_EQ(fast.gt.occupied, brute.gt.occupied);
  EXPECT_EQ(fast.intersection, brute.intersection);
  EXPECT_EQ(fast.union_count, brute.union_count);
}

TEST(IoU3d, OpenMeshStillFilledByWindingNumber) {
  // A cube with one face removed: ray parity breaks, the winding number stays ≥ ½ well inside.
  auto box = Box(Vec3d(0, 0, 0), Vec3d(1, 1, 1));
  MatX3i open = box.f.bottomRows(10);  // drop the z = 0 face
  const auto closed = VoxelIoU3d(box.v, open, box.v, box.f, 1.0 / 16);
  EXPECT_GT(closed.iou, 0.9);
  EXPECT_GT(closed.pred.ambiguous, 0);
}

TEST(Procrustes, ZeroForAnExactSimilarity) {
  for (uint64_t seed = 0; seed < 10; ++seed) {
    const MatX3d x = RandomPoints(50, 100 + seed);
    EXPECT_LT(ProcrustesAlignedError(x, RandomSimilarity(seed).Apply(x)), 1e-8);  // mm
  }
}

TEST(Procrustes, KnownResidual) {
  // After the best similarity, a symmetric perturbation ±e along z of a planar square stays.
  MatX3d x(4, 3), y(4, 3);
  x << 1, 1, 0, -1, 1, 0, -1, -1, 0, 1, -1, 0;
  y = x;
  y.col(2) << 0.01, -0.01, 0.01, -0.01;
  EXPECT_NEAR(ProcrustesAlignedError(x, y), 10.0, 1e-9);  // 0.01 m = 10 mm per point
}

TEST(Trajectory, Sim3RemovesSimilarityAndStatsMatchEvo) {
  MatX3d gt(30, 3);
  for (int t = 0; t < 30; ++t) gt.row(t) << std::cos(0.2 * t), std::sin(0.3 * t), 0.05 * t;
  const Similarity truth = RandomSimilarity(5);
  const MatX3d pred = truth.Apply(gt);
  EXPECT_LT(TrajectoryError(pred, gt, AlignMode::kSim3).stats.rmse, 1e-10);
  EXPECT_GT(TrajectoryError(pred, gt, AlignMode::kSe3).stats.rmse, 1e-3);
  EXPECT_GT(TrajectoryError(pred, gt, AlignMode::kNone).stats.rmse, 1e-3);
  const auto s = ComputeStats({1, 2, 3, 4});
  EXPECT_NEAR(s.rmse, std::sqrt(7.5), 1e-12);
  EXPECT_NEAR(s.mean, 2.5, 1e-12);
  EXPECT_NEAR(s.median, 2.5, 1e-12);
  EXPECT_NEAR(s.std, std::sqrt(1.25), 1e-12);
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 4);
  EXPECT_NEAR(s.sse, 30, 1e-12);
}

TEST(Trajectory, JitterOfCubicPath) {
  // x(t) = t³ has third derivative 6; the third difference × fps³ is exactly 6.
  const double fps = 24;
  MatX3d x(20, 3);
  for (int k = 0; k < 20; ++k) x.row(k) << std::pow(k / fps, 3), 0, 0;
  EXPECT_NEAR(Jitter(x, fps), 6.0, 1e-6);
  EXPECT_TRUE(std::isnan(Jitter(x.topRows(3), fps)));
}

}  // namespace
}  // namespace paw4d::eval
