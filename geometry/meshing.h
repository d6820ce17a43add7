#pragma once
// Implicit surface → closed triangle mesh, on OpenVDB and CGAL:
//  1. SampleNarrowBand: the signed distance is sampled into a narrow-band OpenVDB level set
//     (only voxels within `half_width` voxels of the surface are stored; the inside is marked by
//     OpenVDB's signed flood fill);
//  2. openvdb::tools::volumeToMesh polygonises its zero crossing (adaptivity 0: a closed,
//     2-manifold mesh when the surface stays inside the sampled box); quads are split along
//     their shorter diagonal and faces are oriented counter-clockwise seen from outside;
//  3. CGAL Surface_mesh_simplification (Garland–Heckbert quadrics; CGAL's link condition keeps
//     a closed manifold closed and manifold) reduces it to a target vertex count;
//  4. tangential relaxation and Newton projection put the vertices back onto the zero level set.
// Every step is deterministic: the same bytes for any thread count (sampling writes each voxel
// from one task, volumeToMesh numbers its output by leaf order, CGAL runs serially).
// Units: those of the field (metres in the toolkit).
#include <functional>
#include <vector>

#include "core/mesh.h"
#include "core/types.h"

namespace paw4d::geometry {

using ScalarField = std::function<double(const Vec3d&)>;

struct ImplicitMeshOptions {
  double voxel_size = 0;     // level-set voxel edge (> 0)
  Vec3d lo = Vec3d::Zero();  // sampled box (the surface must lie strictly inside); voxel
  Vec3d hi = Vec3d::Zero();  // (0, 0, 0) sits at `lo`
  double half_width = 3.0;   // narrow band, in voxels (≥ 2)
  int target_vertices = 0;   // CGAL simplification down to this many vertices; 0 = none
  double max_edge_length = 0;  // simplification never makes a longer edge (0 = no bound)
  int relax_iterations = 0;    // tangential Laplacian passes (each followed by a projection)
  double relax_lambda = 0.5;
  int newton_steps = 3;        // projection onto f = 0 per pass (0 = none)
  double gradient_step = 0;    // central-difference step for the projection (0 = voxel / 4)
  double max_projection = 0;   // a vertex moves at most this far per projection (0 = voxel)
  // Positive voxel, lo < hi, band >= 2, non-negative counts and lengths: ValueError naming the field.
  void Check() const;
};

// Steps 1–4 above. Throws ValueError for bad options or when the box needs more than 2^31 voxels.
Mesh MeshImplicit(const ScalarField& field, const ImplicitMeshOptions& options);

// Steps 1–2 only (no simplification, no projection): the raw OpenVDB mesh.
Mesh PolygonizeLevelSet(const ScalarField& field, const ImplicitMeshOptions& options);

// Step 3 on any closed 2-manifold triangle mesh: CGAL edge collapse with Garland–Heckbert plane
// quadrics until `target_vertices` remain (or no collapse is allowed); collapses whose new edges
// would be longer than max_edge_length (0 = no bound) or that turn a face normal by more than
// 90° are refused. Vertex order follows the input order of the survivors.
Mesh SimplifyMesh(const Mesh& mesh, int target_vertices, double max_edge_length = 0);

// Step 4: `relax_iterations` tangential Laplacian passes, then Newton projection onto f = 0 with
// the gradient of `field` (options.newton_steps, gradient_step, max_projection). Serial order
// within a pass does not matter (each pass reads the previous positions only).
void RelaxOntoLevelSet(Mesh* mesh, const ScalarField& field, const ImplicitMeshOptions& options);

// Sorted, unique one-ring neighbours of every vertex (ids < num_vertices).
std::vector<std::vector<int>> VertexNeighbours(const MatX3i& faces, int num_vertices);

}  // namespace paw4d::geometry
