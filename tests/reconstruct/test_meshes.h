#pragma once
// Small closed meshes for the reconstruction tests (built on the evaluator tests' analytic
// meshes, so there is one icosphere in the test tree).
#include <utility>

#include "core/types.h"
#include "tests/eval/test_meshes.h"

namespace paw4d::recon::testing {

// Icosphere of radius `radius` centred at `centre`, outward (counter-clockwise) faces.
inline void Icosphere(int subdivisions, double radius, const Vec3d& centre, MatX3d* vertices, MatX3i* faces) {
  eval::testing::TriMesh sphere = eval::testing::Icosphere(radius, centre, subdivisions);
  *vertices = std::move(sphere.v);
  *faces = std::move(sphere.f);
  // Make the orientation outward: flip any face whose normal points to the centre.
  for (int i = 0; i < faces->rows(); ++i) {
    const Vec3d a = vertices->row((*faces)(i, 0)), b = vertices->row((*faces)(i, 1)), c = vertices->row((*faces)(i, 2));
    if ((b - a).cross(c - a).dot(a - centre) < 0) std::swap((*faces)(i, 1), (*faces)(i, 2));
  }
}

}  // namespace paw4d::recon::testing
