// The Chamfer floor of a perfect prediction (docs/metrics.md, "The floor of a perfect
// prediction"): independent samples of one surface are ≈ ½·√(A/N) apart.
#include <gtest/gtest.h>

#include <cmath>

#include "eval/chamfer.h"
#include "geometry/sampling.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::eval {
namespace {

TEST(ChamferFloor, PerfectPredictionScoresHalfRootAreaOverSamples) {
  const double r = 0.25;
  const testing::TriMesh sphere = testing::Icosphere(r, Vec3d(0, 0, 0.3), 5);
  const double area = 4 * M_PI * r * r;
  auto floor_at = [&](int n) {
    const MatX3d a = geometry::SampleSurface(sphere.v, sphere.f, n, DeriveSeed(0, "floor", 0, 0));
    const MatX3d b = geometry::SampleSurface(sphere.v, sphere.f, n, DeriveSeed(0, "floor", 0, 1));
    return ChamferFromSamples(a, b, {0.01}).chamfer;
  };
  const double at_10k = floor_at(10000), at_40k = floor_at(40000);
  EXPECT_NEAR(at_10k, 0.5 * std::sqrt(area / 10000), 0.1 * 0.5 * std::sqrt(area / 10000));
  EXPECT_NEAR(at_40k / at_10k, 0.5, 0.05);
}

}  // namespace
}  // namespace paw4d::eval
