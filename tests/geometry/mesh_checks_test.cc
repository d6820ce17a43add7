// CGAL Polygon_mesh_processing checks (geometry/mesh_checks.h) on meshes with known defects.
#include <gtest/gtest.h>

#include "core/errors.h"
#include "geometry/mesh_checks.h"

namespace paw4d::geometry {
namespace {

// Regular octahedron of circumradius r around c, faces counter-clockwise seen from outside.
void Octahedron(const Vec3d& c, double r, MatX3d* v, MatX3i* f, int offset = 0) {
  const Eigen::Index v0 = v->rows(), f0 = f->rows();
  v->conservativeResize(v0 + 6, 3);
  f->conservativeResize(f0 + 8, 3);
  const Vec3d p[6] = {{r, 0, 0}, {-r, 0, 0}, {0, r, 0}, {0, -r, 0}, {0, 0, r}, {0, 0, -r}};
  for (int i = 0; i < 6; ++i) v->row(v0 + i) = (c + p[i]).transpose();
  const int t[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  for (int i = 0; i < 8; ++i) f->row(f0 + i) << t[i][0] + offset, t[i][1] + offset, t[i][2] + offset;
}

TEST(MeshChecks, CleanOctahedron) {
  MatX3d v(0, 3);
  MatX3i f(0, 3);
  Octahedron(Vec3d::Zero(), 1.0, &v, &f);
  const MeshCheckReport r = CheckMeshGeometry(v, f);
  EXPECT_TRUE(r.clean()) << r.Summary();
  EXPECT_EQ(r.components, 1);
  EXPECT_NEAR(r.volume, 4.0 / 3.0, 1e-12);  // two pyramids of base 2 and height 1
  EXPECT_EQ(r.Summary(), "closed manifold, outward, 0 self-intersections, 1 component, volume 1.33333");
}

TEST(MeshChecks, InwardOpenIntersectingNonManifoldDegenerate) {
  MatX3d v(0, 3);
  MatX3i f(0, 3);
  Octahedron(Vec3d::Zero(), 1.0, &v, &f);
  MatX3i inward = f;
  inward.col(1).swap(inward.col(2));
  const MeshCheckReport in = CheckMeshGeometry(v, inward);
  EXPECT_TRUE(in.closed);
  EXPECT_FALSE(in.outward);
  EXPECT_LT(in.volume, 0);
  EXPECT_FALSE(in.clean());

  const MatX3i open = f.topRows(7);
  const MeshCheckReport o = CheckMeshGeometry(v, open);
  EXPECT_TRUE(o.manifold);
  EXPECT_FALSE(o.closed);
  EXPECT_EQ(o.boundary_edges, 3);

  // Two overlapping octahedra: closed, manifold, two components that cut each other.
  MatX3d v2 = v;
  MatX3i f2 = f;
  Octahedron(Vec3d(0.5, 0.2, 0.1), 1.0, &v2, &f2, 6);
  const MeshCheckReport x = CheckMeshGeometry(v2, f2);
  EXPECT_TRUE(x.closed);
  EXPECT_EQ(x.components, 2);
  EXPECT_GT(x.self_intersections, 0);
  EXPECT_FALSE(x.clean());
  // Apart: clean again.
  MatX3d v3 = v;
  MatX3i f3 = f;
  Octahedron(Vec3d(3, 0, 0), 1.0, &v3, &f3, 6);
  EXPECT_TRUE(CheckMeshGeometry(v3, f3).clean());

  // A face used twice: an edge in more than two faces, not a polygon mesh.
  MatX3i doubled(f.rows() + 1, 3);
  doubled << f, f.row(0);
  const MeshCheckReport nm = CheckMeshGeometry(v, doubled);
  EXPECT_FALSE(nm.manifold);
  EXPECT_FALSE(nm.clean());

  // A zero-area face is counted and dropped.
  MatX3i degenerate(f.rows() + 1, 3);
  degenerate << f, 0, 0, 1;
  EXPECT_EQ(CheckMeshGeometry(v, degenerate).degenerate_faces, 1);

  MatX3i bad = f;
  bad(0, 0) = 99;
  EXPECT_THROW(CheckMeshGeometry(v, bad), ValueError);
}

}  // namespace
}  // namespace paw4d::geometry
