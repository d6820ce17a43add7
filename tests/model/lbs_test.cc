// LBS: zero pose reproduces the template, the kinematic chain matches a direct rigid-transform
// reference, and Backward / Jacobian match central finite differences.
#include <gtest/gtest.h>

#include <random>

#include "core/errors.h"

#include "model/model.h"
#include "tests/model/random_model.h"

namespace paw4d::model {
namespace {

using testing::RandomModel;
using testing::RandomParams;

// L = <gV, V> + <gJ, J>.
double Loss(const ArticulatedModel& m, const ModelParams& p, const MatX3d& gv, const MatX3d& gj) {
  const ModelOutput out = Forward(m, p);
  return (out.vertices.array() * gv.array()).sum() + (out.joints.array() * gj.array()).sum();
}

void RandomFill(MatX3d* m, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < m->rows(); ++i) m->row(i) << u(rng), u(rng), u(rng);
}

TEST(Rodrigues, MatchesAngleAxisAndDerivatives) {
  const std::vector<Vec3d> cases = {Vec3d(0, 0, 0), Vec3d(1e-9, -2e-9, 3e-9), Vec3d(1e-4, 2e-3, -3e-3),
                                    Vec3d(0.3, -0.2, 0.5), Vec3d(2.0, 1.0, -0.5), Vec3d(0, 0, 3.1)};
  for (const Vec3d& w : cases) {
    Mat3d ref = w.norm() > 0 ? Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() : Mat3d::Identity();
    EXPECT_LT((AxisAngleToMatrix(w) - ref).norm(), 1e-12) << w.transpose();
    Mat3d r, dr[3];
    AxisAngleToMatrixJacobian(w, &r, dr);
    EXPECT_LT((r - ref).norm(), 1e-12);
    const double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      Vec3d wp = w, wm = w;
      wp[c] += h;
      wm[c] -= h;
      const Mat3d fd = (AxisAngleToMatrix(wp) - AxisAngleToMatrix(wm)) / (2 * h);
      EXPECT_LT((fd - dr[c]).norm(), 1e-8) << "angle " << w.transpose() << " component " << c;
    }
    if (w.norm() > 1e-6 && w.norm() < 3.1) {
      EXPECT_LT((MatrixToAxisAngle(ref) - w).norm(), 1e-9);
    }
  }
}

TEST(Lbs, ZeroPoseReproducesTemplate) {
  const ArticulatedModel m = RandomModel();
  const ModelOutput out = Forward(m, ModelParams::Zero(m));
  EXPECT_LT((out.vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-14);
  const MatX3d joints = m.j_regressor * m.v_template;
  EXPECT_LT((out.joints - joints).cwiseAbs().maxCoeff(), 1e-14);
  // Empty pose and betas mean zero.
  ModelParams empty;
  EXPECT_LT((Forward(m, empty).vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-14);
}

// The pose-blendshape layout of docs/formats/model.md: posedirs row 3v + c, column
// 9(k − 1) + 3r + cc holds the effect of (R_k − I)(r, cc) on coordinate c of vertex v. One unit
// entry per probe, a rotation about z by a (so (R − I)(0, 1) = −sin a but (1, 0) = +sin a: a
// transposed or column-major layout changes the sign or moves the effect), checked on v_posed.
TEST(Lbs, PoseBlendshapeLayoutIsRowMajorPerJoint) {
  ArticulatedModel m = RandomModel(40, 5, /*with_posedirs=*/false);
  const int nv = m.num_vertices(), nj = m.num_joints();
  ASSERT_GE(nj, 3);
  const double a = 0.7;
  const Mat3d r_minus_i = Eigen::AngleAxisd(a, Vec3d::UnitZ()).toRotationMatrix() - Mat3d::Identity();
  struct Probe {
    int vertex, coord, joint, r, cc;
  };
  for (const Probe& pr : {Probe{3, 0, 1, 0, 1}, Probe{17, 2, 2, 1, 0}, Probe{39, 1, nj - 1, 0, 0}}) {
    m.posedirs = MatXd::Zero(3 * nv, 9 * (nj - 1));
    m.posedirs(3 * pr.vertex + pr.coord, 9 * (pr.joint - 1) + 3 * pr.r + pr.cc) = 1.0;
    ModelParams p = ModelParams::Zero(m);
    p.pose.row(pr.joint) << 0, 0, a;
    const ModelOutput out = Forward(m, p);
    MatX3d expected = m.v_template;
    expected(pr.vertex, pr.coord) += r_minus_i(pr.r, pr.cc);
    EXPECT_LT((out.v_posed - expected).cwiseAbs().maxCoeff(), 1e-15)
        << "vertex " << pr.vertex << " coord " << pr.coord << " joint " << pr.joint;
  }
}

TEST(Lbs, ShapeBlendAndTranslationScale) {
  const ArticulatedModel m = RandomModel();
  ModelParams p = ModelParams::Zero(m);
  p.betas[2] = 0.7;
  p.translation = Vec3d(1, 2, 3);
  p.scale = 2.0;
  const ModelOutput out = Forward(m, p);
  for (int i = 0; i < m.num_vertices(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double expect = 2.0 * (m.v_template(i, c) + 0.7 * m.shapedirs(3 * i + c, 2)) + p.translation[c];
      EXPECT_NEAR(out.vertices(i, c), expect, 1e-12);
    }
}

// Reference: each vertex transformed by Σ w_k T_k with T_k = Π (rigid about the rest joint).
TEST(Lbs, MatchesDirectRigidChain) {
  ArticulatedModel m = RandomModel(40, 5, /*with_posedirs=*/false);
  const ModelParams p = RandomParams(m);
  const ModelOutput out = Forward(m, p);
  const int nj = m.num_joints();
  MatX3d v_shaped = m.v_template;
  for (int i = 0; i < m.num_vertices(); ++i)
    for (int c = 0; c < 3; ++c) v_shaped(i, c) += m.shapedirs.row(3 * i + c).dot(p.betas);
  const MatX3d rest = m.j_regressor * v_shaped;
  std::vector<Isometry3d> world(nj);
  for (int k = 0; k < nj; ++k) {
    Isometry3d local = Isometry3d::Identity();
    local.translate(Vec3d(rest.row(k).transpose()));
    local.rotate(Eigen::AngleAxisd(p.pose.row(k).norm(), p.pose.row(k).normalized().transpose()));
    local.translate(Vec3d(-rest.row(k).transpose()));
    world[k] = m.parents[k] < 0 ? local : world[m.parents[k]] * local;
  }
  for (int i = 0; i < m.num_vertices(); ++i) {
    Vec3d v = Vec3d::Zero();
    for (SparseRowMat::InnerIterator it(m.weights, i); it; ++it) v += it.value() * (world[it.col()] * Vec3d(v_shaped.row(i).transpose()));
    const Vec3d expect = p.scale * v + p.translation;
    EXPECT_LT((out.vertices.row(i).transpose() - expect).norm(), 1e-12);
  }
  for (int k = 0; k < nj; ++k) {
    const Vec3d expect = p.scale * (world[k] * Vec3d(rest.row(k).transpose())) + p.translation;
    EXPECT_LT((out.joints.row(k).transpose() - expect).norm(), 1e-12);
  }
}

void CheckGradients(const ArticulatedModel& m, const ModelParams& p, double tol) {
  MatX3d gv(m.num_vertices(), 3), gj(m.num_joints(), 3);
  RandomFill(&gv, 3);
  RandomFill(&gj, 4);
  const ModelOutput out = Forward(m, p);
  const ModelGradient g = Backward(m, out, gv, gj);
  const Eigen::VectorXd analytic = PackGradient(m, g);
  const Eigen::VectorXd x = PackParams(m, p);
  auto unpack = [&](const Eigen::VectorXd& v) {  // PackParams leaves the fixed offsets out
    ModelParams q = UnpackParams(m, v);
    q.offsets = p.offsets;
    return q;
  };
  const double h = 1e-6;
  double max_err = 0, max_mag = 0;
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (Loss(m, unpack(xp), gv, gj) - Loss(m, unpack(xm), gv, gj)) / (2 * h);
    max_err = std::max(max_err, std::abs(fd - analytic[i]));
    max_mag = std::max(max_mag, std::abs(fd));
    EXPECT_NEAR(analytic[i], fd, tol * std::max(1.0, std::abs(fd))) << "parameter " << i;
  }
  EXPECT_GT(max_mag, 1e-3);  // the check is not vacuous

  // Jacobian of every vertex and joint: J^T g == the VJP, and columns == finite differences.
  std::vector<int> vids(m.num_vertices()), jids(m.num_joints());
  for (int i = 0; i < m.num_vertices(); ++i) vids[i] = i;
  for (int k = 0; k < m.num_joints(); ++k) jids[k] = k;
  const MatXd jac = Jacobian(m, out, vids, jids);
  Eigen::VectorXd gflat(jac.rows());
  for (int i = 0; i < m.num_vertices(); ++i) gflat.segment<3>(3 * i) = gv.row(i).transpose();
  for (int k = 0; k < m.num_joints(); ++k) gflat.segment<3>(3 * (m.num_vertices() + k)) = gj.row(k).transpose();
  const Eigen::VectorXd jtg = jac.transpose() * gflat;
  EXPECT_LT((jtg - analytic).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, analytic.cwiseAbs().maxCoeff()));
  for (int col : {0, static_cast<int>(x.size()) / 2, static_cast<int>(x.size()) - 1}) {
    Eigen::VectorXd xp = x, xm = x;
    xp[col] += h;
    xm[col] -= h;
    const ModelOutput op = Forward(m, unpack(xp)), om = Forward(m, unpack(xm));
    for (int i = 0; i < m.num_vertices(); ++i)
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(jac(3 * i + c, col), (op.vertices(i, c) - om.vertices(i, c)) / (2 * h), tol);
  }
}

TEST(Lbs, BackwardMatchesFiniteDifferences) {
  const ArticulatedModel m = RandomModel();
  CheckGradients(m, RandomParams(m), 1e-6);
}

TEST(Lbs, BackwardWithoutPosedirsAndLargeAngles) {
  const ArticulatedModel m = RandomModel(30, 3, false, 5);
  CheckGradients(m, RandomParams(m, 99, 2.5), 1e-6);
}

TEST(Lbs, BackwardAtZeroPose) {
  const ArticulatedModel m = RandomModel();
  ModelParams p = ModelParams::Zero(m);
  CheckGradients(m, p, 1e-6);
}

// Instance offsets: the posed offset is the vertex's skinning linear part applied to it
// (independent formula from the global rotations), joints do not move, gradients still exact.
TEST(Lbs, OffsetsAreSkinnedWithoutMovingJoints) {
  const ArticulatedModel m = RandomModel();
  ModelParams p = RandomParams(m);
  const ModelOutput base = Forward(m, p);
  p.offsets = MatX3d(m.num_vertices(), 3);
  RandomFill(&p.offsets, 7);
  p.offsets *= 0.05;
  const ModelOutput with = Forward(m, p);
  EXPECT_LT((with.joints - base.joints).cwiseAbs().maxCoeff(), 1e-12);
  for (int i = 0; i < m.num_vertices(); ++i) {
    Mat3d a = Mat3d::Zero();
    for (SparseRowMat::InnerIterator it(m.weights, i); it; ++it) a += it.value() * base.global_rotations[it.col()];
    const Vec3d expect = base.vertices.row(i).transpose() + p.scale * a * p.offsets.row(i).transpose();
    EXPECT_LT((with.vertices.row(i).transpose() - expect).norm(), 1e-12);
  }
  CheckGradients(m, p, 1e-6);
  p.offsets = MatX3d::Zero(m.num_vertices() + 1, 3);
  EXPECT_THROW(Forward(m, p), ValueError);
  p.offsets = MatX3d::Zero(m.num_vertices(), 3);
  p.offsets(0, 0) = std::nan("");
  EXPECT_THROW(Forward(m, p), ValueError);
}

TEST(Lbs, EmptyUpstreamGradients) {
  const ArticulatedModel m = RandomModel();
  const ModelOutput out = Forward(m, RandomParams(m));
  const ModelGradient g = Backward(m, out, MatX3d(), MatX3d());
  EXPECT_EQ(g.betas.norm(), 0.0);
  EXPECT_EQ(g.pose.norm(), 0.0);
  MatX3d gj = MatX3d::Zero(m.num_joints(), 3);
  gj(3, 1) = 1.0;  // only joints: translation gradient is that joint's
  const ModelGradient g2 = Backward(m, out, MatX3d(), gj);
  EXPECT_NEAR(g2.translation.y(), 1.0, 1e-15);
}

TEST(Lbs, PackUnpackRoundTrip) {
  const ArticulatedModel m = RandomModel();
  const ModelParams p = RandomParams(m);
  const ModelParams q = UnpackParams(m, PackParams(m, p));
  EXPECT_EQ(q.betas, p.betas);
  EXPECT_EQ(q.pose, p.pose);
  EXPECT_EQ(q.translation, p.translation);
  EXPECT_EQ(q.scale, p.scale);
  EXPECT_EQ(PackParams(m, p).size(), NumParams(m));
}

TEST(Lbs, RejectsBadParams) {
  const ArticulatedModel m = RandomModel();
  ModelParams p = ModelParams::Zero(m);
  p.pose = MatX3d::Zero(3, 3);
  EXPECT_THROW(Forward(m, p), ValueError);
  p = ModelParams::Zero(m);
  p.betas = Eigen::VectorXd::Zero(m.num_betas() + 1);
  EXPECT_THROW(Forward(m, p), ValueError);
  p = ModelParams::Zero(m);
  p.pose(2, 1) = std::nan("");
  EXPECT_THROW(Forward(m, p), ValueError);
  p = ModelParams::Zero(m);
  p.scale = 0;
  EXPECT_THROW(Forward(m, p), ValueError);
  // A forward output of another model.
  const ArticulatedModel other = RandomModel(20, 5, true, 9);
  const ModelOutput out_other = Forward(other, ModelParams::Zero(other));
  EXPECT_THROW(Backward(m, out_other, MatX3d(), MatX3d()), ValueError);
  EXPECT_THROW(Jacobian(m, out_other, {0}, {}), ValueError);
  EXPECT_THROW(Jacobian(m, Forward(m, ModelParams::Zero(m)), {m.num_vertices()}, {}), ValueError);
  // Shorter betas are zero-padded.
  p = ModelParams::Zero(m);
  p.betas = Eigen::VectorXd::Ones(2);
  EXPECT_EQ(Forward(m, p).betas.size(), m.num_betas());
}

}  // namespace
}  // namespace paw4d::model
