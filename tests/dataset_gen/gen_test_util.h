#pragma once
// Synthetic DeformingThings4D-layout sources for the dataset_gen tests: a box "quadruped" (body
// plus four legs, metres, z up, feet on z = 0) that walks along +x while its legs swing.
#include <cmath>
#include <functional>
#include <string>

#include "core/anime.h"
#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::gen::testing {

// Appends an axis-aligned box [lo, hi] (8 vertices, 12 outward triangles) to (V, F).
inline void AppendBox(std::vector<Vec3d>& v, std::vector<Eigen::Vector3i>& f, const Vec3d& lo, const Vec3d& hi) {
  int b = static_cast<int>(v.size());
  for (int i = 0; i < 8; ++i) v.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  const int q[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  for (const auto& s : q) {
    f.emplace_back(b + s[0], b + s[1], b + s[2]);
    f.emplace_back(b + s[0], b + s[2], b + s[3]);
  }
}

// `modify(frame, vertices)` may change a frame (e.g. sink it or teleport it).
inline Anime BoxAnimal(int frames, double fps, double speed_mps = 1.0,
                       const std::function<void(int, MatX3d&)>& modify = nullptr) {
  std::vector<Vec3d> v;
  std::vector<Eigen::Vector3i> f;
  AppendBox(v, f, Vec3d(-0.4, -0.15, 0.3), Vec3d(0.4, 0.15, 0.6));  // body
  AppendBox(v, f, Vec3d(0.4, -0.08, 0.45), Vec3d(0.6, 0.08, 0.62));  // head
  for (int leg = 0; leg < 4; ++leg) {
    double x = leg < 2 ? 0.3 : -0.3, y = leg % 2 ? 0.1 : -0.1;
    AppendBox(v, f, Vec3d(x - 0.04, y - 0.04, 0.0), Vec3d(x + 0.04, y + 0.04, 0.32));
  }
  Anime a;
  a.faces.resize(static_cast<int>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) a.faces.row(static_cast<int>(i)) = f[i].transpose();
  for (int t = 0; t < frames; ++t) {
    MatX3d x(static_cast<int>(v.size()), 3);
    for (size_t i = 0; i < v.size(); ++i) {
      Vec3d p = v[i];
      int leg = static_cast<int>(i) / 8 - 2;
      if (leg >= 0 && p.z() < 0.01) p.x() += 0.08 * std::sin(2 * M_PI * t / fps * 1.5 + (leg % 2 ? M_PI : 0));
      p.x() += speed_mps * t / fps;
      x.row(static_cast<int>(i)) = p.transpose();
    }
    if (modify) modify(t, x);
    a.frames.push_back(x);
  }
  return a;
}

// Writes SOURCE/<name>/<name>.anime (+ a sidecar with fps when fps > 0).
inline fs::path WriteSource(const fs::path& source, const std::string& name, const Anime& anime, double sidecar_fps = 0) {
  fs::create_directories(source / name);
  fs::path p = source / name / (name + ".anime");
  WriteAnime(p, anime);
  if (sidecar_fps > 0) WriteJson(source / name / (name + ".json"), Json{{"fps", sidecar_fps}});
  return p;
}

}  // namespace paw4d::gen::testing
