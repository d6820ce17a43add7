// PointGrid3 (exact nearest neighbours on a uniform grid) against brute force: random volumes,
// surface samples, flat and degenerate sets, far-away queries, ties; the surface sampler's
// face lookup and its portable uniform doubles.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/errors.h"
#include "geometry/kdtree.h"
#include "geometry/sampling.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::geometry {
namespace {

namespace testing = eval::testing;

MatX3d RandomPoints(int n, uint64_t seed, double scale, const Vec3d& offset = Vec3d::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  MatX3d p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng) + offset.x(), u(rng) + offset.y(), u(rng) + offset.z();
  return p;
}

// Brute-force index with the documented tie rule (lowest index among equal distances).
int BruteNearest(const MatX3d& targets, const Vec3d& q, double* d2_out) {
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (Eigen::Index j = 0; j < targets.rows(); ++j) {
    const double dx = targets(j, 0) - q.x(), dy = targets(j, 1) - q.y(), dz = targets(j, 2) - q.z();
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 < best_d2) best_d2 = d2, best = static_cast<int>(j);
  }
  *d2_out = best_d2;
  return best;
}

void ExpectMatchesBrute(const MatX3d& targets, const MatX3d& queries, const char* what) {
  const PointGrid3 grid(targets);
  ASSERT_EQ(grid.size(), targets.rows());
  const std::vector<double> batch = NearestSquaredDistances(queries, grid);
  const std::vector<double> brute = NearestSquaredDistancesBrute(queries, targets);
  ASSERT_EQ(batch.size(), brute.size());
  for (size_t i = 0; i < batch.size(); ++i) {
    double d2_brute, d2_grid;
    const int j_brute = BruteNearest(targets, queries.row(i).transpose(), &d2_brute);
    const int j_grid = grid.Nearest(queries.row(i).data(), &d2_grid);
    // Same formula ((dx² + dy²) + dz²) on the same doubles: identical, not merely close.
    ASSERT_EQ(batch[i], d2_brute) << what << " query " << i;
    ASSERT_EQ(d2_grid, d2_brute) << what << " query " << i;
    ASSERT_EQ(j_grid, j_brute) << what << " query " << i;
    // Eigen's brute force may sum the three squares in another order (without SIMD).
    ASSERT_NEAR(batch[i], brute[i], 1e-15 * std::max(1.0, brute[i])) << what << " query " << i;
  }
}

TEST(PointGrid, RandomVolumeMatchesBruteForce) {
  ExpectMatchesBrute(RandomPoints(5000, 1, 1.0), RandomPoints(700, 2, 1.5), "volume");
  // Queries far outside the grid and a small target set.
  ExpectMatchesBrute(RandomPoints(300, 3, 0.1), RandomPoints(200, 4, 10.0, Vec3d(30, -5, 2)), "far");
  ExpectMatchesBrute(RandomPoints(1, 5, 1.0), RandomPoints(50, 6, 2.0), "single point");
}

TEST(PointGrid, SurfaceSamplesMatchBruteForce) {
  const auto a = testing::Icosphere(0.5, Vec3d(0.1, 0, 0), 3), b = testing::Icosphere(0.45, Vec3d(0, 0.05, 0), 3);
  const MatX3d pa = SampleSurface(a.v, a.f, 4000, 1), pb = SampleSurface(b.v, b.f, 3000, 2);
  ExpectMatchesBrute(pa, pb, "sphere a<-b");
  ExpectMatchesBrute(pb, pa, "sphere b<-a");
}

TEST(PointGrid, FlatDegenerateAndTiedSets) {
  // A flat square (one grid layer), a line, coincident points (one cell) and a lattice whose
  // lattice-centre queries are equidistant from several points (ties → lowest index).
  MatX3d flat = RandomPoints(2000, 7, 1.0);
  flat.col(2).setConstant(0.25);
  ExpectMatchesBrute(flat, RandomPoints(300, 8, 1.2), "flat");
  MatX3d line = RandomPoints(500, 9, 1.0);
  line.col(1).setZero();
  line.col(2).setZero();
  ExpectMatchesBrute(line, RandomPoints(200, 10, 1.2), "line");
  MatX3d same(40, 3);
  same.setConstant(0.25);
  ExpectMatchesBrute(same, RandomPoints(20, 11, 1.0), "coincident");
  MatX3d lattice(1000, 3), centres(729, 3);
  for (int i = 0; i < 1000; ++i) lattice.row(i) << i % 10, (i / 10) % 10, i / 100;
  for (int i = 0; i < 729; ++i) centres.row(i) << i % 9 + 0.5, (i / 9) % 9 + 0.5, i / 81 + 0.5;
  ExpectMatchesBrute(lattice, centres, "lattice ties");
  ExpectMatchesBrute(lattice, lattice, "self");
}

// The sampler of protocol 1.0.0 as first written: std::upper_bound per sample and
// std::uniform_real_distribution. With libstdc++ (the reference build), the guide-table lookup
// and the written-out uniform doubles must give bit-identical samples for the same seed.
MatX3d SampleSurfaceBinarySearch(const MatX3d& vertices, const MatX3i& faces, int count, uint64_t seed) {
  const Eigen::Index nf = faces.rows();
  std::vector<double> cdf(nf);
  double total = 0;
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    total += 0.5 * (b - a).cross(c - a).norm();
    cdf[f] = total;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  MatX3d out(count, 3);
  for (int i = 0; i < count; ++i) {
    const double r = uniform(rng) * total;
    Eigen::Index f = std::upper_bound(cdf.begin(), cdf.end(), r) - cdf.begin();
    if (f >= nf) f = nf - 1;
    double r1 = std::sqrt(uniform(rng)), r2 = uniform(rng);
    const Vec3d a = vertices.row(faces(f, 0)), b = vertices.row(faces(f, 1)), c = vertices.row(faces(f, 2));
    out.row(i) = (1 - r1) * a + r1 * (1 - r2) * b + r1 * r2 * c;
  }
  return out;
}

#if defined(__GLIBCXX__)
TEST(SampleSurface, GuideTableAndPortableUniformsGiveTheFirstSamples) {
  // A sphere, and a mesh of wildly different face areas (tiny slivers next to a huge face, and
  // zero-area faces that must never be drawn).
  const auto sphere = testing::Icosphere(0.3, Vec3d(0.2, 0.1, 0), 3);
  MatX3d v(7, 3);
  v << 0, 0, 0, 100, 0, 0, 0, 100, 0, 1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4, 2e-4, 0, 0;
  MatX3i f(5, 3);
  f << 0, 3, 4, 0, 3, 3, 0, 1, 2, 0, 4, 5, 3, 6, 6;
  for (uint64_t seed : {1ull, 2ull, 99ull}) {
    EXPECT_EQ(SampleSurface(sphere.v, sphere.f, 20000, seed), SampleSurfaceBinarySearch(sphere.v, sphere.f, 20000, seed));
    EXPECT_EQ(SampleSurface(v, f, 20000, seed), SampleSurfaceBinarySearch(v, f, 20000, seed));
  }
}
#endif

TEST(SampleSurface, SameSamplesOnEveryPlatform) {
  // Pinned from the reference build (libstdc++, x86-64): the engine is std::mt19937_64 and the
  // uniforms are written out, so every standard library must reproduce these doubles exactly.
  MatX3d v(3, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  const MatX3i f = (MatX3i(1, 3) << 0, 1, 2).finished();
  const MatX3d s = SampleSurface(v, f, 2, 7);
  const MatX3d expected = (MatX3d(2, 3) << 0x1.b847a868e4485p-1, 0x1.d4943df9582abp-4, 0.0,  //
                           0x1.6bad6abdf7108p-2, 0x1.5345068367535p-6, 0.0)
                              .finished();
  EXPECT_EQ(s, expected);
}

TEST(PointGrid, RejectsNonFiniteAndEmptyQueries) {
  MatX3d bad = RandomPoints(10, 12, 1.0);
  bad(3, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(PointGrid3{bad}, ValueError);
  const PointGrid3 empty{MatX3d(0, 3)};
  EXPECT_EQ(empty.size(), 0);
  EXPECT_THROW(NearestSquaredDistances(RandomPoints(3, 13, 1.0), empty), Error);
  EXPECT_TRUE(NearestSquaredDistances(MatX3d(0, 3), PointGrid3(RandomPoints(3, 14, 1.0))).empty());
}

}  // namespace
}  // namespace paw4d::geometry
