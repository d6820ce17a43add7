// Metric kernels against analytic values and brute-force references.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"
#include "eval/alignment.h"
#include "eval/chamfer.h"
#include "eval/icp.h"
#include "eval/iou3d.h"
#include "eval/kdtree.h"
#include "eval/winding.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::eval {
namespace {

using testing::Box;
using testing::Icosphere;

MatX3d RandomPoints(int n, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  MatX3d p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  return p;
}

Similarity RandomSimilarity(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  Similarity t;
  t.rotation = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  t.scale = std::exp(0.5 * g(rng));
  t.translation = Vec3d(g(rng), g(rng), g(rng));
  return t;
}

TEST(KdTree, MatchesBruteForceExactly) {
  const MatX3d targets = RandomPoints(5000, 1), queries = RandomPoints(700, 2, 1.5);
  const KdTree3 tree(targets);
  const auto fast = NearestSquaredDistances(queries, tree);
  const auto brute = NearestSquaredDistancesBrute(queries, targets);
  ASSERT_EQ(fast.size(), brute.size());
  for (size_t i = 0; i < fast.size(); ++i) EXPECT_NEAR(fast[i], brute[i], 1e-15) << i;
  // Duplicated points and a single-point tree.
  MatX3d dup(40, 3);
  dup.setConstant(0.25);
  const KdTree3 dup_tree(dup);
  double d2;
  EXPECT_EQ(dup_tree.Nearest(Vec3d(0, 0, 0).data(), &d2), 0);
  EXPECT_NEAR(d2, 3 * 0.0625, 1e-15);
}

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

TEST(Sampling, AreaWeightedSeededAndOnTheSurface) {
  // Two triangles in z = 0 with areas 0.5 and 1.5.
  MatX3d v(6, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0, 10, 0, 0, 13, 0, 0, 10, 1, 0;
  MatX3i f(2, 3);
  f << 0, 1, 2, 3, 4, 5;
  const MatX3d s = SampleSurface(v, f, 40000, 7);
  EXPECT_TRUE(s.isApprox(SampleSurface(v, f, 40000, 7)));
  EXPECT_FALSE(s.isApprox(SampleSurface(v, f, 40000, 8)));
  int second = 0;
  for (int i = 0; i < s.rows(); ++i) {
    EXPECT_EQ(s(i, 2), 0.0);
    const bool in_first = s(i, 0) >= 0 && s(i, 1) >= 0 && s(i, 0) + s(i, 1) <= 1 + 1e-12;
    const double x = s(i, 0) - 10, y = s(i, 1);
    const bool in_second = x >= -1e-12 && y >= -1e-12 && x / 3 + y <= 1 + 1e-12;
    ASSERT_TRUE(in_first || in_second) << s.row(i);
    second += in_second;
  }
  EXPECT_NEAR(second / 40000.0, 0.75, 0.01);  // 5 σ ≈ 0.011
  // Uniform inside a triangle: mean of the samples is the centroid.
  const MatX3d one = SampleSurface(v.topRows(3), f.topRows(1), 40000, 3);
  EXPECT_NEAR(one.col(0).mean(), 1.0 / 3, 0.006);
  EXPECT_NEAR(one.col(1).mean(), 1.0 / 3, 0.006);
  MatX3d flat(3, 3);
  flat << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  EXPECT_THROW(SampleSurface(flat, f.topRows(1), 10, 0), ValueError);
}

TEST(SeedDerivation, DependsOnEveryInput) {
  const uint64_t a = DeriveSeed(0, "seq", 3, 0);
  EXPECT_EQ(a, DeriveSeed(0, "seq", 3, 0));
  EXPECT_NE(a, DeriveSeed(1, "seq", 3, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq2", 3, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq", 4, 0));
  EXPECT_NE(a, DeriveSeed(0, "seq", 3, 1));
}

TEST(Winding, ClosedMeshInsideOutside) {
  const auto box = Box(Vec3d(0, 0, 0), Vec3d(1, 2, 3));
  EXPECT_NEAR(WindingNumberBrute(box.v, box.f, Vec3d(0.5, 1, 1.5)), 1.0, 1e-12);
  EXPECT_NEAR(WindingNumberBrute(box.v, box.f, Vec3d(2, 1, 1.5)), 0.0, 1e-12);
  const FastWindingNumber fast(box.v, box.f);
  EXPECT_NEAR(fast.Precise(Vec3d(0.5, 1, 1.5)), 1.0, 1e-9);
  EXPECT_NEAR(fast.Precise(Vec3d(-3, 1, 1.5)), 0.0, 1e-2);
}

TEST(Winding, FastMatchesBruteOnClosedAndOpenMeshes) {
  auto sphere = Icosphere(1.0, Vec3d(0.1, -0.2, 0.3), 3);  // 1280 faces
  // Open: drop every face with a vertex above z = 0.8 (a hole at the top).
  std::vector<int> keep;
  for (int i = 0; i < sphere.f.rows(); ++i) {
    bool top = false;
    for (int k = 0; k < 3; ++k) top |= sphere.v(sphere.f(i, k), 2) > 0.8;
    if (!top) keep.push_back(i);
  }
  MatX3i open_faces(keep.size(), 3);
  for (size_t i = 0; i < keep.size(); ++i) open_faces.row(i) = sphere.f.row(keep[i]);
  const MatX3d queries = RandomPoints(400, 11, 1.6);
  for (const MatX3i* faces : {&sphere.f, &open_faces}) {
    const FastWindingNumber fast(sphere.v, *faces);
    double max_coarse = 0, max_precise = 0;
    for (int i = 0; i < queries.rows(); ++i) {
      const Vec3d q = queries.row(i);
      const double exact = WindingNumberBrute(sphere.v, *faces, q);
      max_coarse = std::max(max_coarse, std::abs(fast.Coarse(q) - exact));
      max_precise = std::max(max_precise, std::abs(fast.Precise(q) - exact));
      double w;
      EXPECT_EQ(fast.Classify(q, &w), std::abs(exact) >= 0.5) << exact;
    }
    EXPECT_LT(max_coarse, 0.1);
    EXPECT_LT(max_precise, 2e-3);
  }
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

TEST(Umeyama, RecoversRandomSimilarityExactly) {
  for (uint64_t seed = 0; seed < 10; ++seed) {
    const MatX3d x = RandomPoints(50, 100 + seed);
    const Similarity truth = RandomSimilarity(seed);
    const MatX3d y = truth.Apply(x);
    const Similarity fit = Umeyama(x, y, AlignMode::kSim3);
    EXPECT_NEAR(fit.scale, truth.scale, 1e-10);
    EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-10);
    EXPECT_LT((fit.translation - truth.translation).norm(), 1e-9);
    EXPECT_LT(ProcrustesAlignedError(x, y), 1e-8);  // mm
    const Similarity rigid = Umeyama(x, y, AlignMode::kSe3);
    EXPECT_EQ(rigid.scale, 1.0);
    EXPECT_NEAR(std::abs(rigid.rotation.determinant()), 1.0, 1e-12);
  }
  EXPECT_THROW(Umeyama(RandomPoints(2, 1), RandomPoints(2, 2), AlignMode::kSim3), ValueError);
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

TEST(Icp, RecoversSimilarityOfASampleSet) {
  const auto m = Icosphere(0.3, Vec3d(0, 0, 0), 2);
  // An asymmetric shape: sphere stretched along x and shifted bumps.
  MatX3d v = m.v;
  for (int i = 0; i < v.rows(); ++i) {
    v(i, 0) *= 2.0;
    if (v(i, 2) > 0.2) v(i, 1) += 0.1;
  }
  const MatX3d gt = SampleSurface(v, m.f, 3000, 1);
  Similarity truth;
  truth.scale = 0.6;
  truth.rotation = Eigen::AngleAxisd(0.3, Vec3d(0.2, 0.5, 1).normalized()).toRotationMatrix();
  truth.translation = Vec3d(0.5, -0.2, 1.0);
  // pred = truth⁻¹(gt): then the ICP must find `truth`.
  MatX3d pred(gt.rows(), 3);
  for (int i = 0; i < gt.rows(); ++i)
    pred.row(i) = (truth.rotation.transpose() * (gt.row(i).transpose() - truth.translation) / truth.scale).transpose();
  const auto r = AlignSimilarityIcp(pred, gt);
  EXPECT_LT(r.residual, 1e-6);
  EXPECT_NEAR(r.transform.scale, truth.scale, 1e-6);
  EXPECT_LT((r.transform.rotation - truth.rotation).norm(), 1e-5);
  EXPECT_EQ(CubeRotations().size(), 24u);
}

}  // namespace
}  // namespace paw4d::eval
