// The multi-frame reference shape (reconstruct/fused_shape.h).
#include "reconstruct/fused_shape.h"

#include <gtest/gtest.h>

#include <random>

#include "tests/reconstruct/test_model.h"

namespace paw4d::recon {
namespace {

model::ModelParams RandomPose(const model::ArticulatedModel& m, std::mt19937* rng, double angle) {
  std::uniform_real_distribution<double> u(-angle, angle);
  model::ModelParams p = model::ModelParams::Zero(m);
  for (int k = 0; k < m.num_joints(); ++k)
    for (int c = 0; c < 3; ++c) p.pose(k, c) = u(*rng);
  p.translation = Vec3d(u(*rng), u(*rng), u(*rng));
  p.scale = 1.3;
  return p;
}

// A point at vertex i plus a rest-frame offset δ (posed: x_i + A_i δ) lands exactly at the
// other pose's x_i + A'_i δ: the same rest offset skinned with the other pose (model::Forward
// with offsets is the independent reference); a point far from the body is dropped.
TEST(FusedShape, CarryPointsToPoseMovesPointsWithTheirNearestVertex) {
  const model::ArticulatedModel m = testing::ToyQuadruped();
  std::mt19937 rng(3);
  const model::ModelParams a = RandomPose(m, &rng, 0.5), b = RandomPose(m, &rng, 0.5);
  MatX3d offsets = MatX3d::Zero(m.num_vertices(), 3);
  std::normal_distribution<double> n(0, 2e-5);  // far below the vertex spacing (~1 cm)
  for (int i = 0; i < offsets.rows(); ++i) offsets.row(i) = Vec3d(n(rng), n(rng), n(rng)).transpose();
  model::ModelParams a_off = a, b_off = b;
  a_off.offsets = b_off.offsets = offsets;
  MatX3d points = model::Forward(m, a_off).vertices;
  const MatX3d expected = model::Forward(m, b_off).vertices;
  points.conservativeResize(points.rows() + 1, 3);
  points.row(points.rows() - 1) = model::Forward(m, a).vertices.row(0) + Vec3d(0, 0, 1.0).transpose();  // 1 m off
  int rejected = -1;
  const MatX3d carried = CarryPointsToPose(m, model::Forward(m, a), model::Forward(m, b), points, 0.05, &rejected);
  EXPECT_EQ(rejected, 1);
  ASSERT_EQ(carried.rows(), expected.rows());
  EXPECT_LT((carried - expected).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace paw4d::recon
