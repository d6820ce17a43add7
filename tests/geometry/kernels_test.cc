// Geometry kernels against analytic values and brute-force references: kd-tree, surface
// sampling, winding numbers, Umeyama, similarity ICP.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"
#include "geometry/icp.h"
#include "geometry/kdtree.h"
#include "geometry/sampling.h"
#include "geometry/similarity.h"
#include "geometry/winding.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::geometry {
namespace {

using eval::testing::Box;
using eval::testing::Icosphere;
using eval::testing::RandomPoints;
using eval::testing::RandomSimilarity;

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

TEST(Umeyama, RecoversRandomSimilarityExactly) {
  for (uint64_t seed = 0; seed < 10; ++seed) {
    const MatX3d x = RandomPoints(50, 100 + seed);
    const Similarity truth = RandomSimilarity(seed);
    const MatX3d y = truth.Apply(x);
    const Similarity fit = Umeyama(x, y, AlignMode::kSim3);
    EXPECT_NEAR(fit.scale, truth.scale, 1e-10);
    EXPECT_LT((fit.rotation - truth.rotation).norm(), 1e-10);
    EXPECT_LT((fit.translation - truth.translation).norm(), 1e-9);
    const Similarity rigid = Umeyama(x, y, AlignMode::kSe3);
    EXPECT_EQ(rigid.scale, 1.0);
    EXPECT_NEAR(std::abs(rigid.rotation.determinant()), 1.0, 1e-12);
  }
  EXPECT_THROW(Umeyama(RandomPoints(2, 1), RandomPoints(2, 2), AlignMode::kSim3), ValueError);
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
}  // namespace paw4d::geometry
