#pragma once
// Closest point of a triangle to a point (surface transfer in the generator, the 3-D depth term of
// the reconstruction).
#include "core/types.h"

namespace paw4d::geometry {

// Closest point of triangle (a, b, c) to p, as barycentric weights (wa, wb, wc) summing to 1
// (Ericson, Real-Time Collision Detection, 5.1.5: the Voronoi regions of the vertices, then of
// the edges, else the face). A degenerate triangle (zero area) gives its first vertex.
Vec3d ClosestPointBarycentric(const Vec3d& p, const Vec3d& a, const Vec3d& b, const Vec3d& c);

}  // namespace paw4d::geometry
