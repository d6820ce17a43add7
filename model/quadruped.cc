// The built-in procedural quadruped (docs/model.md): a 35-joint SMAL-layout skeleton of a
// medium dog in metres, a smooth union of SDF primitives along its bones polygonised into a
// closed manifold mesh, skinning weights from part labels smoothed over the surface, a joint
// regressor whose weighted vertex centroids are the rest joints, and linear shape directions
// made by deforming the rest mesh bone by bone.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>

#include "core/errors.h"
#include "core/log.h"
#include "geometry/meshing.h"
#include "geometry/sdf.h"
#include "model/model.h"

namespace paw4d::model {
namespace {

namespace s = smal;
constexpr int kJ = kSmalNumJoints;

// ---- Skeleton (metres; x forward, y left, z up; ground z = 0) ------------------------------

std::vector<Vec3d> RestJoints() {
  std::vector<Vec3d> j(kJ);
  j[0] = {-0.30, 0, 0.450};   // root (hips)
  j[1] = {-0.20, 0, 0.460};   // pelvis0
  j[2] = {-0.09, 0, 0.465};   // spine
  j[3] = {0.02, 0, 0.470};    // spine0
  j[4] = {0.12, 0, 0.475};    // spine1
  j[5] = {0.21, 0, 0.480};    // spine2
  j[6] = {0.29, 0, 0.480};    // spine3 (withers)
  for (int side = 0; side < 2; ++side) {
    const double y = side == 0 ? 1.0 : -1.0;
    const int f = side == 0 ? 7 : 11;   // front leg1
    const int h = side == 0 ? 17 : 21;  // hind leg1
    j[f + 0] = {0.270, 0.085 * y, 0.410};  // shoulder
    j[f + 1] = {0.235, 0.090 * y, 0.290};  // elbow
    j[f + 2] = {0.265, 0.090 * y, 0.085};  // wrist
    j[f + 3] = {0.310, 0.090 * y, 0.030};  // front foot (paw)
    j[h + 0] = {-0.300, 0.080 * y, 0.425};  // hip
    j[h + 1] = {-0.200, 0.095 * y, 0.300};  // stifle (knee)
    j[h + 2] = {-0.320, 0.095 * y, 0.125};  // hock
    j[h + 3] = {-0.290, 0.095 * y, 0.030};  // hind foot (paw)
  }
  j[15] = {0.370, 0, 0.570};  // neck
  j[16] = {0.500, 0, 0.720};  // head
  // Tail: 7 joints curving back and down.
  const double tx[7] = {-0.400, -0.450, -0.495, -0.535, -0.570, -0.600, -0.625};
  const double tz[7] = {0.490, 0.475, 0.455, 0.430, 0.400, 0.365, 0.325};
  for (int t = 0; t < 7; ++t) j[25 + t] = {tx[t], 0, tz[t]};
  j[32] = {0.530, 0, 0.700};       // mouth (jaw hinge)
  j[33] = {0.495, 0.045, 0.775};   // left ear (base)
  j[34] = {0.495, -0.045, 0.775};  // right ear
  return j;
}

// Points that are not joints but shape the surface.
struct Landmarks {
  Vec3d nose, chin, tail_tip, ear_tip[2];
};
Landmarks RestLandmarks() {
  Landmarks l;
  l.nose = {0.680, 0, 0.730};
  l.chin = {0.650, 0, 0.695};
  l.tail_tip = {-0.645, 0, 0.285};
  l.ear_tip[0] = {0.475, 0.070, 0.885};
  l.ear_tip[1] = {0.475, -0.070, 0.885};
  return l;
}

geometry::SdfUnion BuildShape(const std::vector<Vec3d>& j, const Landmarks& l) {
  geometry::SdfUnion sh;
  using P = geometry::SdfPrimitive;
  // Torso: a chain of round cones along the spine plus chest, belly and rump volumes.
  const double spine_r[7] = {0.085, 0.088, 0.090, 0.092, 0.094, 0.096, 0.096};
  for (int k = 0; k < 6; ++k) sh.Add(P::RoundCone(j[k], j[k + 1], spine_r[k], spine_r[k + 1], 0.05, k));
  sh.Add(P::Ellipsoid(j[5] + Vec3d(-0.005, 0, -0.065), {0.165, 0.100, 0.145}, 0.06, s::kSpine2));  // deep chest
  sh.Add(P::Ellipsoid(j[4] + Vec3d(-0.040, 0, -0.045), {0.120, 0.095, 0.120}, 0.06, s::kSpine1));
  sh.Add(P::Ellipsoid(j[3] + Vec3d(-0.080, 0, -0.030), {0.150, 0.090, 0.105}, 0.06, s::kSpine0));  // tucked belly
  sh.Add(P::Ellipsoid(j[0] + Vec3d(0.015, 0, 0.000), {0.120, 0.095, 0.100}, 0.06, s::kRoot));     // rump
  // Neck and head.
  sh.Add(P::RoundCone(j[6], j[15], 0.090, 0.068, 0.05, s::kSpine3));
  sh.Add(P::RoundCone(j[15], j[16], 0.068, 0.056, 0.04, s::kNeck));
  sh.Add(P::Ellipsoid(j[16] + Vec3d(0.005, 0, 0.020), {0.082, 0.064, 0.064}, 0.04, s::kHead));  // skull
  sh.Add(P::RoundCone(j[16] + Vec3d(0.055, 0, 0.020), l.nose, 0.043, 0.025, 0.03, s::kHead));  // upper snout
  sh.Add(P::Ellipsoid(l.nose + Vec3d(0.002, 0, 0.002), {0.020, 0.020, 0.017}, 0.01, s::kHead));  // nose pad
  sh.Add(P::RoundCone(j[32] + Vec3d(0.010, 0, -0.005), l.chin, 0.034, 0.016, 0.025, s::kMouth));  // lower jaw
  for (int side = 0; side < 2; ++side) {
    const int e = side == 0 ? s::kLeftEar : s::kRightEar;
    P ear = P::RoundCone(j[e], l.ear_tip[side], 0.036, 0.011, 0.015, e);
    ear.Squash(Vec3d(1, 0, 0.15), 0.45);  // thin front to back
    sh.Add(ear);
  }
  // Legs: three tapered segments and a paw each, blended into the body at the top.
  for (int leg = 0; leg < 4; ++leg) {
    const int* c = s::kLegChains[leg];
    const bool front = leg < 2;
    const double y = (leg % 2 == 0) ? 1.0 : -1.0;
    if (front) {
      sh.Add(P::Ellipsoid(j[c[0]] + Vec3d(0.0, -0.012 * y, 0.035), {0.070, 0.045, 0.100}, 0.05, c[0]));  // shoulder
      sh.Add(P::RoundCone(j[c[0]], j[c[1]], 0.052, 0.038, 0.03, c[0]));
      sh.Add(P::RoundCone(j[c[1]], j[c[2]], 0.034, 0.024, 0.02, c[1]));
      sh.Add(P::RoundCone(j[c[2]], j[c[3]], 0.023, 0.024, 0.015, c[2]));
    } else {
      sh.Add(P::Ellipsoid(j[c[0]] + Vec3d(0.035, -0.005 * y, -0.060), {0.090, 0.052, 0.115}, 0.05, c[0]));  // thigh
      sh.Add(P::RoundCone(j[c[0]], j[c[1]], 0.060, 0.042, 0.03, c[0]));
      sh.Add(P::RoundCone(j[c[1]], j[c[2]], 0.036, 0.024, 0.02, c[1]));
      sh.Add(P::RoundCone(j[c[2]], j[c[3]], 0.022, 0.023, 0.015, c[2]));
    }
    // Paw: bottom at z = 0.
    sh.Add(P::Ellipsoid(j[c[3]] + Vec3d(0.012, 0, -0.002), {0.042, 0.030, 0.028}, 0.015, c[3]));
  }
  // Tail.
  sh.Add(P::RoundCone(j[0] + Vec3d(-0.06, 0, 0.02), j[25], 0.050, 0.034, 0.04, s::kRoot));
  const double tr[8] = {0.034, 0.031, 0.028, 0.025, 0.022, 0.019, 0.016, 0.011};
  for (int t = 0; t < 7; ++t) {
    const Vec3d b = t < 6 ? j[26 + t] : l.tail_tip;
    sh.Add(P::RoundCone(j[25 + t], b, tr[t], tr[t + 1], 0.015, 25 + t));
  }
  return sh;
}

// Skinning weights. Each vertex belongs to the bone of its nearest primitive (bone k runs from
// joint k to its main child). Across each joint c the weight passes from the parent bone to
// bone c with a smoothstep of the signed distance to the plane through J_c whose normal bisects
// the two bone directions, over ±width(c). A few rounds of diffusion over the mesh then remove
// the remaining seams (at branching joints), and each vertex keeps its 4 largest weights.
Vec3d BoneDirection(const std::vector<Vec3d>& j, int k);
int MainChild(int k);

double JointBlendWidth(int k) {
  if (k <= s::kSpine3) return 0.06;
  if (k == s::kNeck) return 0.05;
  if (k == s::kHead) return 0.04;
  if (k >= s::kTail1 && k <= s::kTail7) return 0.018;
  if (k == s::kMouth) return 0.02;
  if (k == s::kLeftEar || k == s::kRightEar) return 0.015;
  for (const auto& chain : s::kLegChains) {
    if (k == chain[0]) return 0.05;
    if (k == chain[3]) return 0.015;
    if (k == chain[1] || k == chain[2]) return 0.03;
  }
  return 0.03;
}

double Smooth01(double x) {  // 0 for x ≤ −1, 1 for x ≥ 1, C¹ in between
  const double t = std::clamp(0.5 * (x + 1.0), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

SparseRowMat SkinningWeights(const MatX3d& verts, const std::vector<int>& labels, const std::vector<Vec3d>& joints,
                             const std::vector<std::vector<int>>& nbrs, int iterations) {
  const int nv = static_cast<int>(labels.size());
  const std::vector<int>& par = Smal35Parents();
  // Plane normal at joint c: bisector of the incoming and the outgoing bone direction.
  std::vector<Vec3d> normal(kJ, Vec3d::UnitX());
  for (int c = 1; c < kJ; ++c) {
    const Vec3d in = (joints[c] - joints[par[c]]).normalized();
    normal[c] = (in + BoneDirection(joints, c)).normalized();
  }
  MatXd w = MatXd::Zero(nv, kJ);
  for (int v = 0; v < nv; ++v) {
    const int k = labels[v];
    const Vec3d x = verts.row(v).transpose();
    double wk = 1.0;
    // Start of bone k: blend with the parent bone.
    if (par[k] >= 0) {
      const double t = Smooth01((x - joints[k]).dot(normal[k]) / JointBlendWidth(k));
      w(v, par[k]) += 1.0 - t;
      wk = t;
    }
    // End of bone k: blend with the main child's bone.
    const int c = MainChild(k);
    if (c >= 0) {
      const double t = Smooth01((x - joints[c]).dot(normal[c]) / JointBlendWidth(c));
      w(v, c) += wk * t;
      wk *= 1.0 - t;
    }
    w(v, k) += wk;
  }
  for (int it = 0; it < iterations; ++it) {
    MatXd next(nv, kJ);
    for (int v = 0; v < nv; ++v) {
      Eigen::RowVectorXd avg = Eigen::RowVectorXd::Zero(kJ);
      for (int n : nbrs[v]) avg += w.row(n);
      next.row(v) = 0.5 * w.row(v) + 0.5 * avg / static_cast<double>(std::max<size_t>(1, nbrs[v].size()));
    }
    w = next;
  }
  std::vector<Eigen::Triplet<double>> t;
  for (int v = 0; v < nv; ++v) {
    std::array<int, kJ> order;
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return w(v, a) > w(v, b); });
    double sum = 0;
    for (int r = 0; r < 4; ++r) sum += w(v, order[r]);
    for (int r = 0; r < 4; ++r) {
      const double x = w(v, order[r]) / sum;
      if (x > 1e-4) t.emplace_back(v, order[r], x);
    }
  }
  SparseRowMat m(nv, kJ);
  m.setFromTriplets(t.begin(), t.end());
  // Renormalise after dropping tiny weights.
  for (int v = 0; v < nv; ++v) {
    const double sum = m.row(v).sum();
    for (SparseRowMat::InnerIterator it(m, v); it; ++it) it.valueRef() /= sum;
  }
  return m;
}

// Regressor row for joint `target`: non-negative weights over nearby vertices whose weighted
// centroid is exactly the target and which sum to 1 (active-set least-norm correction of
// Gaussian weights). Grows the neighbourhood until feasible.
std::vector<std::pair<int, double>> RegressorRow(const MatX3d& verts, const Vec3d& target) {
  const int nv = static_cast<int>(verts.rows());
  std::vector<int> order(nv);
  std::iota(order.begin(), order.end(), 0);
  std::vector<double> dist(nv);
  for (int v = 0; v < nv; ++v) dist[v] = (verts.row(v).transpose() - target).norm();
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return dist[a] < dist[b]; });
  std::vector<std::pair<int, double>> fallback;
  const double d_min = dist[order[0]];
  for (double grow : {1.4, 1.8, 2.4, 3.2, 4.5, 6.0}) {
    int k = 0;
    while (k < nv && k < 600 && dist[order[k]] <= grow * d_min + 0.004) ++k;
    if (k < 8) continue;
    std::vector<int> active(order.begin(), order.begin() + k);
    const double sigma = dist[order[k - 1]] + 1e-9;
    for (int round = 0; round < 40 && active.size() >= 4; ++round) {
      const int n = static_cast<int>(active.size());
      Eigen::MatrixXd a(4, n);
      Eigen::VectorXd r0(n);
      for (int i = 0; i < n; ++i) {
        a.block<3, 1>(0, i) = verts.row(active[i]).transpose();
        a(3, i) = 1.0;
        r0[i] = std::exp(-0.5 * std::pow(dist[active[i]] / sigma, 2));
      }
      r0 /= r0.sum();
      Eigen::Vector4d b;
      b << target, 1.0;
      const Eigen::Matrix4d aat = a * a.transpose();
      const Eigen::VectorXd r = r0 + a.transpose() * aat.ldlt().solve(b - a * r0);
      if (round == 0) {
        fallback.clear();
        for (int i = 0; i < n; ++i) fallback.emplace_back(active[i], r[i]);
      }
      if (r.minCoeff() >= 0) {
        std::vector<std::pair<int, double>> row;
        for (int i = 0; i < n; ++i)
          if (r[i] > 0) row.emplace_back(active[i], r[i]);
        if ((a * r - b).norm() < 1e-9) return row;
        break;
      }
      std::vector<int> keep;
      for (int i = 0; i < n; ++i)
        if (r[i] > 0) keep.push_back(active[i]);
      active = keep;
    }
  }
  LogWarning("joint regressor: no non-negative vertex combination reproduces ({:.3f}, {:.3f}, {:.3f})", target.x(),
             target.y(), target.z());
  PAW4D_CHECK(!fallback.empty(), "joint regressor: no neighbourhood found");
  return fallback;
}

Mat3d Along(const Vec3d& d, double a) {
  const Vec3d u = d.normalized();
  return a * u * u.transpose();
}
Mat3d Across(const Vec3d& d, double g) {
  const Vec3d u = d.normalized();
  return g * (Mat3d::Identity() - u * u.transpose());
}

// One shape direction as per-joint linear maps ΔE_k (vertex v of part k moves by
// dJ_k + ΔE_k (v − J_k), blended by the skinning weights); `propagate` makes the map move the
// joint's children (dJ_child = dJ_k + ΔE_k (J_child − J_k)), otherwise it only deforms the part.
struct ShapeDirection {
  std::vector<Mat3d> delta = std::vector<Mat3d>(kJ, Mat3d::Zero());
  std::vector<bool> propagate = std::vector<bool>(kJ, false);
};

// Primary bone direction of joint k: towards its main child, or from the parent for leaves.
int MainChild(int k) {
  static const int kMainChild[kJ] = {1,  2,  3,  4,  5,  6,  15, 8,  9,  10, -1, 12, 13, 14, -1, 16, -1, 18,
                                     19, 20, -1, 22, 23, 24, -1, 26, 27, 28, 29, 30, 31, -1, -1, -1, -1};
  return kMainChild[k];
}

Vec3d BoneDirection(const std::vector<Vec3d>& j, int k) {
  if (MainChild(k) >= 0) return (j[MainChild(k)] - j[k]).normalized();
  return (j[k] - j[Smal35Parents()[k]]).normalized();
}

}  // namespace

MatX3d QuadrupedRestJoints() {
  const std::vector<Vec3d> j = RestJoints();
  MatX3d out(kJ, 3);
  for (int k = 0; k < kJ; ++k) out.row(k) = j[k].transpose();
  return out;
}

ArticulatedModel BuildQuadrupedModel() {
  const std::vector<Vec3d> joints = RestJoints();
  const Landmarks marks = RestLandmarks();
  const geometry::SdfUnion shape = BuildShape(joints, marks);

  // Surface: the SDF sampled into a 7.5 mm OpenVDB level set, meshed with volumeToMesh,
  // simplified by CGAL to 4000 vertices (edges ≤ 5 cm), relaxed onto the surface.
  const auto t0 = std::chrono::steady_clock::now();
  auto lap = [&](const char* what, int count) {
    LogDebug("BuildQuadrupedModel: {} ({}) {:.2f} s", what, count,
             std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  };
  geometry::ImplicitMeshOptions meshing;
  meshing.voxel_size = 0.0075;
  shape.Bounds(&meshing.lo, &meshing.hi, 0.03);
  meshing.target_vertices = 4000;
  meshing.max_edge_length = 0.05;
  meshing.relax_iterations = 4;
  meshing.relax_lambda = 0.4;
  const Mesh mesh = geometry::MeshImplicit([&](const Vec3d& p) { return shape.Eval(p); }, meshing);
  lap("mesh", mesh.num_vertices());
  const int nv = mesh.num_vertices();

  ArticulatedModel m;
  m.v_template = mesh.vertices;
  m.faces = mesh.faces;
  m.parents = Smal35Parents();
  m.joint_names = Smal35JointNames();
  m.units = "metres";
  m.source = "paw4d built-in quadruped v1 (BuildQuadrupedModel)";

  // Skinning weights from part labels.
  std::vector<int> labels(nv);
  for (int v = 0; v < nv; ++v) labels[v] = shape.NearestTag(mesh.vertices.row(v).transpose());
  const auto nbrs = geometry::VertexNeighbours(mesh.faces, nv);
  m.weights = SkinningWeights(mesh.vertices, labels, joints, nbrs, 8);
  lap("weights", nv);

  // Joint regressor.
  std::vector<Eigen::Triplet<double>> jt;
  for (int k = 0; k < kJ; ++k)
    for (const auto& [v, w] : RegressorRow(mesh.vertices, joints[k])) jt.emplace_back(k, v, w);
  m.j_regressor.resize(kJ, nv);
  m.j_regressor.setFromTriplets(jt.begin(), jt.end());
  lap("regressor", static_cast<int>(jt.size()));

  // Shape directions.
  const std::vector<std::string> names(std::begin(kQuadrupedShapeNames), std::end(kQuadrupedShapeNames));
  const int nb = static_cast<int>(names.size());
  m.shape_names = names;
  m.shapedirs = MatXd::Zero(3 * nv, nb);
  const std::vector<int>& par = m.parents;
  const std::vector<int> spine = {0, 1, 2, 3, 4, 5, 6};
  std::vector<int> legs, tail;
  for (const auto& chain : s::kLegChains)
    for (int q = 0; q < 3; ++q) legs.push_back(chain[q]);
  for (int t = 25; t <= 31; ++t) tail.push_back(t);
  // Lowest vertex of each paw (for keeping the feet on the ground).
  std::vector<int> paw_bottom;
  for (const auto& chain : s::kLegChains) {
    int best = -1;
    for (int v = 0; v < nv; ++v)
      if (labels[v] == chain[3] && (best < 0 || mesh.vertices(v, 2) < mesh.vertices(best, 2))) best = v;
    PAW4D_CHECK(best >= 0, "paw {} has no vertices", chain[3]);
    paw_bottom.push_back(best);
  }

  for (int b = 0; b < nb; ++b) {
    const std::string& name = names[b];
    MatX3d dv = MatX3d::Zero(nv, 3);
    if (name == "overall_size") {
      dv = 0.25 * mesh.vertices;  // +25 % about the origin on the ground
    } else if (name == "snout_length") {
      // +25 % of the length in front of the eyes, for head and jaw parts.
      const double x0 = joints[s::kHead].x() + 0.035;
      for (int v = 0; v < nv; ++v) {
        const double w = m.weights.coeff(v, s::kHead) + m.weights.coeff(v, s::kMouth);
        dv(v, 0) = 0.25 * std::max(0.0, mesh.vertices(v, 0) - x0) * w;
      }
    } else if (name == "chest_depth") {
      // Lowers the underside of the chest by 15 % of its depth below the spine.
      for (int v = 0; v < nv; ++v)
        for (int k : {3, 4, 5, 6}) {
          const double w = m.weights.coeff(v, k);
          dv(v, 2) += 0.15 * std::min(0.0, mesh.vertices(v, 2) - joints[k].z()) * w * (k == 3 ? 0.5 : 1.0);
        }
    } else {
      ShapeDirection d;
      auto set = [&](const std::vector<int>& ids, auto make, bool propagate) {
        for (int k : ids) {
          d.delta[k] += make(k);
          d.propagate[k] = propagate;
        }
      };
      if (name == "body_length") {
        set(spine, [](int) { return Mat3d(Vec3d(0.12, 0, 0).asDiagonal()); }, true);
      } else if (name == "leg_length") {
        set(legs, [&](int k) { return Along(BoneDirection(joints, k), 0.15); }, true);
      } else if (name == "girth") {
        set(spine, [](int) { return Mat3d(Vec3d(0, 0.12, 0.12).asDiagonal()); }, false);
        set(legs, [&](int k) { return Across(BoneDirection(joints, k), 0.08); }, false);
        set({s::kNeck}, [&](int k) { return Across(BoneDirection(joints, k), 0.10); }, false);
      } else if (name == "neck_length") {
        set({s::kNeck}, [&](int k) { return Along(BoneDirection(joints, k), 0.20); }, true);
      } else if (name == "head_size") {
        set({s::kHead, s::kMouth, s::kLeftEar, s::kRightEar}, [](int) { return Mat3d(0.15 * Mat3d::Identity()); },
            true);
      } else if (name == "ear_size") {
        set({s::kLeftEar, s::kRightEar}, [](int) { return Mat3d(0.30 * Mat3d::Identity()); }, false);
      } else if (name == "tail_length") {
        set(tail, [&](int k) { return Along(BoneDirection(joints, k), 0.25); }, true);
      } else {
        PAW4D_CHECK(false, "shape direction '{}' has no definition", name);
      }
      std::vector<Vec3d> dj(kJ, Vec3d::Zero());
      for (int k = 1; k < kJ; ++k) {
        const int p = par[k];
        dj[k] = dj[p];
        if (d.propagate[p]) dj[k] += d.delta[p] * (joints[k] - joints[p]);
      }
      for (int v = 0; v < nv; ++v) {
        Vec3d x = Vec3d::Zero();
        const Vec3d pv = mesh.vertices.row(v).transpose();
        for (SparseRowMat::InnerIterator it(m.weights, v); it; ++it)
          x += it.value() * (dj[it.col()] + d.delta[it.col()] * (pv - joints[it.col()]));
        dv.row(v) = x.transpose();
      }
    }
    // Keep the paws on the ground: remove the mean vertical motion of the paw bottoms.
    if (name != "overall_size") {
      double dz = 0;
      for (int v : paw_bottom) dz += dv(v, 2) / static_cast<double>(paw_bottom.size());
      dv.col(2).array() -= dz;
    }
    for (int v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c) m.shapedirs(3 * v + c, b) = dv(v, c);
  }

  // Species presets (coefficients in kQuadrupedShapeNames order; docs/model.md lists them).
  auto preset = [&](std::initializer_list<std::pair<const char*, double>> values) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(nb);
    for (const auto& [key, value] : values) {
      const int idx = m.ShapeIndex(key);
      PAW4D_CHECK(idx >= 0, "unknown shape name {}", key);
      x[idx] = value;
    }
    return x;
  };
  m.presets["dog"] = Eigen::VectorXd::Zero(nb);
  m.presets["fox"] = preset({{"overall_size", -1.2}, {"body_length", 0.4}, {"leg_length", -0.3}, {"girth", -1.2},
                             {"snout_length", 1.2}, {"ear_size", 1.6}, {"tail_length", 1.6}, {"head_size", -0.2},
                             {"chest_depth", -0.5}});
  m.presets["puma"] = preset({{"overall_size", 0.6}, {"body_length", 1.4}, {"leg_length", -0.8}, {"girth", 0.3},
                              {"neck_length", -0.5}, {"head_size", -0.3}, {"snout_length", -1.8},
                              {"ear_size", -1.0}, {"tail_length", 3.0}, {"chest_depth", 0.2}});
  m.presets["bear"] = preset({{"overall_size", 2.9}, {"body_length", 0.3}, {"leg_length", -1.2}, {"girth", 2.5},
                              {"neck_length", -1.0}, {"head_size", 0.4}, {"snout_length", 0.3},
                              {"ear_size", -1.5}, {"tail_length", -5.0}, {"chest_depth", 1.0}});
  m.presets["horse"] = preset({{"overall_size", 3.6}, {"body_length", 0.0}, {"leg_length", 4.5}, {"girth", -0.3},
                               {"neck_length", 2.5}, {"head_size", 1.0}, {"snout_length", 2.5},
                               {"ear_size", -0.6}, {"tail_length", 0.8}, {"chest_depth", 0.5}});
  m.Validate("BuildQuadrupedModel");
  return m;
}

}  // namespace paw4d::model
