#pragma once
// A small articulated "toy quadruped" for fast reconstruction tests: seven closed ellipsoids
// (body, head, four legs, tail), each rigidly skinned to its own joint. ~1.1k vertices.
#include "core/raster.h"
#include "model/model.h"
#include "reconstruct/fitter.h"
#include "tests/reconstruct/test_meshes.h"

namespace paw4d::recon::testing {

enum ToyJoint { kToyRoot = 0, kToyHead = 1, kToyLegLF = 2, kToyLegRF = 3, kToyLegLH = 4, kToyLegRH = 5, kToyTail = 6 };

// The toy's parts in the rest pose (ToyJoint order): ellipsoid centre and semi-axes (metres, world
// axes), parent joint. Each part's mesh is an Icosphere(2) mapped onto its ellipsoid.
struct ToyPart {
  Vec3d centre, radii;
  int parent;
};
inline const std::vector<ToyPart>& ToyParts() {
  static const std::vector<ToyPart> parts = {
      {{0, 0, 0.45}, {0.4, 0.15, 0.14}, -1},  {{0.5, 0, 0.62}, {0.15, 0.09, 0.09}, 0},
      {{0.28, 0.1, 0.2}, {0.05, 0.05, 0.2}, 0}, {{0.28, -0.1, 0.2}, {0.05, 0.05, 0.2}, 0},
      {{-0.28, 0.1, 0.2}, {0.05, 0.05, 0.2}, 0}, {{-0.28, -0.1, 0.2}, {0.05, 0.05, 0.2}, 0},
      {{-0.52, 0, 0.52}, {0.16, 0.03, 0.03}, 0}};
  return parts;
}

inline model::ArticulatedModel ToyQuadruped() {
  const std::vector<ToyPart>& parts = ToyParts();
  model::ArticulatedModel m;
  std::vector<Vec3d> verts;
  std::vector<Eigen::Vector3i> faces;
  std::vector<int> owner;
  for (size_t k = 0; k < parts.size(); ++k) {
    MatX3d v;
    MatX3i f;
    Icosphere(2, 1.0, Vec3d::Zero(), &v, &f);
    const int base = static_cast<int>(verts.size());
    for (int i = 0; i < v.rows(); ++i) {
      verts.push_back(parts[k].centre + parts[k].radii.cwiseProduct(v.row(i).transpose()));
      owner.push_back(static_cast<int>(k));
    }
    for (int i = 0; i < f.rows(); ++i) faces.push_back(f.row(i).transpose() + Eigen::Vector3i::Constant(base));
  }
  const int nv = static_cast<int>(verts.size()), nj = static_cast<int>(parts.size());
  m.v_template.resize(nv, 3);
  for (int i = 0; i < nv; ++i) m.v_template.row(i) = verts[i].transpose();
  m.faces.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) m.faces.row(i) = faces[i].transpose();
  m.shapedirs = MatXd::Zero(3 * nv, 1);
  for (int i = 0; i < nv; ++i) m.shapedirs(3 * i, 0) = 0.1 * verts[i].x();  // body length
  // Joints: the mean of the part's upper vertices (its attachment), root = body mean.
  std::vector<Eigen::Triplet<double>> reg, w;
  for (int k = 0; k < nj; ++k) {
    std::vector<int> ids;
    for (int i = 0; i < nv; ++i)
      if (owner[i] == k && (k == 0 || verts[i].z() > parts[k].centre.z() || k == kToyHead || k == kToyTail)) ids.push_back(i);
    for (int i : ids) reg.emplace_back(k, i, 1.0 / ids.size());
  }
  for (int i = 0; i < nv; ++i) w.emplace_back(i, owner[i], 1.0);
  m.j_regressor.resize(nj, nv);
  m.j_regressor.setFromTriplets(reg.begin(), reg.end());
  m.weights.resize(nv, nj);
  m.weights.setFromTriplets(w.begin(), w.end());
  for (const auto& p : parts) m.parents.push_back(p.parent);
  m.joint_names = {"root", "head", "leg_lf", "leg_rf", "leg_lh", "leg_rh", "tail"};
  m.shape_names = {"body_length"};
  m.presets["toy"] = Eigen::VectorXd::Constant(1, 0.5);
  m.source = "toy quadruped (tests)";
  m.Validate("toy quadruped");
  return m;
}

// The observation of `vertices` (world, metres) seen by `cam` (size × size pixels), rendered by the
// core rasteriser (an independent implementation): mask 1 where a face is hit, planar depth there,
// 0 elsewhere; prepared by PrepareObservation. `raster` (optional) receives the raster result.
inline FrameObservation RasterObservation(const Camera& cam, const MatX3d& vertices, const MatX3i& faces, int size,
                                          RasterResult* raster = nullptr) {
  const RasterResult r = Rasterize(cam, vertices, faces);
  FrameObservation o;
  o.camera = cam;
  o.mask.assign(size * size, 0.0);
  o.depth.assign(size * size, 0.0);
  for (int v = 0; v < size; ++v)
    for (int u = 0; u < size; ++u)
      if (r.face_id.at<int32_t>(v, u) >= 0) {
        o.mask[v * size + u] = 1.0;
        o.depth[v * size + u] = r.depth.at<float>(v, u);
      }
  PrepareObservation(&o, 1e-2, "frame");
  if (raster) *raster = r;
  return o;
}

}  // namespace paw4d::recon::testing
