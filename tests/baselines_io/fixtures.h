#pragma once
// Fixture writers for the importer tests: files in the exact formats other methods write,
// produced here from known geometry so that the tests know where every vertex must land.
#include <cmath>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "core/types.h"
#include "formats/dataset.h"
#include "model/model.h"

namespace paw4d::io::testing {

inline void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline Mat3d RandomRotation(std::mt19937& rng, double max_angle = M_PI) {
  std::normal_distribution<double> n(0, 1);
  Vec3d axis(n(rng), n(rng), n(rng));
  axis.normalize();
  std::uniform_real_distribution<double> u(-max_angle, max_angle);
  return Eigen::AngleAxisd(u(rng), axis).toRotationMatrix();
}

// A small irregular closed mesh (perturbed octahedron subdivided once is overkill: an
// octahedron plus a few extra vertices on a jittered sphere, faces of the octahedron) centred
// at the origin, radius ≈ `radius`, non-coplanar.
inline Mesh TestMesh(double radius = 1.0, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> j(-0.15, 0.15);
  Mesh m;
  m.vertices.resize(6, 3);
  const double base[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  for (int i = 0; i < 6; ++i)
    for (int c = 0; c < 3; ++c) m.vertices(i, c) = radius * (base[i][c] * (c == 0 ? 1.6 : 1.0) + j(rng));
  m.faces.resize(8, 3);
  m.faces << 0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5;
  return m;
}

// OBJ text: "v x y z" and faces; `fauna_quirk` writes "f a/a/a ..." with vn lines and no vt
// lines (3D-Fauna), else plain "f a b c".
inline std::string ObjText(const MatX3d& v, const MatX3i& f, bool fauna_quirk = false) {
  std::string s = "# test fixture\n";
  for (int i = 0; i < v.rows(); ++i) s += fmt::format("v {:.17g} {:.17g} {:.17g}\n", v(i, 0), v(i, 1), v(i, 2));
  if (fauna_quirk)
    for (int i = 0; i < v.rows(); ++i) s += "vn 0 0 1\n";
  for (int i = 0; i < f.rows(); ++i) {
    if (fauna_quirk)
      s += fmt::format("f {0}/{0}/{0} {1}/{1}/{1} {2}/{2}/{2}\n", f(i, 0) + 1, f(i, 1) + 1, f(i, 2) + 1);
    else
      s += fmt::format("f {} {} {}\n", f(i, 0) + 1, f(i, 1) + 1, f(i, 2) + 1);
  }
  return s;
}

inline NpyArray Scalar(double v) { return NpyArray::FromDoubles({v}, {1}, DType::kFloat32); }

inline std::vector<double> Flatten(const std::vector<Mat3d>& rots) {
  std::vector<double> out;
  for (const auto& R : rots)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) out.push_back(R(r, c));
  return out;
}

// A minimal dataset directory: manifest + one sequence's cameras.json.
inline void WriteMiniDataset(const fs::path& dir, const std::string& seq, const CameraSequence& cams) {
  WriteCameras(dir / seq / "cameras.json", cams);
  // meta.json and manifest.json by the generator's writers (formats/dataset.h).
  formats::SequenceMeta meta;
  meta.sequence = {seq, "fox", "fixed", "eval", static_cast<int>(cams.frames.size()), 30.0};
  meta.width = cams.frames.front().intrinsics.width;
  meta.height = cams.frames.front().intrinsics.height;
  meta.records["files"] = formats::SequenceFileHashes(dir / seq);
  formats::WriteSequenceMeta(dir / seq, meta);
  formats::WriteDatasetManifest(dir, "test", Json::object(), {meta.sequence},
                                Json{{seq + "/meta.json", Sha256File(dir / seq / "meta.json")}});
}

// A small 35-joint SMAL-layout model (2 vertices per joint, rigid skinning, 41 random shape
// directions): the importers' maths on it is the same as on a full SMAL file, and it is fast.
inline model::ArticulatedModel TinySmalModel(unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  model::ArticulatedModel m;
  const int J = model::kSmalNumJoints, V = 2 * J, B = 41;
  m.v_template.resize(V, 3);
  for (int i = 0; i < V; ++i) m.v_template.row(i) << u(rng) * 2, u(rng), u(rng);
  m.faces.resize(V - 2, 3);
  for (int i = 0; i < V - 2; ++i) m.faces.row(i) << i, i + 1, i + 2;
  m.shapedirs = MatXd::Zero(3 * V, B);
  for (int r = 0; r < 3 * V; ++r)
    for (int b = 0; b < B; ++b) m.shapedirs(r, b) = 0.01 * u(rng);
  m.j_regressor.resize(J, V);
  m.weights.resize(V, J);
  for (int k = 0; k < J; ++k) {
    m.j_regressor.insert(k, 2 * k) = 0.5;
    m.j_regressor.insert(k, 2 * k + 1) = 0.5;
    m.weights.insert(2 * k, k) = 1.0;
    m.weights.insert(2 * k + 1, k) = 1.0;
  }
  m.parents = model::Smal35Parents();
  m.joint_names = model::Smal35JointNames();
  for (int b = 0; b < B; ++b) m.shape_names.push_back(fmt::format("beta{}", b));
  m.units = "unitless";
  m.source = "paw4d test fixture";
  return m;
}

}  // namespace paw4d::io::testing
