#pragma once
// Building closed manifold meshes from implicit shapes: a smooth union of signed-distance
// primitives (round cones, ellipsoids, optionally flattened), polygonised by marching
// tetrahedra on a regular grid (always closed and 2-manifold when the grid encloses the shape),
// simplified by quadric edge collapse (keeps the mesh closed and manifold), and relaxed back
// onto the surface. Used by BuildQuadrupedModel; reusable for other procedural shapes.
// Everything is deterministic (single-threaded, fixed iteration order). Units: those of the
// primitives (metres for the built-in model).
#include <functional>
#include <vector>

#include "core/mesh.h"
#include "core/types.h"

namespace paw4d::model {

struct SdfPrimitive {
  enum class Kind { kRoundCone, kEllipsoid };
  Kind kind = Kind::kRoundCone;
  // Round cone: capsule from a (radius ra) to b (radius rb) with a conical side.
  Vec3d a = Vec3d::Zero(), b = Vec3d::Zero();
  double ra = 0, rb = 0;
  // Ellipsoid: centre `a`, semi-axes `radii` along the columns of `rotation` (world_from_local).
  Vec3d radii = Vec3d::Ones();
  Mat3d rotation = Mat3d::Identity();
  // Flattening: squashes the primitive by `flatten_factor` (< 1) along `flatten_axis` (unit,
  // world frame) about `a`. 1 = none.
  Vec3d flatten_axis = Vec3d::UnitX();
  double flatten_factor = 1.0;
  double blend = 0.0;  // smooth-union radius with the union of the earlier primitives
  int tag = -1;        // caller's label (the built-in model: the joint id owning the part)

  static SdfPrimitive RoundCone(const Vec3d& a, const Vec3d& b, double ra, double rb, double blend, int tag);
  static SdfPrimitive Ellipsoid(const Vec3d& center, const Vec3d& radii, double blend, int tag,
                                const Mat3d& rotation = Mat3d::Identity());
  SdfPrimitive& Flatten(const Vec3d& axis, double factor);

  // Signed distance (negative inside); exact for round cones, a close bound for ellipsoids and
  // flattened primitives.
  double Eval(const Vec3d& p) const;
  // Axis-aligned bounds of the primitive.
  void Bounds(Vec3d* lo, Vec3d* hi) const;
};

// Polynomial smooth minimum with radius k (k = 0: min).
double SmoothMin(double a, double b, double k);

class ImplicitShape {
 public:
  void Add(const SdfPrimitive& primitive);
  const std::vector<SdfPrimitive>& primitives() const { return primitives_; }
  // Smooth union in insertion order.
  double Eval(const Vec3d& p) const;
  // Tag of the primitive with the smallest signed distance at p.
  int NearestTag(const Vec3d& p) const;
  // Central-difference gradient with step h.
  Vec3d Gradient(const Vec3d& p, double h = 1e-4) const;
  // Bounds of all primitives, grown by `margin`.
  void Bounds(Vec3d* lo, Vec3d* hi, double margin) const;

 private:
  std::vector<SdfPrimitive> primitives_;
  std::vector<Eigen::Vector4d> spheres_;  // bounding sphere (centre, radius) per primitive
};

// Marching tetrahedra (Kuhn 6-tet split of each cell) of {f < 0} on the grid with spacing
// `cell` covering [lo, hi]. Vertices on shared edges are welded; faces are counter-clockwise
// seen from outside. Grid nodes with f == 0 count as outside, so the result is a closed
// 2-manifold whenever f > 0 on the box boundary. May contain tiny faces (use DecimateMesh).
Mesh PolygonizeImplicit(const std::function<double(const Vec3d&)>& f, const Vec3d& lo, const Vec3d& hi,
                        double cell);

// Quadric-error edge collapse down to `target_vertices` (or until no collapse is allowed).
// Collapses that would break the link condition, flip or squash a face, or make an edge longer
// than `max_edge_length`, are refused, so a closed 2-manifold stays one. Unused vertices are
// removed; vertex order follows the input order.
Mesh DecimateMesh(const Mesh& mesh, int target_vertices, double max_edge_length = 1e30);

// Tangential Laplacian relaxation (step `lambda`) followed by Newton projection onto f = 0,
// `iterations` times: evens out triangles and puts vertices back on the surface.
void RelaxOntoImplicit(Mesh* mesh, const ImplicitShape& shape, int iterations, double lambda = 0.5);

}  // namespace paw4d::model
