// Check() of the geometry kernels' option structs (IcpOptions, MeshCheckOptions,
// ImplicitMeshOptions): defaults pass, a bad value throws one ValueError naming the field, and
// the kernels check before they use the options.
#include <gtest/gtest.h>

#include <limits>

#include "core/errors.h"
#include "geometry/icp.h"
#include "geometry/mesh_checks.h"
#include "geometry/meshing.h"
#include "tests/test_util.h"

namespace paw4d::geometry {
namespace {

using paw4d::testing::ExpectError;

TEST(GeometryOptionChecks, IcpOptions) {
  EXPECT_NO_THROW(IcpOptions{}.Check());
  IcpOptions o;
  o.coarse_points = 2;
  ExpectError<ValueError>([&] { o.Check(); }, "IcpOptions.coarse_points must be >= 3 (got 2)");
  o = {};
  o.fine_iterations = -1;
  ExpectError<ValueError>([&] { o.Check(); }, "IcpOptions.fine_iterations must be >= 0 (got -1)");
  o = {};
  o.coarse_iterations = -4;
  const MatX3d points = MatX3d::Random(20, 3);
  ExpectError<ValueError>([&] { AlignSimilarityIcp(points, points, o); }, "IcpOptions.coarse_iterations");
}

TEST(GeometryOptionChecks, MeshCheckOptions) {
  EXPECT_NO_THROW(MeshCheckOptions{}.Check());
  EXPECT_NO_THROW(MeshCheckOptions{0}.Check());  // 0 = always test self-intersections
  MeshCheckOptions o{-1};
  ExpectError<ValueError>([&] { o.Check(); }, "MeshCheckOptions.max_faces_for_intersections must be >= 0 (got -1)");
  MatX3d v(3, 3);
  v << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  MatX3i f(1, 3);
  f << 0, 1, 2;
  ExpectError<ValueError>([&] { CheckMeshGeometry(v, f, o); }, "max_faces_for_intersections");
}

TEST(GeometryOptionChecks, ImplicitMeshOptions) {
  ImplicitMeshOptions o;
  // voxel_size and the box have no usable default: the caller sets them.
  ExpectError<ValueError>([&] { o.Check(); }, "ImplicitMeshOptions.voxel_size must be finite and > 0 (got 0)");
  o.voxel_size = 0.05;
  ExpectError<ValueError>([&] { o.Check(); }, "ImplicitMeshOptions: the box must have lo < hi");
  o.lo = Vec3d::Constant(-1);
  o.hi = Vec3d::Constant(1);
  EXPECT_NO_THROW(o.Check());
  o.half_width = 1.5;
  ExpectError<ValueError>([&] { o.Check(); }, "ImplicitMeshOptions.half_width (voxels) must be >= 2 (got 1.5)");
  o.half_width = 3;
  o.relax_lambda = std::numeric_limits<double>::quiet_NaN();
  ExpectError<ValueError>([&] { o.Check(); }, "ImplicitMeshOptions.relax_lambda");
  o.relax_lambda = 0.5;
  o.newton_steps = -1;
  const auto sphere = [](const Vec3d& p) { return p.norm() - 0.5; };
  ExpectError<ValueError>([&] { MeshImplicit(sphere, o); }, "ImplicitMeshOptions.newton_steps must be >= 0 (got -1)");
}

}  // namespace
}  // namespace paw4d::geometry
