// The implicit-modelling kit: SDF primitives and unions (geometry/sdf.h), OpenVDB level-set
// meshing and CGAL simplification (geometry/meshing.h).
#include <gtest/gtest.h>

#include <cmath>

#include <tbb/global_control.h>

#include "core/errors.h"
#include "core/mesh.h"
#include "geometry/mesh_checks.h"
#include "geometry/meshing.h"
#include "geometry/sdf.h"

namespace paw4d::geometry {
namespace {

double SignedVolume(const Mesh& m) {
  double volume = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    volume += m.vertices.row(m.faces(f, 0)).dot(m.vertices.row(m.faces(f, 1)).cross(m.vertices.row(m.faces(f, 2)))) / 6;
  return volume;
}

ImplicitMeshOptions BoxOptions(double voxel, double half_extent) {
  ImplicitMeshOptions o;
  o.voxel_size = voxel;
  o.lo = Vec3d::Constant(-half_extent);
  o.hi = Vec3d::Constant(half_extent);
  return o;
}

TEST(Sdf, RoundConeDistanceIsExact) {
  const Vec3d a(0, 0, 0), b(1, 0, 0);
  // Equal radii: a capsule, distance = |p − closest point on the segment| − r.
  for (const Vec3d& p : {Vec3d(0.5, 0.7, 0), Vec3d(-0.5, 0, 0.1), Vec3d(1.3, 0.2, -0.4), Vec3d(0.2, 0.05, 0)}) {
    const double t = std::clamp(p.x(), 0.0, 1.0);
    EXPECT_NEAR(RoundConeDistance(p, a, b, 0.25, 0.25), (p - Vec3d(t, 0, 0)).norm() - 0.25, 1e-12);
  }
  // Unequal radii: the poles lie on the surface, the axis inside, far points at the sphere distance.
  EXPECT_NEAR(RoundConeDistance(Vec3d(-0.4, 0, 0), a, b, 0.4, 0.1), 0.0, 1e-12);
  EXPECT_NEAR(RoundConeDistance(Vec3d(1.1, 0, 0), a, b, 0.4, 0.1), 0.0, 1e-12);
  EXPECT_LT(RoundConeDistance(Vec3d(0.5, 0, 0), a, b, 0.4, 0.1), 0.0);
  EXPECT_NEAR(RoundConeDistance(Vec3d(0, 2, 0), a, b, 0.4, 0.1), 1.6, 1e-12);
  // The side is the common tangent of the spheres: the tangent point of the big sphere at angle
  // asin((ra − rb)/L) from the axis normal lies on the surface.
  const double s = (0.4 - 0.1) / 1.0;
  const Vec3d tangent = 0.4 * Vec3d(s, std::sqrt(1 - s * s), 0);
  EXPECT_NEAR(RoundConeDistance(tangent, a, b, 0.4, 0.1), 0.0, 1e-12);
  // Degenerate: coincident ends, or one sphere inside the other → the larger sphere.
  EXPECT_NEAR(RoundConeDistance(Vec3d(0, 0.7, 0), a, a, 0.3, 0.5), 0.2, 1e-12);
  EXPECT_NEAR(RoundConeDistance(Vec3d(0, 0.7, 0), a, Vec3d(0.1, 0, 0), 0.5, 0.1), 0.2, 1e-12);
}

TEST(Sdf, EllipsoidSmoothMinAndSquash) {
  const Vec3d r(0.3, 0.2, 0.1);
  for (int axis = 0; axis < 3; ++axis) {
    Vec3d p = Vec3d::Zero();
    p[axis] = r[axis];
    EXPECT_NEAR(EllipsoidDistance(p, r), 0.0, 1e-12);
    p[axis] = 2 * r[axis];
    EXPECT_GT(EllipsoidDistance(p, r), 0.0);
  }
  EXPECT_LT(EllipsoidDistance(Vec3d::Zero(), r), 0.0);
  // Smooth minimum: min(a, b) when |a − b| ≥ k, below both otherwise.
  EXPECT_EQ(SmoothMin(0.3, 0.5, 0.2), 0.3);
  EXPECT_EQ(SmoothMin(0.3, 0.5, 0.0), 0.3);
  EXPECT_LT(SmoothMin(0.3, 0.35, 0.2), 0.3);
  // A sphere squashed by ½ along x is the ellipsoid with semi-axes (r/2, r, r); the value
  // scales by the squash (a bound, exact along the squashed axis).
  SdfPrimitive sphere = SdfPrimitive::RoundCone(Vec3d(1, 2, 3), Vec3d(1, 2, 3), 0.4, 0.4, 0, 7);
  sphere.Squash(Vec3d(2, 0, 0), 0.5);
  EXPECT_NEAR(sphere.Eval(Vec3d(1.2, 2, 3)), 0.0, 1e-12);
  EXPECT_NEAR(sphere.Eval(Vec3d(1, 2.4, 3)), 0.0, 1e-12);
  EXPECT_NEAR(sphere.Eval(Vec3d(1.5, 2, 3)), 0.3, 1e-12);
  Vec3d lo, hi;
  sphere.Bounds(&lo, &hi);
  EXPECT_NEAR((lo - Vec3d(0.8, 1.6, 2.6)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((hi - Vec3d(1.2, 2.4, 3.4)).norm(), 0.0, 1e-12);
  // A rotated ellipsoid: its long axis along the rotation's first column.
  const Mat3d rot = FrameAlong(Vec3d(0, 1, 0), Vec3d(0, 0, 1));
  const SdfPrimitive e = SdfPrimitive::Ellipsoid(Vec3d::Zero(), r, 0, 1, rot);
  EXPECT_NEAR(e.Eval(Vec3d(0, 0.3, 0)), 0.0, 1e-12);
  EXPECT_NEAR(e.Eval(Vec3d(0, 0, 0.2)), 0.0, 1e-12);
}

TEST(Sdf, UnionCullingChangesNoValue) {
  SdfUnion u;
  u.Add(SdfPrimitive::RoundCone(Vec3d(0, 0, 0.3), Vec3d(0.5, 0, 0.35), 0.12, 0.08, 0.05, 0));
  u.Add(SdfPrimitive::Ellipsoid(Vec3d(0.55, 0, 0.45), Vec3d(0.1, 0.07, 0.06), 0.03, 1));
  u.Add(SdfPrimitive::RoundCone(Vec3d(0.4, 0.05, 0.3), Vec3d(0.42, 0.06, 0.0), 0.04, 0.03, 0.02, 2)
            .Squash(Vec3d(1, 0, 0), 0.6));
  u.Add(SdfPrimitive::Ellipsoid(Vec3d(-0.1, 0, 0.3), Vec3d(0.05, 0.2, 0.05), 0.0, 3));
  u.ClipBelow(0.0);
  for (int i = 0; i < 2000; ++i) {
    // A deterministic scatter over the bounds.
    const Vec3d p(-0.3 + 1.1 * std::fmod(i * 0.618034, 1.0), -0.3 + 0.6 * std::fmod(i * 0.414214, 1.0),
                  -0.1 + 0.7 * std::fmod(i * 0.732051, 1.0));
    double brute = std::numeric_limits<double>::infinity();
    for (const SdfPrimitive& prim : u.primitives()) brute = SmoothMin(brute, prim.Eval(p), prim.blend);
    brute = std::max(brute, -p.z());
    EXPECT_EQ(u.Eval(p), brute) << p.transpose();
  }
  EXPECT_EQ(u.NearestTag(Vec3d(0.56, 0, 0.46)), 1);
  EXPECT_EQ(u.NearestTag(Vec3d(0.1, 0, 0.3)), 0);
  // Scaling scales every value.
  SdfUnion big = u;
  big.Scale(2.0);
  EXPECT_NEAR(big.Eval(Vec3d(0.2, 0.1, 0.8)), 2 * u.Eval(Vec3d(0.1, 0.05, 0.4)), 1e-12);
}

TEST(Meshing, SphereIsClosedOutwardAndOnTheSurface) {
  const double r = 0.8, h = 0.05;
  const auto sphere = [&](const Vec3d& p) { return p.norm() - r; };
  const Mesh raw = PolygonizeLevelSet(sphere, BoxOptions(h, 1.0));
  const MeshReport report = ValidateMesh(raw);
  EXPECT_TRUE(report.watertight()) << report.Summary();
  EXPECT_EQ(raw.num_vertices() - raw.num_faces() / 2, 2);  // Euler characteristic of a sphere
  for (int v = 0; v < raw.num_vertices(); ++v) EXPECT_NEAR(raw.vertices.row(v).norm(), r, 0.05 * h);
  EXPECT_NEAR(SignedVolume(raw) / (4.0 / 3.0 * M_PI * r * r * r), 1.0, 0.01);
  const MeshCheckReport check = CheckMeshGeometry(raw.vertices, raw.faces);
  EXPECT_TRUE(check.clean()) << check.Summary();
  EXPECT_EQ(check.components, 1);
}

TEST(Meshing, TorusKeepsItsGenusThroughSimplification) {
  const auto torus = [](const Vec3d& p) { return Vec3d(std::hypot(p.x(), p.y()) - 0.6, p.z(), 0).norm() - 0.25; };
  ImplicitMeshOptions o = BoxOptions(0.02, 1.0);
  const Mesh raw = PolygonizeLevelSet(torus, o);
  ASSERT_GT(raw.num_vertices(), 3000);
  EXPECT_EQ(raw.num_vertices() - raw.num_faces() / 2, 0);  // genus 1
  o.target_vertices = 1500;
  o.max_edge_length = 0.12;
  const Mesh mesh = MeshImplicit(torus, o);
  EXPECT_EQ(mesh.num_vertices(), 1500);
  EXPECT_EQ(mesh.num_vertices() - mesh.num_faces() / 2, 0);
  const MeshCheckReport check = CheckMeshGeometry(mesh.vertices, mesh.faces);
  EXPECT_TRUE(check.clean()) << check.Summary();
  double longest = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      longest = std::max(longest, (mesh.vertices.row(mesh.faces(f, c)) - mesh.vertices.row(mesh.faces(f, (c + 1) % 3))).norm());
  EXPECT_LE(longest, 0.12 + 0.02);  // the bound holds at collapse time; projection moves ≤ 1 voxel
  // Projected onto the surface: |f| tiny at every vertex. Volume 2π² R r².
  for (int v = 0; v < mesh.num_vertices(); ++v) EXPECT_NEAR(torus(mesh.vertices.row(v).transpose()), 0.0, 1e-6);
  EXPECT_NEAR(SignedVolume(mesh) / (2 * M_PI * M_PI * 0.6 * 0.25 * 0.25), 1.0, 0.02);
}

TEST(Meshing, SameBytesForAnyThreadCount) {
  SdfUnion u;
  u.Add(SdfPrimitive::RoundCone(Vec3d(-0.3, 0, 0), Vec3d(0.3, 0.1, 0), 0.2, 0.1, 0.0, 0));
  u.Add(SdfPrimitive::Ellipsoid(Vec3d(0.35, 0.1, 0.1), Vec3d(0.15, 0.1, 0.2), 0.08, 1));
  ImplicitMeshOptions o;
  o.voxel_size = 0.01;
  u.Bounds(&o.lo, &o.hi, 0.05);
  o.target_vertices = 2000;
  o.relax_iterations = 2;
  const auto f = [&](const Vec3d& p) { return u.Eval(p); };
  Mesh serial;
  {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    serial = MeshImplicit(f, o);
  }
  const Mesh parallel = MeshImplicit(f, o);
  EXPECT_EQ(serial.vertices, parallel.vertices);  // bit-identical
  EXPECT_EQ(serial.faces, parallel.faces);
  EXPECT_EQ(serial.num_vertices(), 2000);
}

TEST(Meshing, BadOptionsAndInputsAreClearErrors) {
  const auto sphere = [](const Vec3d& p) { return p.norm() - 0.5; };
  ImplicitMeshOptions o = BoxOptions(0.0, 1.0);
  EXPECT_THROW(MeshImplicit(sphere, o), ValueError);
  o = BoxOptions(0.05, 1.0);
  o.hi.x() = o.lo.x();
  EXPECT_THROW(MeshImplicit(sphere, o), ValueError);
  o = BoxOptions(0.05, 1.0);
  o.half_width = 1;
  EXPECT_THROW(MeshImplicit(sphere, o), ValueError);
  o = BoxOptions(1e-5, 1.0);
  EXPECT_THROW(MeshImplicit(sphere, o), ValueError);  // 2·10^5 voxels a side
  // Simplification needs a closed 2-manifold.
  Mesh open = PolygonizeLevelSet(sphere, BoxOptions(0.05, 1.0));
  open.faces.conservativeResize(open.num_faces() - 1, 3);
  EXPECT_THROW(SimplifyMesh(open, 100), ValueError);
  EXPECT_THROW(SimplifyMesh(open, 2), ValueError);
}

}  // namespace
}  // namespace paw4d::geometry
