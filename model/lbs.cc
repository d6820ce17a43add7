// Linear blend skinning, its vector-Jacobian product and forward-mode Jacobians. The formulas
// are stated in model/model.h.
#include <cmath>
#include <functional>

#include <fmt/format.h>

#include "core/errors.h"
#include "model/model.h"

namespace paw4d::model {
namespace {

Mat3d Skew(const Vec3d& w) {
  Mat3d k;
  k << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return k;
}

// Rodrigues coefficients R = I + a K + b K², K = [θ]×, θ = |θ| and the derivatives
// a'(θ)/θ, b'(θ)/θ, with series near 0.
struct RodriguesCoeffs {
  double a, b, da_over, db_over;
};
RodriguesCoeffs Coeffs(double theta) {
  RodriguesCoeffs c;
  const double t2 = theta * theta;
  if (theta < 1e-2) {
    c.a = 1 - t2 / 6 + t2 * t2 / 120;
    c.b = 0.5 - t2 / 24 + t2 * t2 / 720;
    c.da_over = -1.0 / 3 + t2 / 30 - t2 * t2 / 840;
    c.db_over = -1.0 / 12 + t2 / 180 - t2 * t2 / 6720;
  } else {
    const double s = std::sin(theta), co = std::cos(theta);
    c.a = s / theta;
    c.b = (1 - co) / t2;
    c.da_over = (theta * co - s) / (t2 * theta);
    c.db_over = (theta * s - 2 * (1 - co)) / (t2 * t2);
  }
  return c;
}

Eigen::VectorXd PaddedBetas(const ArticulatedModel& model, const Eigen::VectorXd& betas) {
  const int b = model.num_betas();
  if (betas.size() > b)
    throw ValueError("", fmt::format("{} betas given but the model has {} shape directions", betas.size(), b),
                     "pass at most num_betas() coefficients");
  Eigen::VectorXd out = Eigen::VectorXd::Zero(b);
  out.head(betas.size()) = betas;
  if (!out.allFinite()) throw ValueError("", "betas contain NaN or infinity", "check the optimiser state");
  return out;
}

}  // namespace

Mat3d AxisAngleToMatrix(const Vec3d& axis_angle) {
  const RodriguesCoeffs c = Coeffs(axis_angle.norm());
  const Mat3d k = Skew(axis_angle);
  return Mat3d::Identity() + c.a * k + c.b * k * k;
}

void AxisAngleToMatrixJacobian(const Vec3d& axis_angle, Mat3d* rotation, Mat3d d_rotation[3]) {
  const RodriguesCoeffs c = Coeffs(axis_angle.norm());
  const Mat3d k = Skew(axis_angle);
  const Mat3d k2 = k * k;
  if (rotation) *rotation = Mat3d::Identity() + c.a * k + c.b * k2;
  for (int i = 0; i < 3; ++i) {
    const Mat3d ei = Skew(Vec3d::Unit(i));
    // d|θ|/dθ_i = θ_i / |θ|, so d a/dθ_i = (a'/|θ|) θ_i.
    d_rotation[i] = c.da_over * axis_angle[i] * k + c.a * ei + c.db_over * axis_angle[i] * k2 +
                    c.b * (ei * k + k * ei);
  }
}

Vec3d MatrixToAxisAngle(const Mat3d& rotation) {
  Eigen::AngleAxisd aa(rotation);
  Vec3d v = aa.axis() * aa.angle();
  if (!v.allFinite()) return Vec3d::Zero();
  return v;
}

ModelParams ModelParams::Zero(const ArticulatedModel& model) {
  ModelParams p;
  p.betas = Eigen::VectorXd::Zero(model.num_betas());
  p.pose = MatX3d::Zero(model.num_joints(), 3);
  return p;
}

ModelOutput Forward(const ArticulatedModel& model, const ModelParams& params) {
  const int nv = model.num_vertices(), nj = model.num_joints();
  ModelOutput out;
  out.betas = PaddedBetas(model, params.betas);
  MatX3d pose = params.pose;
  if (pose.rows() == 0) pose = MatX3d::Zero(nj, 3);
  if (pose.rows() != nj)
    throw ValueError("", fmt::format("pose has {} rows but the model has {} joints", pose.rows(), nj),
                     "pass a J×3 axis-angle array (row 0 = global orientation)");
  if (!pose.allFinite()) throw ValueError("", "pose contains NaN or infinity", "check the optimiser state");
  if (!(std::isfinite(params.scale) && params.scale > 0))
    throw ValueError("", fmt::format("scale must be finite and positive, got {}", params.scale), "");
  if (!params.translation.allFinite()) throw ValueError("", "translation contains NaN or infinity", "");
  out.pose = pose;
  out.scale = params.scale;
  out.translation = params.translation;

  // Shape blend.
  out.v_shaped = model.v_template;
  if (model.num_betas() > 0) {
    Eigen::Map<Eigen::VectorXd> flat(out.v_shaped.data(), 3 * nv);
    flat.noalias() += model.shapedirs * out.betas;
  }
  out.rest_joints = model.j_regressor * out.v_shaped;

  // Rotations and pose blendshapes.
  out.local_rotations.resize(nj);
  for (int k = 0; k < nj; ++k) out.local_rotations[k] = AxisAngleToMatrix(pose.row(k).transpose());
  out.v_posed = out.v_shaped;
  if (model.has_posedirs()) {
    Eigen::VectorXd feat(9 * (nj - 1));
    for (int k = 1; k < nj; ++k) {
      const Mat3d d = out.local_rotations[k] - Mat3d::Identity();
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) feat[9 * (k - 1) + 3 * r + c] = d(r, c);
    }
    Eigen::Map<Eigen::VectorXd> flat(out.v_posed.data(), 3 * nv);
    flat.noalias() += model.posedirs * feat;
  }
  if (params.offsets.size() > 0) {
    if (params.offsets.rows() != nv)
      throw ValueError("", fmt::format("offsets have {} rows but the model has {} vertices", params.offsets.rows(), nv),
                       "use offsets fitted for this model (paw4d-recon shape)");
    if (!params.offsets.allFinite()) throw ValueError("", "offsets contain NaN or infinity", "refit the shape");
    out.v_posed += params.offsets;
  }

  // Kinematic chain.
  out.global_rotations.resize(nj);
  out.global_translations.resize(nj);
  for (int k = 0; k < nj; ++k) {
    const int p = model.parents[k];
    const Vec3d jk = out.rest_joints.row(k).transpose();
    if (p < 0) {
      out.global_rotations[k] = out.local_rotations[k];
      out.global_translations[k] = jk;
    } else {
      out.global_rotations[k] = out.global_rotations[p] * out.local_rotations[k];
      out.global_translations[k] =
          out.global_rotations[p] * (jk - out.rest_joints.row(p).transpose()) + out.global_translations[p];
    }
  }

  // Skinning: u_i = A_i v_posed_i + b_i with A_i = Σ w Rg_k, b_i = Σ w (tg_k − Rg_k J_k).
  std::vector<Vec3d> offsets(nj);
  for (int k = 0; k < nj; ++k)
    offsets[k] = out.global_translations[k] - out.global_rotations[k] * out.rest_joints.row(k).transpose();
  out.vertices.resize(nv, 3);
  for (int i = 0; i < nv; ++i) {
    Mat3d a = Mat3d::Zero();
    Vec3d b = Vec3d::Zero();
    for (SparseRowMat::InnerIterator it(model.weights, i); it; ++it) {
      a += it.value() * out.global_rotations[it.col()];
      b += it.value() * offsets[it.col()];
    }
    const Vec3d u = a * out.v_posed.row(i).transpose() + b;
    out.vertices.row(i) = (params.scale * u + params.translation).transpose();
  }
  out.joints.resize(nj, 3);
  for (int k = 0; k < nj; ++k)
    out.joints.row(k) = (params.scale * out.global_translations[k] + params.translation).transpose();
  return out;
}

ModelGradient Backward(const ArticulatedModel& model, const ModelOutput& fwd, const MatX3d& d_vertices,
                       const MatX3d& d_joints) {
  const int nv = model.num_vertices(), nj = model.num_joints();
  const bool has_v = d_vertices.rows() > 0, has_j = d_joints.rows() > 0;
  if (has_v && d_vertices.rows() != nv)
    throw ValueError("", fmt::format("d_vertices has {} rows, the model {} vertices", d_vertices.rows(), nv), "");
  if (has_j && d_joints.rows() != nj)
    throw ValueError("", fmt::format("d_joints has {} rows, the model {} joints", d_joints.rows(), nj), "");
  if (fwd.vertices.rows() != nv || static_cast<int>(fwd.global_rotations.size()) != nj || fwd.pose.rows() != nj)
    throw ValueError("", "the forward output does not belong to this model", "call Forward with the same model");
  const double s = fwd.scale;

  ModelGradient g;
  g.pose = MatX3d::Zero(nj, 3);
  g.betas = Eigen::VectorXd::Zero(model.num_betas());

  std::vector<Mat3d> g_rg(nj, Mat3d::Zero());
  std::vector<Vec3d> g_tg(nj, Vec3d::Zero());
  MatX3d g_rest = MatX3d::Zero(nj, 3);  // dL/dJ_rest
  MatX3d g_vposed = MatX3d::Zero(nv, 3);

  if (has_v) {
    // Per joint: S_k = Σ_i w_ik gu_i v_posed_iᵀ and m_k = Σ_i w_ik gu_i (gu = s·gV).
    std::vector<Mat3d> s_k(nj, Mat3d::Zero());
    std::vector<Vec3d> m_k(nj, Vec3d::Zero());
    for (int i = 0; i < nv; ++i) {
      const Vec3d gv = d_vertices.row(i).transpose();
      // Every term of a vertex is a product with gv: one without gradient adds zeros (a fit's
      // vertices far from the silhouette, the depth and the depth points have none).
      if (gv.x() == 0 && gv.y() == 0 && gv.z() == 0) continue;
      g.translation += gv;
      const Vec3d u = (fwd.vertices.row(i).transpose() - fwd.translation) / s;
      g.scale += gv.dot(u);
      const Vec3d gu = s * gv;
      const Vec3d vp = fwd.v_posed.row(i).transpose();
      Mat3d a = Mat3d::Zero();
      for (SparseRowMat::InnerIterator it(model.weights, i); it; ++it) {
        const Vec3d wg = it.value() * gu;
        s_k[it.col()] += wg * vp.transpose();
        m_k[it.col()] += wg;
        a += it.value() * fwd.global_rotations[it.col()];
      }
      g_vposed.row(i) = (a.transpose() * gu).transpose();
    }
    for (int k = 0; k < nj; ++k) {
      const Vec3d jk = fwd.rest_joints.row(k).transpose();
      g_rg[k] += s_k[k] - m_k[k] * jk.transpose();
      g_tg[k] += m_k[k];
      g_rest.row(k) -= (fwd.global_rotations[k].transpose() * m_k[k]).transpose();
    }
  }
  if (has_j) {
    for (int k = 0; k < nj; ++k) {
      const Vec3d gj = d_joints.row(k).transpose();
      g.translation += gj;
      g.scale += gj.dot(fwd.global_translations[k]);
      g_tg[k] += s * gj;
    }
  }

  // Kinematic chain, children before parents (parents[k] < k).
  std::vector<Mat3d> g_r(nj, Mat3d::Zero());
  for (int k = nj - 1; k >= 0; --k) {
    const int p = model.parents[k];
    if (p < 0) {
      g_r[k] += g_rg[k];
      g_rest.row(k) += g_tg[k].transpose();
      continue;
    }
    const Mat3d& rgp = fwd.global_rotations[p];
    g_rg[p] += g_rg[k] * fwd.local_rotations[k].transpose();
    g_r[k] += rgp.transpose() * g_rg[k];
    const Vec3d bone = (fwd.rest_joints.row(k) - fwd.rest_joints.row(p)).transpose();
    g_rg[p] += g_tg[k] * bone.transpose();
    const Vec3d back = rgp.transpose() * g_tg[k];
    g_rest.row(k) += back.transpose();
    g_rest.row(p) -= back.transpose();
    g_tg[p] += g_tg[k];
  }

  // Pose blendshapes.
  if (model.has_posedirs() && has_v) {
    Eigen::Map<const Eigen::VectorXd> flat(g_vposed.data(), 3 * nv);
    const Eigen::VectorXd g_feat = model.posedirs.transpose() * flat;
    for (int k = 1; k < nj; ++k)
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) g_r[k](r, c) += g_feat[9 * (k - 1) + 3 * r + c];
  }

  // Rotations → axis-angle, at the θ the forward pass used.
  for (int k = 0; k < nj; ++k) {
    const Vec3d theta = fwd.pose.row(k).transpose();
    Mat3d r, dr[3];
    AxisAngleToMatrixJacobian(theta, &r, dr);
    for (int c = 0; c < 3; ++c) g.pose(k, c) = (g_r[k].array() * dr[c].array()).sum();
  }

  // Shape: v_shaped feeds v_posed and the joint regressor.
  if (model.num_betas() > 0) {
    MatX3d g_vshaped = g_vposed;
    g_vshaped.noalias() += model.j_regressor.transpose() * g_rest;
    Eigen::Map<const Eigen::VectorXd> flat(g_vshaped.data(), 3 * nv);
    g.betas.noalias() = model.shapedirs.transpose() * flat;
  }
  return g;
}

int NumParams(const ArticulatedModel& model) { return model.num_betas() + 3 * model.num_joints() + 4; }

Eigen::VectorXd PackParams(const ArticulatedModel& model, const ModelParams& params) {
  const int b = model.num_betas(), nj = model.num_joints();
  Eigen::VectorXd x(NumParams(model));
  x.head(b) = PaddedBetas(model, params.betas);
  if (params.pose.rows() == 0) {
    x.segment(b, 3 * nj).setZero();
  } else {
    if (params.pose.rows() != nj)
      throw ValueError("", fmt::format("pose has {} rows but the model has {} joints", params.pose.rows(), nj), "");
    for (int k = 0; k < nj; ++k) x.segment<3>(b + 3 * k) = params.pose.row(k).transpose();
  }
  x.segment<3>(b + 3 * nj) = params.translation;
  x[b + 3 * nj + 3] = params.scale;
  return x;
}

ModelParams UnpackParams(const ArticulatedModel& model, const Eigen::VectorXd& x) {
  const int b = model.num_betas(), nj = model.num_joints();
  if (x.size() != NumParams(model))
    throw ValueError("", fmt::format("flat parameter vector has {} entries, expected {}", x.size(), NumParams(model)),
                     "use PackParams to build it");
  ModelParams p;
  p.betas = x.head(b);
  p.pose.resize(nj, 3);
  for (int k = 0; k < nj; ++k) p.pose.row(k) = x.segment<3>(b + 3 * k).transpose();
  p.translation = x.segment<3>(b + 3 * nj);
  p.scale = x[b + 3 * nj + 3];
  return p;
}

Eigen::VectorXd PackGradient(const ArticulatedModel& model, const ModelGradient& g) {
  const int b = model.num_betas(), nj = model.num_joints();
  Eigen::VectorXd x(NumParams(model));
  x.head(b) = g.betas;
  for (int k = 0; k < nj; ++k) x.segment<3>(b + 3 * k) = g.pose.row(k).transpose();
  x.segment<3>(b + 3 * nj) = g.translation;
  x[b + 3 * nj + 3] = g.scale;
  return x;
}

MatXd Jacobian(const ArticulatedModel& model, const ModelOutput& fwd, const std::vector<int>& vertex_ids,
               const std::vector<int>& joint_ids) {
  const int nv = model.num_vertices(), nj = model.num_joints(), nb = model.num_betas();
  for (int v : vertex_ids)
    if (v < 0 || v >= nv) throw ValueError("", fmt::format("vertex id {} outside [0, {})", v, nv), "");
  for (int j : joint_ids)
    if (j < 0 || j >= nj) throw ValueError("", fmt::format("joint id {} outside [0, {})", j, nj), "");
  if (fwd.vertices.rows() != nv || static_cast<int>(fwd.global_rotations.size()) != nj || fwd.pose.rows() != nj)
    throw ValueError("", "the forward output does not belong to this model", "call Forward with the same model");
  const int n_v = static_cast<int>(vertex_ids.size()), n_j = static_cast<int>(joint_ids.size());
  const int np = NumParams(model);
  const double s = fwd.scale;
  MatXd jac = MatXd::Zero(3 * (n_v + n_j), np);

  // Per selected vertex: A_i = Σ w Rg_k, unscaled output u_i.
  std::vector<Mat3d> a_i(n_v, Mat3d::Zero());
  for (int n = 0; n < n_v; ++n)
    for (SparseRowMat::InnerIterator it(model.weights, vertex_ids[n]); it; ++it)
      a_i[n] += it.value() * fwd.global_rotations[it.col()];

  std::vector<Mat3d> d_rg(nj);
  std::vector<Vec3d> d_tg(nj), d_j(nj);
  // Writes the columns of one parameter from dRg, dtg, dJ and the direct dv_posed (per vertex).
  auto emit = [&](int col, const std::function<Vec3d(int vertex)>& d_vposed, bool any_rg, bool any_j) {
    for (int n = 0; n < n_v; ++n) {
      const int i = vertex_ids[n];
      const Vec3d vp = fwd.v_posed.row(i).transpose();
      Vec3d du = a_i[n] * d_vposed(i);
      for (SparseRowMat::InnerIterator it(model.weights, i); it; ++it) {
        const int k = it.col();
        Vec3d term = d_tg[k];
        if (any_rg) term += d_rg[k] * (vp - fwd.rest_joints.row(k).transpose());
        if (any_j) term -= fwd.global_rotations[k] * d_j[k];
        du += it.value() * term;
      }
      jac.block<3, 1>(3 * n, col) = s * du;
    }
    for (int n = 0; n < n_j; ++n) jac.block<3, 1>(3 * (n_v + n), col) = s * d_tg[joint_ids[n]];
  };

  // Betas: dJ_rest/dβ_b = j_regressor · shapedirs(:, b).
  if (nb > 0) {
    for (int b = 0; b < nb; ++b) {
      MatX3d dir(nv, 3);
      for (int i = 0; i < nv; ++i) dir.row(i) = model.shapedirs.block<3, 1>(3 * i, b).transpose();
      const MatX3d dj = model.j_regressor * dir;
      for (int k = 0; k < nj; ++k) {
        d_j[k] = dj.row(k).transpose();
        d_rg[k].setZero();
        const int p = model.parents[k];
        d_tg[k] = p < 0 ? d_j[k] : Vec3d(fwd.global_rotations[p] * (d_j[k] - d_j[p]) + d_tg[p]);
      }
      emit(b, [&](int i) -> Vec3d { return model.shapedirs.block<3, 1>(3 * i, b); }, false, true);
    }
  }

  // Pose.
  std::vector<bool> in_subtree(nj);
  for (int j = 0; j < nj; ++j) {
    const Vec3d theta = fwd.pose.row(j).transpose();
    Mat3d r, dr[3];
    AxisAngleToMatrixJacobian(theta, &r, dr);
    for (int c = 0; c < 3; ++c) {
      for (int k = 0; k < nj; ++k) {
        d_j[k].setZero();
        d_rg[k].setZero();
        d_tg[k].setZero();
        in_subtree[k] = false;
      }
      for (int k = j; k < nj; ++k) {
        const int p = model.parents[k];
        if (k == j) {
          d_rg[k] = p < 0 ? dr[c] : Mat3d(fwd.global_rotations[p] * dr[c]);
          in_subtree[k] = true;
        } else if (p >= 0 && in_subtree[p]) {
          d_rg[k] = d_rg[p] * fwd.local_rotations[k];
          d_tg[k] = d_rg[p] * (fwd.rest_joints.row(k) - fwd.rest_joints.row(p)).transpose() + d_tg[p];
          in_subtree[k] = true;
        }
      }
      const bool blend = model.has_posedirs() && j > 0;
      emit(nb + 3 * j + c,
           [&](int i) -> Vec3d {
             if (!blend) return Vec3d::Zero();
             Vec3d d = Vec3d::Zero();
             for (int rr = 0; rr < 3; ++rr)
               for (int cc = 0; cc < 3; ++cc)
                 d += model.posedirs.block<3, 1>(3 * i, 9 * (j - 1) + 3 * rr + cc) * dr[c](rr, cc);
             return d;
           },
           true, false);
    }
  }

  // Translation and scale.
  for (int n = 0; n < n_v + n_j; ++n) {
    jac.block<3, 3>(3 * n, nb + 3 * nj) = Mat3d::Identity();
    const Vec3d out = n < n_v ? Vec3d(fwd.vertices.row(vertex_ids[n]).transpose())
                              : Vec3d(fwd.joints.row(joint_ids[n - n_v]).transpose());
    jac.block<3, 1>(3 * n, nb + 3 * nj + 3) = (out - fwd.translation) / s;
  }
  return jac;
}

}  // namespace paw4d::model
