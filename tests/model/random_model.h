#pragma once
// A small random articulated model for LBS and file-format tests (not a mesh that looks like
// anything): V vertices, J joints in a branching tree, B shape directions, optional posedirs.
#include <random>

#include "model/model.h"

namespace paw4d::model::testing {

inline ArticulatedModel RandomModel(int nv = 40, int nb = 5, bool with_posedirs = true, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> pos(0.0, 1.0);
  ArticulatedModel m;
  m.parents = {-1, 0, 1, 2, 1, 4, 0, 6};
  const int nj = static_cast<int>(m.parents.size());
  for (int k = 0; k < nj; ++k) m.joint_names.push_back("j" + std::to_string(k));
  for (int b = 0; b < nb; ++b) m.shape_names.push_back("s" + std::to_string(b));
  m.v_template.resize(nv, 3);
  for (int i = 0; i < nv; ++i) m.v_template.row(i) << u(rng), u(rng), u(rng);
  m.faces.resize(nv - 2, 3);
  for (int f = 0; f < nv - 2; ++f) m.faces.row(f) << 0, f + 1, f + 2;
  m.shapedirs.resize(3 * nv, nb);
  for (int r = 0; r < 3 * nv; ++r)
    for (int b = 0; b < nb; ++b) m.shapedirs(r, b) = 0.1 * u(rng);
  if (with_posedirs) {
    m.posedirs.resize(3 * nv, 9 * (nj - 1));
    for (int r = 0; r < m.posedirs.rows(); ++r)
      for (int c = 0; c < m.posedirs.cols(); ++c) m.posedirs(r, c) = 0.05 * u(rng);
  }
  // Regressor: each joint a convex combination of 4 vertices.
  std::vector<Eigen::Triplet<double>> jt;
  for (int k = 0; k < nj; ++k) {
    double w[4], s = 0;
    for (double& x : w) s += (x = 0.2 + pos(rng));
    for (int n = 0; n < 4; ++n) jt.emplace_back(k, (5 * k + 3 * n) % nv, w[n] / s);
  }
  m.j_regressor.resize(nj, nv);
  m.j_regressor.setFromTriplets(jt.begin(), jt.end());
  // Weights: 3 joints per vertex.
  std::vector<Eigen::Triplet<double>> wt;
  for (int i = 0; i < nv; ++i) {
    double w[3], s = 0;
    for (double& x : w) s += (x = 0.1 + pos(rng));
    for (int n = 0; n < 3; ++n) wt.emplace_back(i, (i + 3 * n) % nj, w[n] / s);
  }
  m.weights.resize(nv, nj);
  m.weights.setFromTriplets(wt.begin(), wt.end());
  m.presets["a"] = Eigen::VectorXd::LinSpaced(nb, -1, 1);
  m.source = "random test model";
  return m;
}

inline ModelParams RandomParams(const ArticulatedModel& m, unsigned seed = 11, double pose_scale = 0.6) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ModelParams p = ModelParams::Zero(m);
  for (int b = 0; b < m.num_betas(); ++b) p.betas[b] = u(rng);
  for (int k = 0; k < m.num_joints(); ++k) p.pose.row(k) << pose_scale * u(rng), pose_scale * u(rng), pose_scale * u(rng);
  p.translation << u(rng), u(rng), u(rng);
  p.scale = 1.3;
  return p;
}

}  // namespace paw4d::model::testing
