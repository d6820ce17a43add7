// Implicit surface → closed mesh: OpenVDB narrow-band level set and volumeToMesh, CGAL edge
// collapse, relaxation onto the level set. See geometry/meshing.h.
#include "geometry/meshing.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <vector>

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Bounded_normal_change_filter.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/option_checks.h"
#include "geometry/sdf.h"

namespace paw4d::geometry {
namespace {

void InitOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Lattice of the sampled box: voxel (i, j, k) sits at lo + h (i, j, k).
struct BoxLattice {
  Vec3d lo;
  double h;
  int n[3];
  Vec3d At(int i, int j, int k) const { return lo + h * Vec3d(i, j, k); }
};

BoxLattice MakeLattice(const ImplicitMeshOptions& o) {
  BoxLattice l{o.lo, o.voxel_size, {0, 0, 0}};
  int64_t total = 1;
  for (int a = 0; a < 3; ++a) {
    l.n[a] = static_cast<int>(std::ceil((o.hi[a] - o.lo[a]) / o.voxel_size)) + 1;
    total *= l.n[a];
  }
  PAW4D_CHECK_VALUE(total < (int64_t{1} << 31), "meshing: {}×{}×{} voxels of {} m are too many (hint: a larger voxel)",
                    l.n[0], l.n[1], l.n[2], o.voxel_size);
  return l;
}

// Narrow-band level set of `field`. The box is cut into the 8³ blocks of OpenVDB's leaf nodes;
// a block whose centre value exceeds twice its half-diagonal plus the band (a Lipschitz bound
// with a safety factor of 2 for the bound-type primitives) has no voxel in the band and is
// skipped; the others are evaluated voxel by voxel (in parallel, one task per block) and their
// band voxels written serially in block order. The signed flood fill then marks every voxel and
// tile off the band as inside (−band) or outside (+band).
openvdb::FloatGrid::Ptr SampleNarrowBand(const ScalarField& field, const BoxLattice& lattice, double half_width) {
  constexpr int kBlock = 8;
  const double h = lattice.h, band = half_width * h;
  int nb[3];
  for (int a = 0; a < 3; ++a) nb[a] = (lattice.n[a] + kBlock - 1) / kBlock;
  const int64_t blocks = static_cast<int64_t>(nb[0]) * nb[1] * nb[2];
  const double far = 2.0 * (0.5 * std::sqrt(3.0) * (kBlock - 1) * h) + band + 2.0 * h;
  std::vector<std::vector<float>> values(blocks);
  tbb::parallel_for(int64_t{0}, blocks, [&](int64_t b) {
    const int bi = static_cast<int>(b % nb[0]), bj = static_cast<int>((b / nb[0]) % nb[1]),
              bk = static_cast<int>(b / (static_cast<int64_t>(nb[0]) * nb[1]));
    const Vec3d centre = lattice.lo + h * (Vec3d(bi, bj, bk) * kBlock + Vec3d::Constant(0.5 * (kBlock - 1)));
    if (std::abs(field(centre)) > far) return;
    std::vector<float>& block = values[b];
    block.assign(kBlock * kBlock * kBlock, static_cast<float>(band));
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x) {
          const int i = bi * kBlock + x, j = bj * kBlock + y, k = bk * kBlock + z;
          if (i >= lattice.n[0] || j >= lattice.n[1] || k >= lattice.n[2]) continue;
          block[x + kBlock * (y + kBlock * z)] = static_cast<float>(field(lattice.At(i, j, k)));
        }
  });
  openvdb::FloatGrid::Ptr grid = openvdb::FloatGrid::create(static_cast<float>(band));
  openvdb::math::Transform::Ptr transform = openvdb::math::Transform::createLinearTransform(h);
  transform->postTranslate(openvdb::Vec3d(lattice.lo.x(), lattice.lo.y(), lattice.lo.z()));
  grid->setTransform(transform);
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  openvdb::FloatGrid::Accessor access = grid->getAccessor();
  for (int64_t b = 0; b < blocks; ++b) {
    if (values[b].empty()) continue;
    const int bi = static_cast<int>(b % nb[0]), bj = static_cast<int>((b / nb[0]) % nb[1]),
              bk = static_cast<int>(b / (static_cast<int64_t>(nb[0]) * nb[1]));
    for (int z = 0; z < kBlock; ++z)
      for (int y = 0; y < kBlock; ++y)
        for (int x = 0; x < kBlock; ++x) {
          const float v = values[b][x + kBlock * (y + kBlock * z)];
          if (std::abs(v) < band) access.setValue(openvdb::Coord(bi * kBlock + x, bj * kBlock + y, bk * kBlock + z), v);
        }
    std::vector<float>().swap(values[b]);
  }
  openvdb::tools::signedFloodFill(grid->tree());
  return grid;
}

double SignedVolume(const MatX3d& v, const MatX3i& f) {
  double volume = 0;
  for (Eigen::Index t = 0; t < f.rows(); ++t)
    volume += v.row(f(t, 0)).dot(v.row(f(t, 1)).cross(v.row(f(t, 2)))) / 6.0;
  return volume;
}


// ---- CGAL edge collapse -------------------------------------------------------------------

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace SMS = CGAL::Surface_mesh_simplification;

// Refuses a collapse whose placed vertex would be farther than `max_length` from a vertex of
// the collapsed edge's link (the new edges' far ends).
class MaxEdgeLengthFilter {
 public:
  explicit MaxEdgeLengthFilter(double max_length) : max_squared_(max_length * max_length) {}
  template <typename Profile>
  boost::optional<typename Profile::Point> operator()(const Profile& profile,
                                                      boost::optional<typename Profile::Point> op) const {
    if (!op || max_squared_ <= 0) return op;
    for (const auto v : profile.link())
      if (CGAL::squared_distance(*op, get(profile.vertex_point_map(), v)) > max_squared_) return boost::none;
    return op;
  }

 private:
  double max_squared_;
};

}  // namespace

std::vector<std::vector<int>> VertexNeighbours(const MatX3i& faces, int num_vertices) {
  std::vector<std::vector<int>> n(num_vertices);
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      n[faces(f, c)].push_back(faces(f, (c + 1) % 3));
      n[faces(f, (c + 1) % 3)].push_back(faces(f, c));
    }
  for (auto& l : n) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  return n;
}

void ImplicitMeshOptions::Check() const {
  RequirePositive("ImplicitMeshOptions.voxel_size", voxel_size);
  Require(lo.allFinite() && hi.allFinite() && (hi - lo).minCoeff() > 0,
          fmt::format("ImplicitMeshOptions: the box must have lo < hi on every axis (got lo ({}, {}, {}), hi ({}, {}, {}))",
                      lo.x(), lo.y(), lo.z(), hi.x(), hi.y(), hi.z()));
  RequireAtLeast("ImplicitMeshOptions.half_width (voxels)", half_width, 2.0);
  RequireAtLeast("ImplicitMeshOptions.target_vertices", target_vertices, 0, "0 = no simplification");
  RequireAtLeast("ImplicitMeshOptions.max_edge_length", max_edge_length, 0.0, "0 = no bound");
  RequireAtLeast("ImplicitMeshOptions.relax_iterations", relax_iterations, 0);
  RequireAtLeast("ImplicitMeshOptions.relax_lambda", relax_lambda, 0.0);
  RequireAtLeast("ImplicitMeshOptions.newton_steps", newton_steps, 0);
  RequireAtLeast("ImplicitMeshOptions.gradient_step", gradient_step, 0.0, "0 = voxel / 4");
  RequireAtLeast("ImplicitMeshOptions.max_projection", max_projection, 0.0, "0 = one voxel");
}

Mesh PolygonizeLevelSet(const ScalarField& field, const ImplicitMeshOptions& options) {
  options.Check();
  InitOpenVdb();
  const BoxLattice lattice = MakeLattice(options);
  const openvdb::FloatGrid::Ptr grid = SampleNarrowBand(field, lattice, options.half_width);
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, triangles, quads, /*isovalue=*/0.0, /*adaptivity=*/0.0);
  Mesh mesh;
  mesh.vertices.resize(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t v = 0; v < points.size(); ++v)
    mesh.vertices.row(static_cast<Eigen::Index>(v)) = Vec3d(points[v].x(), points[v].y(), points[v].z()).transpose();
  mesh.faces.resize(static_cast<Eigen::Index>(triangles.size() + 2 * quads.size()), 3);
  Eigen::Index f = 0;
  for (const openvdb::Vec3I& t : triangles) mesh.faces.row(f++) << t[0], t[1], t[2];
  for (const openvdb::Vec4I& q : quads) {
    // Split along the shorter diagonal (0–2 on ties): better-shaped triangles.
    const double d02 = (mesh.vertices.row(q[0]) - mesh.vertices.row(q[2])).squaredNorm();
    const double d13 = (mesh.vertices.row(q[1]) - mesh.vertices.row(q[3])).squaredNorm();
    if (d02 <= d13) {
      mesh.faces.row(f++) << q[0], q[1], q[2];
      mesh.faces.row(f++) << q[0], q[2], q[3];
    } else {
      mesh.faces.row(f++) << q[0], q[1], q[3];
      mesh.faces.row(f++) << q[1], q[2], q[3];
    }
  }
  // Counter-clockwise seen from outside: positive enclosed volume.
  if (SignedVolume(mesh.vertices, mesh.faces) < 0) mesh.faces.col(1).swap(mesh.faces.col(2));
  return mesh;
}

Mesh SimplifyMesh(const Mesh& mesh, int target_vertices, double max_edge_length) {
  PAW4D_CHECK_VALUE(target_vertices >= 4, "simplification: target vertex count must be at least 4, got {}",
                    target_vertices);
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> ids(mesh.num_vertices());
  for (int v = 0; v < mesh.num_vertices(); ++v)
    ids[v] = sm.add_vertex(Kernel::Point_3(mesh.vertices(v, 0), mesh.vertices(v, 1), mesh.vertices(v, 2)));
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto face = sm.add_face(ids[mesh.faces(f, 0)], ids[mesh.faces(f, 1)], ids[mesh.faces(f, 2)]);
    PAW4D_CHECK_VALUE(face != SurfaceMesh::null_face(),
                      "simplification: face {} makes the mesh non-manifold (the input must be a 2-manifold)", f);
  }
  PAW4D_CHECK_VALUE(CGAL::is_closed(sm), "simplification: the mesh has a boundary (the input must be closed)");
  // Closed triangle mesh: E = 3 (V − χ), χ = V − E + F of the input (kept by every collapse).
  const int64_t chi = static_cast<int64_t>(sm.number_of_vertices()) - static_cast<int64_t>(sm.number_of_edges()) +
                      static_cast<int64_t>(sm.number_of_faces());
  const int64_t target_edges = 3 * (target_vertices - chi);
  if (static_cast<int64_t>(sm.number_of_edges()) > target_edges) {
    // Count_stop_predicate stops once fewer than its threshold remain: threshold + 1.
    SMS::Count_stop_predicate<SurfaceMesh> stop(static_cast<std::size_t>(std::max<int64_t>(target_edges + 1, 0)));
    SMS::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel> quadrics(sm);
    const SMS::Bounded_normal_change_filter<MaxEdgeLengthFilter> filter{MaxEdgeLengthFilter(max_edge_length)};
    SMS::edge_collapse(sm, stop,
                       CGAL::parameters::get_cost(quadrics.get_cost()).get_placement(quadrics.get_placement()).filter(filter));
    sm.collect_garbage();
  }
  Mesh out;
  out.vertices.resize(static_cast<Eigen::Index>(sm.number_of_vertices()), 3);
  for (const auto v : sm.vertices()) {
    const Kernel::Point_3& p = sm.point(v);
    out.vertices.row(static_cast<Eigen::Index>(v.idx())) << p.x(), p.y(), p.z();
  }
  out.faces.resize(static_cast<Eigen::Index>(sm.number_of_faces()), 3);
  for (const auto f : sm.faces()) {
    int c = 0;
    for (const auto v : CGAL::vertices_around_face(sm.halfedge(f), sm))
      out.faces(static_cast<Eigen::Index>(f.idx()), c++) = static_cast<int>(v.idx());
  }
  return out;
}

void RelaxOntoLevelSet(Mesh* mesh, const ScalarField& field, const ImplicitMeshOptions& options) {
  const double h = options.voxel_size;
  const double step = options.gradient_step > 0 ? options.gradient_step : 0.25 * h;
  const double max_move = options.max_projection > 0 ? options.max_projection : h;
  const Eigen::Index nv = mesh->vertices.rows();
  auto gradient = [&](const Vec3d& p) { return CentralDifferenceGradient(field, p, step); };
  // Newton steps along the numeric gradient, the total move clamped to max_move.
  auto project = [&](const Vec3d& start) {
    Vec3d p = start;
    for (int it = 0; it < options.newton_steps; ++it) {
      const double f = field(p);
      const Vec3d g = gradient(p);
      const double g2 = g.squaredNorm();
      if (g2 < 1e-12) break;
      p -= f * g / g2;
    }
    if ((p - start).norm() > max_move) p = start + max_move * (p - start).normalized();
    return p;
  };
  const std::vector<std::vector<int>> nbrs = VertexNeighbours(mesh->faces, static_cast<int>(nv));
  const int passes = std::max(1, options.relax_iterations);
  for (int pass = 0; pass < passes; ++pass) {
    const bool relax = options.relax_iterations > 0;
    const MatX3d normals = relax ? ComputeVertexNormals(mesh->vertices, mesh->faces) : MatX3d();
    MatX3d next = mesh->vertices;
    tbb::parallel_for(Eigen::Index{0}, nv, [&](Eigen::Index v) {
      Vec3d p = mesh->vertices.row(v).transpose();
      if (relax && !nbrs[v].empty()) {
        Vec3d c = Vec3d::Zero();
        for (int n : nbrs[v]) c += mesh->vertices.row(n).transpose();
        c /= static_cast<double>(nbrs[v].size());
        Vec3d d = c - p;
        const Vec3d n = normals.row(v).transpose();
        d -= n * n.dot(d);
        p += options.relax_lambda * d;
      }
      next.row(v) = project(p).transpose();
    });
    mesh->vertices = next;
  }
}

Mesh MeshImplicit(const ScalarField& field, const ImplicitMeshOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  auto seconds = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  Mesh mesh = PolygonizeLevelSet(field, options);
  LogDebug("MeshImplicit: OpenVDB mesh {} vertices, {} faces ({:.2f} s)", mesh.num_vertices(), mesh.num_faces(),
           seconds());
  if (options.target_vertices > 0 && mesh.num_vertices() > options.target_vertices) {
    mesh = SimplifyMesh(mesh, options.target_vertices, options.max_edge_length);
    LogDebug("MeshImplicit: CGAL simplification to {} vertices ({:.2f} s)", mesh.num_vertices(), seconds());
  }
  RelaxOntoLevelSet(&mesh, field, options);
  LogDebug("MeshImplicit: relaxed onto the level set ({:.2f} s)", seconds());
  return mesh;
}

}  // namespace paw4d::geometry
