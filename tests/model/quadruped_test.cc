// The built-in quadruped: closed manifold mesh, SMAL joint layout, regressor, weights, shape
// directions, presets at the documented sizes, gradients, and pictures (docs/model.md).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <random>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/image.h"
#include "core/log.h"
#include "core/mesh.h"
#include "core/raster.h"
#include "model/model.h"
#include "tests/test_util.h"

namespace paw4d::model {
namespace {

const ArticulatedModel& Quad() {
  static const ArticulatedModel model = [] {
    if (std::getenv("PAW4D_MODEL_DEBUG")) SetLogLevel(LogLevel::kDebug);
    const auto t0 = std::chrono::steady_clock::now();
    ArticulatedModel m = BuildQuadrupedModel();
    std::printf("BuildQuadrupedModel: %.2f s, %d vertices, %d faces\n",
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), m.num_vertices(),
                m.num_faces());
    return m;
  }();
  return model;
}

MatX3d Shaped(const ArticulatedModel& m, const Eigen::VectorXd& betas) {
  ModelParams p = ModelParams::Zero(m);
  p.betas = betas;
  return Forward(m, p).vertices;
}

// Shoulder height: highest vertex within 6 cm (scaled) along x of the withers joint.
double ShoulderHeight(const ArticulatedModel& m, const Eigen::VectorXd& betas) {
  ModelParams p = ModelParams::Zero(m);
  p.betas = betas;
  const ModelOutput out = Forward(m, p);
  const double x = out.joints(smal::kSpine3, 0);
  double best = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (std::abs(out.vertices(v, 0) - x) < 0.03 && std::abs(out.vertices(v, 1)) < 0.05)
      best = std::max(best, out.vertices(v, 2));
  return best;
}

// Shaded picture looking at the mesh's bounding box centre from direction `dir`; `zoom` > 1
// moves closer (around `focus` when given).
// `radius` > 0 fixes the framed radius (metres) so that several pictures share one scale.
cv::Mat Render(const MatX3d& verts, const MatX3i& faces, const Vec3d& dir, int size = 480, const MatX3d& colors = {},
               double zoom = 1.0, const Vec3d* focus = nullptr, double radius = 0) {
  const Vec3d lo = verts.colwise().minCoeff(), hi = verts.colwise().maxCoeff();
  const Vec3d centre = focus ? *focus : Vec3d(0.5 * (lo + hi));
  if (radius <= 0) radius = 0.5 * (hi - lo).norm();
  radius /= zoom;
  const Intrinsics k = Intrinsics::FromHorizontalFov(0.5, size, size);
  const Camera cam = LookAt(centre + dir.normalized() * radius / std::tan(0.25) * (zoom > 1 ? 0.8 : 1.0), centre, k);
  return ShadeMesh(cam, verts, faces, colors);
}

// A colour per joint (golden-ratio hues), blended by the skinning weights.
MatX3d WeightColors(const ArticulatedModel& m) {
  MatX3d palette(m.num_joints(), 3);
  for (int k = 0; k < m.num_joints(); ++k) {
    const double h = std::fmod(k * 0.618034, 1.0) * 6.0;
    const double x = 1 - std::abs(std::fmod(h, 2.0) - 1);
    Vec3d c = h < 1 ? Vec3d(1, x, 0) : h < 2 ? Vec3d(x, 1, 0) : h < 3 ? Vec3d(0, 1, x) : h < 4 ? Vec3d(0, x, 1) : h < 5 ? Vec3d(x, 0, 1) : Vec3d(1, 0, x);
    palette.row(k) = (0.25 + 0.75 * c.array()).matrix().transpose();
  }
  return MatXd(m.weights) * palette;
}

TEST(Quadruped, ClosedManifoldMesh) {
  const ArticulatedModel& m = Quad();
  Mesh mesh;
  mesh.vertices = m.v_template;
  mesh.faces = m.faces;
  const MeshReport r = ValidateMesh(mesh);
  EXPECT_TRUE(r.watertight()) << r.Summary();
  EXPECT_EQ(r.boundary_edges, 0);
  EXPECT_EQ(r.non_manifold_edges, 0);
  EXPECT_EQ(r.degenerate_faces, 0) << r.Summary();
  EXPECT_EQ(r.non_finite_vertices, 0);
  EXPECT_GE(m.num_vertices(), 2000);
  EXPECT_LE(m.num_vertices(), 6000);
  // Closed, consistently oriented outward: positive enclosed volume; Euler characteristic 2 (genus 0).
  double volume = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Vec3d a = m.v_template.row(m.faces(f, 0)), b = m.v_template.row(m.faces(f, 1)),
                c = m.v_template.row(m.faces(f, 2));
    volume += a.dot(b.cross(c)) / 6.0;
  }
  EXPECT_GT(volume, 0.01);  // a medium dog: a few hundredths of a cubic metre
  EXPECT_LT(volume, 0.08);
  const int euler = m.num_vertices() - m.num_faces() / 2;  // V − E + F with E = 3F/2
  EXPECT_EQ(euler, 2);
}

TEST(Quadruped, LayoutNamesAndStance) {
  const ArticulatedModel& m = Quad();
  EXPECT_EQ(m.num_joints(), 35);
  EXPECT_EQ(m.joint_names, Smal35JointNames());
  EXPECT_EQ(m.parents, Smal35Parents());
  EXPECT_GE(m.num_betas(), 8);
  EXPECT_FALSE(m.has_posedirs());
  for (const char* name : {"body_length", "leg_length", "girth", "neck_length", "head_size", "snout_length",
                           "ear_size", "tail_length"})
    EXPECT_GE(m.ShapeIndex(name), 0) << name;
  // Standing on z = 0, x forward (head ahead of the tail), symmetric in y.
  EXPECT_NEAR(m.v_template.col(2).minCoeff(), 0.0, 0.004);
  const MatX3d j = QuadrupedRestJoints();
  EXPECT_GT(j(smal::kHead, 0), j(smal::kTail7, 0) + 0.8);
  EXPECT_NEAR(m.v_template.col(1).maxCoeff(), -m.v_template.col(1).minCoeff(), 0.01);
  EXPECT_NEAR(ShoulderHeight(m, Eigen::VectorXd::Zero(m.num_betas())), 0.6, 0.05);
}

TEST(Quadruped, RegressorReproducesJoints) {
  const ArticulatedModel& m = Quad();
  const MatX3d regressed = m.j_regressor * m.v_template;
  EXPECT_LT((regressed - QuadrupedRestJoints()).cwiseAbs().maxCoeff(), 1e-9);
  for (int k = 0; k < m.num_joints(); ++k) {
    EXPECT_NEAR(m.j_regressor.row(k).sum(), 1.0, 1e-9);
    for (SparseRowMat::InnerIterator it(m.j_regressor, k); it; ++it) EXPECT_GE(it.value(), 0.0);
  }
}

TEST(Quadruped, WeightsAreSparseSmoothAndCoverEveryJoint) {
  const ArticulatedModel& m = Quad();
  std::vector<double> max_w(m.num_joints(), 0.0);
  for (int v = 0; v < m.num_vertices(); ++v) {
    EXPECT_LE(m.weights.row(v).nonZeros(), 4);
    EXPECT_NEAR(m.weights.row(v).sum(), 1.0, 1e-9);
    for (SparseRowMat::InnerIterator it(m.weights, v); it; ++it) max_w[it.col()] = std::max(max_w[it.col()], it.value());
  }
  for (int k = 0; k < m.num_joints(); ++k) EXPECT_GT(max_w[k], 0.3) << m.joint_names[k];  // every joint drives a part
  // Smooth: neighbouring vertices never differ by more than 0.65 in any joint weight.
  const MatXd dense = MatXd(m.weights);
  double worst = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      worst = std::max(worst, (dense.row(m.faces(f, c)) - dense.row(m.faces(f, (c + 1) % 3))).cwiseAbs().maxCoeff());
  EXPECT_LT(worst, 0.65);  // a seam would jump by ~1; joint blends span a few edges
}

// LBS bounds every posed edge (a, b): with G_k(x) = Rg_k (x − J_k) + tg_k and c_k = w_ak − w_bk,
// u_a − u_b = Σ_k w_ak (G_k a − G_k b) + Σ_k c_k G_k b. The first sum is a convex combination of
// rigid images of a − b (norm ≤ |a − b|); the second has Σ c_k = 0, so it is σ (ȳ₊ − ȳ₋) with
// σ = ½ Σ |c_k| and ȳ± convex combinations of the G_k b with c_k ≷ 0: norm ≤ σ · max |G_k b − G_j b|.
// So |u_a − u_b| ≤ |a − b| + σ D_ab, edge by edge (a, b = v_posed; no hand-picked factor).
TEST(Quadruped, BendingJointsStretchEachEdgeWithinItsLbsBound) {
  const ArticulatedModel& m = Quad();
  ModelParams p = ModelParams::Zero(m);
  p.pose.row(8) << 0, -1.0, 0;   // left elbow
  p.pose.row(18) << 0, 1.0, 0;   // left stifle
  p.pose.row(15) << 0, 0.5, 0.4;  // neck
  p.pose.row(26) << 0, 0, 0.6;   // tail
  const ModelOutput out = Forward(m, p);
  auto bone = [&](int k, const Vec3d& x) {
    return Vec3d(out.global_rotations[k] * (x - out.rest_joints.row(k).transpose()) + out.global_translations[k]);
  };
  const MatXd w = MatXd(m.weights);
  int stretched = 0;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int a = m.faces(f, c), b = m.faces(f, (c + 1) % 3);
      const Vec3d va = out.v_posed.row(a).transpose(), vb = out.v_posed.row(b).transpose();
      double sigma = 0, spread = 0;
      for (int k = 0; k < m.num_joints(); ++k) {
        const double ck = w(a, k) - w(b, k);
        sigma += 0.5 * std::abs(ck);
        if (ck == 0) continue;
        for (int j = 0; j < m.num_joints(); ++j)
          if ((w(a, j) - w(b, j)) * ck < 0) spread = std::max(spread, (bone(k, vb) - bone(j, vb)).norm());
      }
      const double posed = (out.vertices.row(a) - out.vertices.row(b)).norm();
      ASSERT_LE(posed, (va - vb).norm() + sigma * spread + 1e-12) << "edge " << a << "-" << b;
      stretched += posed > (va - vb).norm() * (1 + 1e-9);
    }
  EXPECT_GT(stretched, 0);  // the pose does bend the mesh somewhere
}

// docs (model frame): x forward, y left, z up. Every "left_*" joint of the built-in model lies at
// +y and mirrors its "right_*" twin across y = 0, and the vertices a left joint drives most lie at +y.
TEST(Quadruped, LeftJointsAreAtPlusYAndMirrorTheRightOnes) {
  const ArticulatedModel& m = Quad();
  const MatX3d joints = m.j_regressor * m.v_template;
  int pairs = 0;
  for (int k = 0; k < m.num_joints(); ++k) {
    const std::string& name = m.joint_names[k];
    if (name.rfind("left_", 0) != 0) continue;
    const int r = m.JointIndex("right_" + name.substr(5));
    ASSERT_GE(r, 0) << name;
    EXPECT_GT(joints(k, 1), 0.02) << name;
    EXPECT_NEAR(joints(r, 1), -joints(k, 1), 1e-9) << name;
    EXPECT_NEAR(joints(r, 0), joints(k, 0), 1e-9) << name;
    EXPECT_NEAR(joints(r, 2), joints(k, 2), 1e-9) << name;
    ++pairs;
  }
  EXPECT_EQ(pairs, 9);  // 4 per leg side pair × 2 (front, hind) + the ears
  for (int v = 0; v < m.num_vertices(); ++v) {
    Eigen::Index best;
    MatXd(m.weights.row(v)).row(0).maxCoeff(&best);
    if (m.joint_names[best].rfind("left_", 0) == 0) {
      EXPECT_GT(m.v_template(v, 1), 0.0) << "vertex " << v << " of " << m.joint_names[best];
    }
  }
  EXPECT_GT(joints(m.JointIndex("head"), 0), joints(0, 0));  // x forward
  EXPECT_GT(joints(m.JointIndex("head"), 2), joints(m.JointIndex("left_front_foot"), 2));  // z up
}

TEST(Quadruped, ShapeDirectionsDoWhatTheirNamesSay) {
  const ArticulatedModel& m = Quad();
  const int nb = m.num_betas();
  auto unit = [&](const char* name, double v) {
    Eigen::VectorXd b = Eigen::VectorXd::Zero(nb);
    b[m.ShapeIndex(name)] = v;
    return b;
  };
  auto joints = [&](const Eigen::VectorXd& b) {
    ModelParams p = ModelParams::Zero(m);
    p.betas = b;
    return Forward(m, p).joints;
  };
  const MatX3d j0 = joints(Eigen::VectorXd::Zero(nb));
  for (int b = 0; b < nb; ++b) EXPECT_GT(m.shapedirs.col(b).norm(), 0.01) << m.shape_names[b];
  // Leg length: the front leg chain grows by ≈ 15 % per unit and the feet stay on the ground.
  const MatX3d jl = joints(unit("leg_length", 1));
  const double l0 = (j0.row(7) - j0.row(8)).norm() + (j0.row(8) - j0.row(9)).norm();
  const double l1 = (jl.row(7) - jl.row(8)).norm() + (jl.row(8) - jl.row(9)).norm();
  EXPECT_NEAR(l1 / l0, 1.15, 0.03);
  EXPECT_NEAR(Shaped(m, unit("leg_length", 1)).col(2).minCoeff(), 0.0, 0.01);
  // Body length: root to withers grows.
  const MatX3d jb = joints(unit("body_length", 1));
  EXPECT_GT((jb.row(6) - jb.row(0)).norm(), 1.08 * (j0.row(6) - j0.row(0)).norm());
  // Tail length: root of the tail to the last tail joint grows.
  const MatX3d jt = joints(unit("tail_length", 1));
  EXPECT_GT((jt.row(31) - jt.row(25)).norm(), 1.15 * (j0.row(31) - j0.row(25)).norm());
  // Neck length.
  const MatX3d jn = joints(unit("neck_length", 1));
  EXPECT_GT((jn.row(16) - jn.row(15)).norm(), 1.12 * (j0.row(16) - j0.row(15)).norm());
  // Girth: the belly gets wider (vertices within 3 cm of the spine0 joint along x).
  const double x_belly = j0(smal::kSpine0, 0);
  auto width = [&](const MatX3d& v) {
    double lo = 0, hi = 0;
    for (int i = 0; i < v.rows(); ++i)
      if (std::abs(m.v_template(i, 0) - x_belly) < 0.03) {
        lo = std::min(lo, v(i, 1));
        hi = std::max(hi, v(i, 1));
      }
    return hi - lo;
  };
  EXPECT_GT(width(Shaped(m, unit("girth", 1))), 1.08 * width(m.v_template));
  // Snout: the nose tip moves forward; ears grow; overall size scales by 1.25.
  const MatX3d vs = Shaped(m, unit("snout_length", 1));
  EXPECT_GT(vs.col(0).maxCoeff(), m.v_template.col(0).maxCoeff() + 0.02);
  EXPECT_GT(Shaped(m, unit("ear_size", 1)).col(2).maxCoeff(), m.v_template.col(2).maxCoeff() + 0.015);
  EXPECT_LT((Shaped(m, unit("overall_size", 1)) - 1.25 * m.v_template).cwiseAbs().maxCoeff(), 1e-9);
}

TEST(Quadruped, PresetsHaveSpeciesSizesAndStayOnTheGround) {
  const ArticulatedModel& m = Quad();
  const std::map<std::string, std::pair<double, double>> shoulder = {
      {"dog", {0.50, 0.65}}, {"fox", {0.35, 0.50}}, {"puma", {0.60, 0.90}}, {"bear", {0.90, 1.50}},
      {"horse", {1.40, 1.70}}};
  for (const auto& [name, range] : shoulder) {
    ASSERT_TRUE(m.presets.count(name)) << name;
    const Eigen::VectorXd& b = m.Preset(name);
    const double h = ShoulderHeight(m, b);
    EXPECT_GE(h, range.first) << name;
    EXPECT_LE(h, range.second) << name;
    const MatX3d v = Shaped(m, b);
    EXPECT_NEAR(v.col(2).minCoeff(), 0.0, 0.02 * h) << name;
    Mesh mesh;
    mesh.vertices = v;
    mesh.faces = m.faces;
    EXPECT_EQ(ValidateMesh(mesh).degenerate_faces, 0) << name;
    std::printf("%-6s shoulder %.3f m, length %.3f m\n", name.c_str(), h, v.col(0).maxCoeff() - v.col(0).minCoeff());
  }
  EXPECT_THROW(m.Preset("unicorn"), ValueError);
}

TEST(Quadruped, GradientsMatchFiniteDifferences) {
  const ArticulatedModel& m = Quad();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  ModelParams p = ModelParams::Zero(m);
  for (int b = 0; b < m.num_betas(); ++b) p.betas[b] = 0.5 * u(rng);
  for (int k = 0; k < m.num_joints(); ++k) p.pose.row(k) << 0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng);
  p.translation << 0.2, -0.1, 0.05;
  p.scale = 0.8;
  MatX3d gv(m.num_vertices(), 3), gj(m.num_joints(), 3);
  for (int i = 0; i < gv.rows(); ++i) gv.row(i) << u(rng), u(rng), u(rng);
  for (int i = 0; i < gj.rows(); ++i) gj.row(i) << u(rng), u(rng), u(rng);
  const ModelOutput out = Forward(m, p);
  const Eigen::VectorXd g = PackGradient(m, Backward(m, out, gv, gj));
  const Eigen::VectorXd x = PackParams(m, p);
  auto loss = [&](const Eigen::VectorXd& y) {
    const ModelOutput o = Forward(m, UnpackParams(m, y));
    return (o.vertices.array() * gv.array()).sum() + (o.joints.array() * gj.array()).sum();
  };
  const double h = 1e-6;
  for (int i = 0; i < x.size(); ++i) {
    Eigen::VectorXd xp = x, xm = x;
    xp[i] += h;
    xm[i] -= h;
    const double fd = (loss(xp) - loss(xm)) / (2 * h);
    EXPECT_NEAR(g[i], fd, 1e-5 * std::max(1.0, std::abs(fd))) << "parameter " << i;
  }
}

TEST(Quadruped, DeterministicAndLoadsThroughTheSameLoader) {
  const ArticulatedModel& m = Quad();
  const ArticulatedModel again = BuildQuadrupedModel();
  EXPECT_EQ(again.v_template, m.v_template);  // bit-identical
  EXPECT_EQ(again.faces, m.faces);
  EXPECT_EQ(again.shapedirs, m.shapedirs);
  EXPECT_EQ(MatXd(again.weights), MatXd(m.weights));
  EXPECT_EQ(MatXd(again.j_regressor), MatXd(m.j_regressor));
  paw4d::testing::TempDir dir;
  SaveModel(dir / "quad.npz", m);
  const ArticulatedModel back = LoadModel(dir / "quad.npz");
  EXPECT_EQ(back.v_template, m.v_template);
  EXPECT_EQ(back.units, "metres");
  EXPECT_EQ(back.presets.size(), 5u);
  ModelParams p = ModelParams::Zero(m);
  p.betas = m.Preset("horse");
  p.pose.row(8) << 0.1, -0.7, 0.2;
  EXPECT_EQ(Forward(back, p).vertices, Forward(m, p).vertices);
}

// Renders the pictures of docs/model.md; writes them when PAW4D_MODEL_PICTURES names a folder.
TEST(Quadruped, Pictures) {
  const ArticulatedModel& m = Quad();
  const char* dir = std::getenv("PAW4D_MODEL_PICTURES");
  std::vector<cv::Mat> row;
  auto add = [&](const MatX3d& v, const Vec3d& view) {
    cv::Mat img = Render(v, m.faces, view, 400);
    cv::Mat mask;
    cv::cvtColor(img, mask, cv::COLOR_BGR2GRAY);
    EXPECT_GT(cv::countNonZero(mask < 250), 400 * 400 / 50);  // the animal covers a real part of the view
    row.push_back(img);
  };
  add(m.v_template, Vec3d(0.15, 1, 0.25));
  add(m.v_template, Vec3d(1, 0.6, 0.4));
  add(m.v_template, Vec3d(-1, -0.8, 0.5));
  ModelParams p = ModelParams::Zero(m);
  p.pose.row(8) << 0, -0.9, 0;
  p.pose.row(9) << 0, 0.6, 0;
  p.pose.row(18) << 0, 0.5, 0;
  p.pose.row(15) << 0, 0.3, 0.5;
  p.pose.row(16) << 0, 0.2, 0.2;
  p.pose.row(25) << 0, -0.4, 0.3;
  p.pose.row(32) << 0, 0.35, 0;
  add(Forward(m, p).vertices, Vec3d(0.3, 1, 0.3));
  cv::Mat top, grid;
  cv::hconcat(std::vector<cv::Mat>(row.begin(), row.begin() + 2), top);
  cv::Mat bottom;
  cv::hconcat(std::vector<cv::Mat>(row.begin() + 2, row.end()), bottom);
  cv::vconcat(top, bottom, grid);
  std::vector<cv::Mat> presets;
  const MatX3d horse = Shaped(m, m.Preset("horse"));
  const double common = 0.5 * (horse.colwise().maxCoeff() - horse.colwise().minCoeff()).norm();
  for (const char* name : {"fox", "dog", "puma", "bear", "horse"}) {
    const MatX3d v = Shaped(m, m.Preset(name));
    // Same scale for all; each stands on the picture's ground line.
    const Vec3d focus(0.5 * (v.col(0).maxCoeff() + v.col(0).minCoeff()), 0, 0.5 * (horse.col(2).maxCoeff()));
    presets.push_back(Render(v, m.faces, Vec3d(0.2, 1, 0.15), 320, {}, 1.0, &focus, common * 0.85));
  }
  cv::Mat preset_row;
  cv::hconcat(presets, preset_row);
  // Skinning weights (a colour per joint) and a close-up of the head.
  cv::Mat weights_pair, weights_a = Render(m.v_template, m.faces, Vec3d(0.15, 1, 0.25), 400, WeightColors(m));
  cv::Mat weights_b = Render(m.v_template, m.faces, Vec3d(-0.5, -1, -0.3), 400, WeightColors(m));
  cv::hconcat(weights_a, weights_b, weights_pair);
  const Vec3d head = QuadrupedRestJoints().row(smal::kHead).transpose();
  cv::Mat head_pair;
  cv::hconcat(Render(m.v_template, m.faces, Vec3d(0.3, 1, 0.2), 400, {}, 4.0, &head),
              Render(m.v_template, m.faces, Vec3d(1, 0.5, 0.3), 400, {}, 4.0, &head), head_pair);
  if (dir) {
    WritePng(fs::path(dir) / "model_views.png", grid);
    WritePng(fs::path(dir) / "model_presets.png", preset_row);
    WritePng(fs::path(dir) / "model_weights.png", weights_pair);
    WritePng(fs::path(dir) / "model_head.png", head_pair);
  }
}

}  // namespace
}  // namespace paw4d::model
