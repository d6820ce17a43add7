// CGAL Polygon_mesh_processing checks of a triangle mesh. See geometry/mesh_checks.h.
#include "geometry/mesh_checks.h"

#include <array>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/connected_components.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/orientation.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Surface_mesh.h>
#include <fmt/format.h>

#include "core/errors.h"
#include "core/option_checks.h"

namespace paw4d::geometry {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;  // exact predicates: robust intersection tests
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

}  // namespace

std::string MeshCheckReport::Summary() const {
  std::string s = manifold ? (closed ? "closed manifold" : fmt::format("open manifold ({} boundary edges)", boundary_edges))
                           : "not a manifold";
  if (closed) s += outward ? ", outward" : ", inward";
  s += checked_intersections ? fmt::format(", {} self-intersections", self_intersections)
                             : ", self-intersections not checked";
  if (degenerate_faces > 0) s += fmt::format(", {} degenerate faces", degenerate_faces);
  if (manifold) s += fmt::format(", {} component{}", components, components == 1 ? "" : "s");
  if (closed) s += fmt::format(", volume {:.6g}", volume);
  return s;
}

MeshCheckReport CheckMeshGeometry(const MatX3d& vertices, const MatX3i& faces, const MeshCheckOptions& options) {
  options.Check();
  PAW4D_CHECK_VALUE(vertices.allFinite(), "mesh check: the mesh has non-finite vertex coordinates");
  MeshCheckReport r;
  r.vertices = vertices.rows();
  r.faces = faces.rows();
  std::vector<Point> points;
  points.reserve(vertices.rows());
  for (Eigen::Index v = 0; v < vertices.rows(); ++v) points.emplace_back(vertices(v, 0), vertices(v, 1), vertices(v, 2));
  std::vector<std::array<std::size_t, 3>> polygons;
  polygons.reserve(faces.rows());
  for (Eigen::Index f = 0; f < faces.rows(); ++f) {
    std::array<std::size_t, 3> t;
    for (int c = 0; c < 3; ++c) {
      PAW4D_CHECK_VALUE(faces(f, c) >= 0 && faces(f, c) < vertices.rows(),
                        "mesh check: face {} uses vertex {}, the mesh has {} vertices", f, faces(f, c), vertices.rows());
      t[c] = static_cast<std::size_t>(faces(f, c));
    }
    if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0] || CGAL::collinear(points[t[0]], points[t[1]], points[t[2]])) {
      ++r.degenerate_faces;
      continue;
    }
    polygons.push_back(t);
  }
  r.manifold = PMP::is_polygon_soup_a_polygon_mesh(polygons);
  SurfaceMesh mesh;
  if (r.manifold) {
    PMP::polygon_soup_to_polygon_mesh(points, polygons, mesh);
  } else {
    // Self-intersections are still reported: orient_polygon_soup duplicates the vertices and
    // flips the faces that keep the soup from being a polygon mesh.
    std::vector<Point> soup_points = points;
    std::vector<std::array<std::size_t, 3>> soup = polygons;
    PMP::orient_polygon_soup(soup_points, soup);
    if (PMP::is_polygon_soup_a_polygon_mesh(soup)) PMP::polygon_soup_to_polygon_mesh(soup_points, soup, mesh);
  }
  const bool can_intersect = options.max_faces_for_intersections <= 0 ||
                             static_cast<int64_t>(polygons.size()) <= options.max_faces_for_intersections;
  if (can_intersect && !mesh.is_empty()) {
    std::vector<std::pair<SurfaceMesh::Face_index, SurfaceMesh::Face_index>> pairs;
    PMP::self_intersections(mesh, std::back_inserter(pairs));
    r.self_intersections = static_cast<int64_t>(pairs.size());
    r.checked_intersections = true;
  } else if (can_intersect && polygons.empty()) {
    r.checked_intersections = true;
  }
  if (!r.manifold) return r;
  for (const auto h : mesh.halfedges())
    if (mesh.is_border(h)) ++r.boundary_edges;
  r.closed = r.boundary_edges == 0 && !mesh.is_empty();
  auto component = mesh.add_property_map<SurfaceMesh::Face_index, std::size_t>("f:component", 0).first;
  r.components = static_cast<int>(PMP::connected_components(mesh, component));
  if (r.closed) {
    // Positive enclosed volume and CGAL's test at the extreme vertex (one component) agree for
    // a consistently oriented closed mesh, also with several (overlapping) components.
    r.volume = CGAL::to_double(PMP::volume(mesh));
    r.outward = r.volume > 0 && PMP::is_outward_oriented(mesh);
  }
  return r;
}

void MeshCheckOptions::Check() const {
  RequireAtLeast("MeshCheckOptions.max_faces_for_intersections", max_faces_for_intersections, int64_t{0}, "0 = always");
}

}  // namespace paw4d::geometry
