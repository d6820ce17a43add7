#pragma once
// Geometric checks of a triangle mesh with CGAL Polygon_mesh_processing: is it a 2-manifold
// (a valid polygon mesh: every edge in at most two consistently oriented faces, no pinched
// vertices), closed, free of self-intersections, outward oriented, and what volume it encloses.
// Used by `paw4d-gen validate` on ground-truth meshes and as evaluator diagnostics on
// predictions (reported, never a reason to reject a mesh).
#include <string>

#include "core/types.h"

namespace paw4d::geometry {

struct MeshCheckReport {
  int64_t vertices = 0, faces = 0;
  int64_t degenerate_faces = 0;   // a repeated corner or zero area (dropped before the CGAL checks)
  bool manifold = false;          // the faces form a CGAL polygon mesh (oriented 2-manifold, maybe open)
  int64_t boundary_edges = 0;     // manifold meshes only
  bool closed = false;            // manifold and no boundary edge
  int64_t self_intersections = 0; // pairs of faces that intersect other than at shared corners / edges
  int components = 0;             // connected components (manifold meshes only)
  bool outward = false;           // closed, positive volume, normals point outwards (CGAL)
  double volume = 0;              // enclosed volume (closed meshes; cubic units of the input)
  bool checked_intersections = false;  // false when the face count exceeded the limit
  // Closed, manifold, outward, not self-intersecting, no degenerate face.
  bool clean() const {
    return manifold && closed && outward && self_intersections == 0 && degenerate_faces == 0 && checked_intersections;
  }
  // One line: "closed manifold, outward, 0 self-intersections, 1 component, volume 0.0312".
  std::string Summary() const;
};

struct MeshCheckOptions {
  // Self-intersection test only up to this many faces (CGAL's box intersection is
  // O(F log F), but a prediction can be huge); 0 = always.
  int64_t max_faces_for_intersections = 2'000'000;
  void Check() const;  // ValueError naming the field
};

// `vertices` finite, face indices in range (throws ValueError otherwise).
MeshCheckReport CheckMeshGeometry(const MatX3d& vertices, const MatX3i& faces, const MeshCheckOptions& options = {});

}  // namespace paw4d::geometry
