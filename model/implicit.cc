// Implicit shapes → closed manifold meshes: SDF primitives, marching tetrahedra, quadric edge
// collapse and relaxation. See model/implicit.h.
#include "model/implicit.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iterator>
#include <queue>
#include <unordered_map>

#include "core/errors.h"
#include "core/log.h"

namespace paw4d::model {
namespace {

// Exact round-cone SDF (capsule with different end radii).
double RoundConeSdf(const Vec3d& p, const Vec3d& a, const Vec3d& b, double r1, double r2) {
  const Vec3d ba = b - a;
  const double l2 = ba.squaredNorm();
  if (l2 < 1e-20) return (p - a).norm() - std::max(r1, r2);
  const double rr = r1 - r2;
  const double a2 = l2 - rr * rr;
  const double il2 = 1.0 / l2;
  const Vec3d pa = p - a;
  const double y = pa.dot(ba);
  const double z = y - l2;
  const Vec3d xv = pa * l2 - ba * y;
  const double x2 = xv.squaredNorm();
  const double y2 = y * y * l2;
  const double z2 = z * z * l2;
  const double k = (rr > 0 ? 1.0 : -1.0) * rr * rr * x2;
  if ((z > 0 ? 1.0 : -1.0) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - r2;
  if ((y > 0 ? 1.0 : -1.0) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - r1;
  if (a2 <= 0) return (l2 > 0 && r1 > r2) ? (p - a).norm() - r1 : (p - b).norm() - r2;  // one sphere contains the other
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

// Ellipsoid bound (Quilez): d ≈ k0 (k0 − 1) / k1.
double EllipsoidSdf(const Vec3d& q, const Vec3d& r) {
  const double k0 = q.cwiseQuotient(r).norm();
  const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
  if (k1 < 1e-300) return -r.minCoeff();
  return k0 * (k0 - 1.0) / k1;
}

}  // namespace

SdfPrimitive SdfPrimitive::RoundCone(const Vec3d& a, const Vec3d& b, double ra, double rb, double blend, int tag) {
  SdfPrimitive p;
  p.kind = Kind::kRoundCone;
  p.a = a;
  p.b = b;
  p.ra = ra;
  p.rb = rb;
  p.blend = blend;
  p.tag = tag;
  return p;
}

SdfPrimitive SdfPrimitive::Ellipsoid(const Vec3d& center, const Vec3d& radii, double blend, int tag,
                                     const Mat3d& rotation) {
  SdfPrimitive p;
  p.kind = Kind::kEllipsoid;
  p.a = center;
  p.radii = radii;
  p.rotation = rotation;
  p.blend = blend;
  p.tag = tag;
  return p;
}

SdfPrimitive& SdfPrimitive::Flatten(const Vec3d& axis, double factor) {
  flatten_axis = axis.normalized();
  flatten_factor = factor;
  return *this;
}

double SdfPrimitive::Eval(const Vec3d& p_in) const {
  Vec3d p = p_in;
  if (flatten_factor != 1.0) {
    // Stretch space along the axis about `a`: the shape is squashed by flatten_factor.
    const double along = (p - a).dot(flatten_axis);
    p += flatten_axis * along * (1.0 / flatten_factor - 1.0);
  }
  double d;
  if (kind == Kind::kRoundCone) {
    d = RoundConeSdf(p, a, b, ra, rb);
  } else {
    d = EllipsoidSdf(rotation.transpose() * (p - a), radii);
  }
  return flatten_factor != 1.0 ? d * flatten_factor : d;
}

void SdfPrimitive::Bounds(Vec3d* lo, Vec3d* hi) const {
  if (kind == Kind::kRoundCone) {
    *lo = (a.array() - ra).min(b.array() - rb).matrix();
    *hi = (a.array() + ra).max(b.array() + rb).matrix();
  } else {
    const double r = radii.maxCoeff();
    *lo = a.array() - r;
    *hi = a.array() + r;
  }
}

double SmoothMin(double a, double b, double k) {
  if (k <= 0) return std::min(a, b);
  const double h = std::max(k - std::abs(a - b), 0.0) / k;
  return std::min(a, b) - h * h * k * 0.25;
}

double ImplicitShape::Eval(const Vec3d& p) const {
  double d = 1e30;
  for (size_t i = 0; i < primitives_.size(); ++i) {
    const SdfPrimitive& prim = primitives_[i];
    // A primitive whose bounding sphere is farther than d + blend cannot change the union
    // (the smooth minimum only differs from min(d, x) when |d − x| < blend).
    const double lower = (p - spheres_[i].head<3>()).norm() - spheres_[i][3];
    if (lower > d + prim.blend) continue;
    d = SmoothMin(d, prim.Eval(p), prim.blend);
  }
  return d;
}

void ImplicitShape::Add(const SdfPrimitive& prim) {
  primitives_.push_back(prim);
  Vec3d lo, hi;
  prim.Bounds(&lo, &hi);
  Eigen::Vector4d s;
  s.head<3>() = 0.5 * (lo + hi);
  s[3] = 0.5 * (hi - lo).norm();
  spheres_.push_back(s);
}

int ImplicitShape::NearestTag(const Vec3d& p) const {
  double best = 1e30;
  int tag = -1;
  for (size_t i = 0; i < primitives_.size(); ++i) {
    if ((p - spheres_[i].head<3>()).norm() - spheres_[i][3] >= best) continue;
    const double d = primitives_[i].Eval(p);
    if (d < best) {
      best = d;
      tag = primitives_[i].tag;
    }
  }
  return tag;
}

Vec3d ImplicitShape::Gradient(const Vec3d& p, double h) const {
  Vec3d g;
  for (int c = 0; c < 3; ++c) {
    Vec3d e = Vec3d::Zero();
    e[c] = h;
    g[c] = (Eval(p + e) - Eval(p - e)) / (2 * h);
  }
  return g;
}

void ImplicitShape::Bounds(Vec3d* lo, Vec3d* hi, double margin) const {
  *lo = Vec3d::Constant(1e30);
  *hi = Vec3d::Constant(-1e30);
  for (const SdfPrimitive& prim : primitives_) {
    Vec3d l, h;
    prim.Bounds(&l, &h);
    *lo = lo->cwiseMin(l);
    *hi = hi->cwiseMax(h);
  }
  *lo = lo->array() - margin;
  *hi = hi->array() + margin;
}

// ---- Marching tetrahedra ------------------------------------------------------------------

Mesh PolygonizeImplicit(const std::function<double(const Vec3d&)>& f, const Vec3d& lo, const Vec3d& hi, double cell) {
  PAW4D_CHECK(cell > 0, "cell must be positive");
  const int nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)) + 1;
  const int ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  const int nz = static_cast<int>(std::ceil((hi.z() - lo.z()) / cell)) + 1;
  PAW4D_CHECK(static_cast<int64_t>(nx) * ny * nz < (int64_t{1} << 31), "grid too large");
  auto node = [&](int i, int j, int k) { return static_cast<int64_t>(i) + nx * (static_cast<int64_t>(j) + ny * k); };
  auto node_pos = [&](int64_t id) {
    const int i = static_cast<int>(id % nx), j = static_cast<int>((id / nx) % ny), k = static_cast<int>(id / (nx * ny));
    return Vec3d(lo.x() + i * cell, lo.y() + j * cell, lo.z() + k * cell);
  };
  // Values: exact on a coarse grid (every 4th node); fine nodes far from the surface (by the
  // coarse value, with a safety factor on the SDF's Lipschitz bound) take the coarse value, as
  // only their sign matters there. Nodes near the surface are evaluated exactly.
  constexpr int kStep = 4;
  const int cx = (nx - 1) / kStep + 2, cy = (ny - 1) / kStep + 2, cz = (nz - 1) / kStep + 2;
  std::vector<double> coarse(static_cast<size_t>(cx) * cy * cz);
  for (int k = 0; k < cz; ++k)
    for (int j = 0; j < cy; ++j)
      for (int i = 0; i < cx; ++i)
        coarse[i + static_cast<size_t>(cx) * (j + static_cast<size_t>(cy) * k)] =
            f(Vec3d(lo.x() + i * kStep * cell, lo.y() + j * kStep * cell, lo.z() + k * kStep * cell));
  const double far = 2.0 * (0.5 * kStep * std::sqrt(3.0) * cell) + 2.0 * cell;
  std::vector<double> values(static_cast<size_t>(nx) * ny * nz);
  for (int k = 0; k < nz; ++k)
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int ci = (i + kStep / 2) / kStep, cj = (j + kStep / 2) / kStep, ck = (k + kStep / 2) / kStep;
        const double fc = coarse[ci + static_cast<size_t>(cx) * (cj + static_cast<size_t>(cy) * ck)];
        values[node(i, j, k)] =
            std::abs(fc) > far ? fc : f(Vec3d(lo.x() + i * cell, lo.y() + j * cell, lo.z() + k * cell));
      }

  std::vector<Vec3d> verts;
  std::vector<Eigen::Vector3i> tris;
  std::unordered_map<uint64_t, int> edge_vertex;
  auto crossing = [&](int64_t n0, int64_t n1) {
    if (n0 > n1) std::swap(n0, n1);
    const uint64_t key = static_cast<uint64_t>(n0) * (static_cast<uint64_t>(nx) * ny * nz) + static_cast<uint64_t>(n1);
    auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    const double f0 = values[n0], f1 = values[n1];
    double t = f0 / (f0 - f1);
    t = std::clamp(t, 0.0, 1.0);
    verts.push_back(node_pos(n0) * (1 - t) + node_pos(n1) * t);
    const int id = static_cast<int>(verts.size()) - 1;
    edge_vertex.emplace(key, id);
    return id;
  };
  auto emit = [&](int a, int b, int c, const Vec3d& outward) {
    const Vec3d n = (verts[b] - verts[a]).cross(verts[c] - verts[a]);
    if (n.dot(outward) < 0) std::swap(b, c);
    tris.emplace_back(a, b, c);
  };
  // Kuhn triangulation: tets 000 → +e_p0 → +e_p1 → 111 for the 6 axis permutations.
  static const int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (int k = 0; k + 1 < nz; ++k)
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          const bool in = values[node(i + (c & 1), j + ((c >> 1) & 1), k + (c >> 2))] < 0;
          any_in |= in;
          any_out |= !in;
        }
        if (!(any_in && any_out)) continue;
        for (const auto& perm : kPerm) {
          int64_t tet[4];
          int idx[3] = {i, j, k};
          tet[0] = node(idx[0], idx[1], idx[2]);
          for (int s = 0; s < 3; ++s) {
            ++idx[perm[s]];
            tet[s + 1] = node(idx[0], idx[1], idx[2]);
          }
          int in_ids[4], out_ids[4], n_in = 0, n_out = 0;
          for (int s = 0; s < 4; ++s) {
            if (values[tet[s]] < 0)
              in_ids[n_in++] = s;
            else
              out_ids[n_out++] = s;
          }
          if (n_in == 0 || n_out == 0) continue;
          Vec3d c_in = Vec3d::Zero(), c_out = Vec3d::Zero();
          for (int s = 0; s < n_in; ++s) c_in += node_pos(tet[in_ids[s]]) / n_in;
          for (int s = 0; s < n_out; ++s) c_out += node_pos(tet[out_ids[s]]) / n_out;
          const Vec3d outward = c_out - c_in;
          if (n_in == 1 || n_out == 1) {
            const bool single_in = n_in == 1;
            const int apex = single_in ? in_ids[0] : out_ids[0];
            const int* others = single_in ? out_ids : in_ids;
            emit(crossing(tet[apex], tet[others[0]]), crossing(tet[apex], tet[others[1]]),
                 crossing(tet[apex], tet[others[2]]), outward);
          } else {
            const int a = in_ids[0], b = in_ids[1], c = out_ids[0], d = out_ids[1];
            const int ac = crossing(tet[a], tet[c]), ad = crossing(tet[a], tet[d]);
            const int bd = crossing(tet[b], tet[d]), bc = crossing(tet[b], tet[c]);
            emit(ac, ad, bd, outward);
            emit(ac, bd, bc, outward);
          }
        }
      }
  Mesh mesh;
  mesh.vertices.resize(static_cast<int>(verts.size()), 3);
  for (size_t v = 0; v < verts.size(); ++v) mesh.vertices.row(static_cast<int>(v)) = verts[v].transpose();
  mesh.faces.resize(static_cast<int>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t) mesh.faces.row(static_cast<int>(t)) = tris[t].transpose();
  return mesh;
}

// ---- Quadric edge collapse ------------------------------------------------------------------

namespace {

using Quadric = Eigen::Matrix4d;

struct Candidate {
  double cost;
  int a, b;
  uint32_t stamp_a, stamp_b;
  bool operator<(const Candidate& o) const {  // min-heap on cost, ties broken by ids (deterministic)
    if (cost != o.cost) return cost > o.cost;
    if (a != o.a) return a > o.a;
    return b > o.b;
  }
};

class Decimator {
 public:
  Decimator(const Mesh& mesh, double max_edge) : max_edge_(max_edge) {
    const int nv = mesh.num_vertices();
    pos_.resize(nv);
    for (int v = 0; v < nv; ++v) pos_[v] = mesh.vertices.row(v).transpose();
    faces_.resize(mesh.num_faces());
    face_alive_.assign(mesh.num_faces(), true);
    vert_faces_.resize(nv);
    quadric_.assign(nv, Quadric::Zero());
    stamp_.assign(nv, 0);
    alive_.assign(nv, false);
    for (int f = 0; f < mesh.num_faces(); ++f) {
      faces_[f] = mesh.faces.row(f).transpose();
      for (int c = 0; c < 3; ++c) {
        vert_faces_[faces_[f][c]].push_back(f);
        alive_[faces_[f][c]] = true;
      }
      const Vec3d n = (pos_[faces_[f][1]] - pos_[faces_[f][0]]).cross(pos_[faces_[f][2]] - pos_[faces_[f][0]]);
      const double area2 = n.norm();
      if (area2 < 1e-300) continue;
      const Vec3d u = n / area2;
      Eigen::Vector4d plane(u.x(), u.y(), u.z(), -u.dot(pos_[faces_[f][0]]));
      const Quadric q = (0.5 * area2) * plane * plane.transpose();
      for (int c = 0; c < 3; ++c) quadric_[faces_[f][c]] += q;
    }
    num_alive_ = 0;
    for (bool a : alive_) num_alive_ += a;
  }

  Mesh Run(int target) {
    for (int f = 0; f < static_cast<int>(faces_.size()); ++f)
      for (int c = 0; c < 3; ++c) {
        const int a = faces_[f][c], b = faces_[f][(c + 1) % 3];
        if (a < b) Push(a, b);
      }
    while (num_alive_ > target && !heap_.empty()) {
      const Candidate cand = heap_.top();
      heap_.pop();
      if (!alive_[cand.a] || !alive_[cand.b] || stamp_[cand.a] != cand.stamp_a || stamp_[cand.b] != cand.stamp_b)
        continue;
      TryCollapse(cand.a, cand.b);
    }
    return Compact();
  }

 private:
  // Sorted one-ring of v, into `out` (reused buffers avoid allocations in the hot loop).
  void Neighbours(int v, std::vector<int>* out) const {
    out->clear();
    for (int f : vert_faces_[v])
      for (int c = 0; c < 3; ++c)
        if (faces_[f][c] != v) out->push_back(faces_[f][c]);
    std::sort(out->begin(), out->end());
    out->erase(std::unique(out->begin(), out->end()), out->end());
  }
  std::vector<int> Neighbours(int v) const {
    std::vector<int> n;
    Neighbours(v, &n);
    return n;
  }

  Vec3d Placement(int a, int b, double* cost) const {
    const Quadric q = quadric_[a] + quadric_[b];
    const Vec3d mid = 0.5 * (pos_[a] + pos_[b]);
    const double len = (pos_[a] - pos_[b]).norm();
    auto err = [&](const Vec3d& p) {
      Eigen::Vector4d h(p.x(), p.y(), p.z(), 1.0);
      return std::max(0.0, h.dot(q * h));
    };
    Vec3d best = mid;
    double best_err = err(mid);
    const Mat3d a3 = q.topLeftCorner<3, 3>();
    const Vec3d b3 = -q.topRightCorner<3, 1>();
    Eigen::LDLT<Mat3d> ldlt(a3);
    if (ldlt.info() == Eigen::Success && std::abs(a3.determinant()) > 1e-12 * std::pow(a3.norm(), 3)) {
      const Vec3d opt = ldlt.solve(b3);
      if (opt.allFinite() && (opt - mid).norm() < 0.5 * len) {
        const double e = err(opt);
        if (e < best_err) {
          best = opt;
          best_err = e;
        }
      }
    }
    // A small length term keeps triangles even where the surface is flat.
    *cost = best_err + 1e-2 * len * len * len * len;
    return best;
  }

  void Push(int a, int b) {
    double cost;
    Placement(a, b, &cost);
    heap_.push({cost, a, b, stamp_[a], stamp_[b]});
  }

  static double Quality(const Vec3d& p0, const Vec3d& p1, const Vec3d& p2) {
    const double area2 = (p1 - p0).cross(p2 - p0).norm();
    const double l = (p1 - p0).squaredNorm() + (p2 - p1).squaredNorm() + (p0 - p2).squaredNorm();
    return l > 0 ? 2 * std::sqrt(3.0) * area2 / l : 0.0;  // 1 = equilateral
  }

  bool TryCollapse(int a, int b) {
    // The edge must have exactly two faces and the endpoints exactly two common neighbours.
    int shared = 0;
    for (int f : vert_faces_[a])
      if (faces_[f][0] == b || faces_[f][1] == b || faces_[f][2] == b) ++shared;
    if (shared != 2) return Refuse(0);
    Neighbours(a, &na_);
    Neighbours(b, &nb_);
    common_.clear();
    std::set_intersection(na_.begin(), na_.end(), nb_.begin(), nb_.end(), std::back_inserter(common_));
    if (common_.size() != 2) return Refuse(1);
    if (na_.size() + nb_.size() < 4 + 4) return Refuse(2);  // the merged vertex keeps valence ≥ 4
    // On a closed manifold a vertex's valence is its face count; the common ones lose one.
    for (int c : common_)
      if (vert_faces_[c].size() <= 3) return Refuse(2);
    double cost;
    const Vec3d p = Placement(a, b, &cost);
    // No face may flip or become a sliver.
    for (int v : {a, b})
      for (int f : vert_faces_[v]) {
        const Eigen::Vector3i& t = faces_[f];
        if ((t[0] == a || t[1] == a || t[2] == a) && (t[0] == b || t[1] == b || t[2] == b)) continue;
        Vec3d q[3], r[3];
        for (int c = 0; c < 3; ++c) {
          q[c] = pos_[t[c]];
          r[c] = (t[c] == a || t[c] == b) ? p : pos_[t[c]];
        }
        const Vec3d n_old = (q[1] - q[0]).cross(q[2] - q[0]);
        const Vec3d n_new = (r[1] - r[0]).cross(r[2] - r[0]);
        if (n_new.norm() < 1e-300) return Refuse(3);
        for (int c = 0; c < 3; ++c)
          if ((r[c] - r[(c + 1) % 3]).norm() > max_edge_) return Refuse(5);
        if (n_old.norm() > 1e-300 && n_old.normalized().dot(n_new.normalized()) < 0.3) return Refuse(4);
        const double quality = Quality(r[0], r[1], r[2]);
        if (quality < 0.05 && quality < Quality(q[0], q[1], q[2])) return Refuse(5);
      }
    // Apply: b → a.
    for (int f : vert_faces_[b]) {
      Eigen::Vector3i& t = faces_[f];
      if (t[0] == a || t[1] == a || t[2] == a) {
        face_alive_[f] = false;
        for (int c = 0; c < 3; ++c) {
          auto& list = vert_faces_[t[c]];
          if (t[c] != b) list.erase(std::remove(list.begin(), list.end(), f), list.end());
        }
        continue;
      }
      for (int c = 0; c < 3; ++c)
        if (t[c] == b) t[c] = a;
      vert_faces_[a].push_back(f);
    }
    vert_faces_[b].clear();
    std::sort(vert_faces_[a].begin(), vert_faces_[a].end());
    alive_[b] = false;
    --num_alive_;
    pos_[a] = p;
    quadric_[a] += quadric_[b];
    ++stamp_[a];
    ++stamp_[b];
    // Edges at a changed cost (edges refused earlier get another chance here too).
    Neighbours(a, &na_);
    for (int n : na_) Push(std::min(a, n), std::max(a, n));
    return true;
  }

  Mesh Compact() const {
    std::vector<int> remap(pos_.size(), -1);
    Mesh out;
    int nv = 0;
    for (size_t v = 0; v < pos_.size(); ++v)
      if (alive_[v] && !vert_faces_[v].empty()) remap[v] = nv++;
    out.vertices.resize(nv, 3);
    for (size_t v = 0; v < pos_.size(); ++v)
      if (remap[v] >= 0) out.vertices.row(remap[v]) = pos_[v].transpose();
    int nf = 0;
    for (bool a : face_alive_) nf += a;
    out.faces.resize(nf, 3);
    int f_out = 0;
    for (size_t f = 0; f < faces_.size(); ++f)
      if (face_alive_[f]) {
        for (int c = 0; c < 3; ++c) out.faces(f_out, c) = remap[faces_[f][c]];
        ++f_out;
      }
    return out;
  }

  std::vector<Vec3d> pos_;
  std::vector<Eigen::Vector3i> faces_;
  std::vector<bool> face_alive_, alive_;
  std::vector<std::vector<int>> vert_faces_;
  std::vector<Quadric> quadric_;
  std::vector<uint32_t> stamp_;
  std::priority_queue<Candidate> heap_;
  int num_alive_ = 0;
  double max_edge_ = 1e30;
  std::vector<int> na_, nb_, common_;

 public:
  bool Refuse(int reason) {
    ++refusals_[reason];
    return false;
  }
  int refusals_[6] = {0, 0, 0, 0, 0, 0};
};

}  // namespace

Mesh DecimateMesh(const Mesh& mesh, int target_vertices, double max_edge_length) {
  Decimator d(mesh, max_edge_length);
  Mesh out = d.Run(target_vertices);
  LogDebug("DecimateMesh: {} → {} vertices; refused: edge {} link {} valence {} degenerate {} flip {} sliver {}",
           mesh.num_vertices(), out.num_vertices(), d.refusals_[0], d.refusals_[1], d.refusals_[2], d.refusals_[3],
           d.refusals_[4], d.refusals_[5]);
  return out;
}

void RelaxOntoImplicit(Mesh* mesh, const ImplicitShape& shape, int iterations, double lambda) {
  const int nv = mesh->num_vertices();
  std::vector<std::vector<int>> nbrs(nv);
  for (int f = 0; f < mesh->num_faces(); ++f)
    for (int c = 0; c < 3; ++c) {
      nbrs[mesh->faces(f, c)].push_back(mesh->faces(f, (c + 1) % 3));
      nbrs[mesh->faces(f, (c + 1) % 3)].push_back(mesh->faces(f, c));
    }
  for (auto& n : nbrs) {
    std::sort(n.begin(), n.end());
    n.erase(std::unique(n.begin(), n.end()), n.end());
  }
  for (int it = 0; it < iterations; ++it) {
    const MatX3d normals = ComputeVertexNormals(mesh->vertices, mesh->faces);
    MatX3d next = mesh->vertices;
    for (int v = 0; v < nv; ++v) {
      if (nbrs[v].empty()) continue;
      Vec3d c = Vec3d::Zero();
      for (int n : nbrs[v]) c += mesh->vertices.row(n).transpose();
      c /= static_cast<double>(nbrs[v].size());
      Vec3d d = c - mesh->vertices.row(v).transpose();
      const Vec3d n = normals.row(v).transpose();
      d -= n * n.dot(d);
      Vec3d p = mesh->vertices.row(v).transpose() + lambda * d;
      for (int newton = 0; newton < 3; ++newton) {
        const double f = shape.Eval(p);
        const Vec3d g = shape.Gradient(p);
        const double g2 = g.squaredNorm();
        if (g2 < 1e-12) break;
        p -= f * g / g2;
        if (std::abs(f) < 1e-7) break;
      }
      next.row(v) = p.transpose();
    }
    mesh->vertices = next;
  }
}

}  // namespace paw4d::model
