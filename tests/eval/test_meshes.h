#pragma once
// Analytic test meshes for the evaluator tests (closed, outward-oriented unless stated).
#include <cmath>
#include <map>
#include <random>
#include <utility>

#include "core/types.h"
#include "geometry/similarity.h"

namespace paw4d::eval::testing {

struct TriMesh {
  MatX3d v;
  MatX3i f;
};

// Axis-aligned box [lo, hi], 12 triangles, counter-clockwise seen from outside.
inline TriMesh Box(const Vec3d& lo, const Vec3d& hi) {
  TriMesh m;
  m.v.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.v.row(i) << (i & 1 ? hi.x() : lo.x()), (i & 2 ? hi.y() : lo.y()), (i & 4 ? hi.z() : lo.z());
  m.f.resize(12, 3);
  m.f << 0, 2, 1, 1, 2, 3,  // z = lo (normal -z)
      4, 5, 6, 5, 7, 6,     // z = hi
      0, 1, 4, 1, 5, 4,     // y = lo
      2, 6, 3, 3, 6, 7,     // y = hi
      0, 4, 2, 2, 4, 6,     // x = lo
      1, 3, 5, 3, 7, 5;     // x = hi
  return m;
}

// Icosphere of `radius` around `center` with `subdivisions` loop subdivisions (20·4^s faces).
inline TriMesh Icosphere(double radius, const Vec3d& center, int subdivisions) {
  const double t = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Vec3d> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                          {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<Eigen::Vector3i> f = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                                    {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                                    {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int s = 0; s < subdivisions; ++s) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      mid[key] = static_cast<int>(v.size()) - 1;
      return static_cast<int>(v.size()) - 1;
    };
    std::vector<Eigen::Vector3i> nf;
    for (const auto& tri : f) {
      const int a = midpoint(tri[0], tri[1]), b = midpoint(tri[1], tri[2]), c = midpoint(tri[2], tri[0]);
      nf.push_back({tri[0], a, c});
      nf.push_back({tri[1], b, a});
      nf.push_back({tri[2], c, b});
      nf.push_back({a, b, c});
    }
    f.swap(nf);
  }
  TriMesh m;
  m.v.resize(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) m.v.row(i) = (center + radius * v[i]).transpose();
  m.f.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i) m.f.row(i) = f[i].transpose();
  return m;
}

// Volume of a closed mesh (divergence theorem).
inline double MeshVolume(const TriMesh& m) {
  double vol = 0;
  for (Eigen::Index i = 0; i < m.f.rows(); ++i) {
    const Vec3d a = m.v.row(m.f(i, 0)), b = m.v.row(m.f(i, 1)), c = m.v.row(m.f(i, 2));
    vol += a.dot(b.cross(c)) / 6.0;
  }
  return vol;
}

// n points uniform in the cube [-scale, scale]^3 (test data only).
inline MatX3d RandomPoints(int n, uint64_t seed, double scale = 1.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-scale, scale);
  MatX3d p(n, 3);
  for (int i = 0; i < n; ++i) p.row(i) << u(rng), u(rng), u(rng);
  return p;
}

// A random similarity: uniform rotation, scale e^(0.5 g), Gaussian translation (test data only).
inline geometry::Similarity RandomSimilarity(uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  geometry::Similarity t;
  t.rotation = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized().toRotationMatrix();
  t.scale = std::exp(0.5 * g(rng));
  t.translation = Vec3d(g(rng), g(rng), g(rng));
  return t;
}

}  // namespace paw4d::eval::testing
