#include "reconstruct/soft_raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "core/errors.h"
#include "core/option_checks.h"

namespace paw4d::recon {
namespace {

inline double Cross2(double ax, double ay, double bx, double by) { return ax * by - ay * bx; }

inline double Sigmoid(double x) {
  if (x >= 0) return 1.0 / (1.0 + std::exp(-x));
  const double e = std::exp(x);
  return e / (1.0 + e);
}

// Per-face 2D data for the soft pass.
struct Face2D {
  double x[3], y[3];      // projected vertices
  double ex[3], ey[3];    // edge i: vertex i -> vertex (i+1)%3
  double inv_len2[3];     // 1 / |edge|² (0 for a zero-length edge)
  double area_sign;       // sign of the 2D doubled signed area (0 = degenerate)
  int edge_mask = 7;      // bit i: edge i takes part in the distance (a contour edge)
};

Face2D MakeFace2D(const MatX2d& p, int a, int b, int c, int edge_mask = 7) {
  Face2D f;
  f.edge_mask = edge_mask;
  const int idx[3] = {a, b, c};
  for (int i = 0; i < 3; ++i) {
    f.x[i] = p(idx[i], 0);
    f.y[i] = p(idx[i], 1);
  }
  for (int i = 0; i < 3; ++i) {
    const int j = (i + 1) % 3;
    f.ex[i] = f.x[j] - f.x[i];
    f.ey[i] = f.y[j] - f.y[i];
    const double l2 = f.ex[i] * f.ex[i] + f.ey[i] * f.ey[i];
    f.inv_len2[i] = l2 > 0 ? 1.0 / l2 : 0.0;
  }
  const double area2 = Cross2(f.ex[0], f.ey[0], f.x[2] - f.x[0], f.y[2] - f.y[0]);
  f.area_sign = area2 > 0 ? 1.0 : (area2 < 0 ? -1.0 : 0.0);
  return f;
}

// The signed squared distance of (qx, qy) to the face boundary (over its contour edges), with the
// nearest point: on edge `edge`, at parameter t, residual (rx, ry) = q − point.
struct EdgeDistance {
  double sd2;  // +d² inside, −d² outside; ±inf for a face without contour edges
  int edge;
  double t, rx, ry;
  bool inside;
};
// The point (qx, qy) is inside the face or on its boundary (s = +1 of the signed distance): on
// the inner side of every edge. A degenerate face (area 0) has no inside; NaN counts as inside.
inline bool InsideFace(const Face2D& f, double qx, double qy) {
  if (f.area_sign == 0) return false;
  for (int i = 0; i < 3; ++i)
    if (Cross2(f.ex[i], f.ey[i], qx - f.x[i], qy - f.y[i]) * f.area_sign < 0) return false;
  return true;
}

inline EdgeDistance FaceEdgeDistance(const Face2D& f, double qx, double qy) {
  double best = std::numeric_limits<double>::infinity();
  int best_edge = 0;
  double best_t = 0, best_rx = 0, best_ry = 0;
  const bool inside = InsideFace(f, qx, qy);
  for (int i = 0; i < 3; ++i) {
    if (!(f.edge_mask & (1 << i))) continue;
    const double wx = qx - f.x[i], wy = qy - f.y[i];
    double t = (wx * f.ex[i] + wy * f.ey[i]) * f.inv_len2[i];
    t = std::clamp(t, 0.0, 1.0);
    const double rx = wx - t * f.ex[i], ry = wy - t * f.ey[i];
    const double d2 = rx * rx + ry * ry;
    if (d2 < best) {
      best = d2;
      best_edge = i;
      best_t = t;
      best_rx = rx;
      best_ry = ry;
    }
  }
  const double sign = inside ? 1.0 : -1.0;
  const double sd2 = f.edge_mask == 0 ? sign * std::numeric_limits<double>::infinity()  // interior face: hard
                                      : sign * best;
  return {sd2, best_edge, best_t, best_rx, best_ry, inside};
}

// d(sd2)/d(x0, y0, x1, y1, x2, y2) of a face with contour edges at the nearest point (edge, t,
// residual (rx, ry)): d² = |q − a − t (b − a)|² with t optimal (or clamped), ∂/∂a = −2 r (1 − t),
// ∂/∂b = −2 r t.
inline void EdgeDistanceGradient(int edge, double t, double rx, double ry, bool inside, double* grad) {
  for (int k = 0; k < 6; ++k) grad[k] = 0;
  const double sign = inside ? 1.0 : -1.0;
  const int a = edge, b = (edge + 1) % 3;
  grad[2 * a] = sign * -2.0 * rx * (1.0 - t);
  grad[2 * a + 1] = sign * -2.0 * ry * (1.0 - t);
  grad[2 * b] += sign * -2.0 * rx * t;
  grad[2 * b + 1] += sign * -2.0 * ry * t;
}

// Signed squared distance of (qx, qy) to the face boundary; when `grad` is given, fills the 6
// derivatives with respect to (x0, y0, x1, y1, x2, y2) (0 for a face without contour edges).
inline double FaceSignedDist2(const Face2D& f, double qx, double qy, double* grad) {
  const EdgeDistance e = FaceEdgeDistance(f, qx, qy);
  if (grad) {
    if (f.edge_mask == 0) {
      for (int k = 0; k < 6; ++k) grad[k] = 0;
    } else {
      EdgeDistanceGradient(e.edge, e.t, e.rx, e.ry, e.inside, grad);
    }
  }
  return e.sd2;
}

struct BoxI {
  int u0, v0, u1, v1;  // inclusive; empty when u0 > u1 or v0 > v1
};

// The projected vertices (pixels) of a face of the hard pass.
struct HardFace {
  double x[3], y[3];
};

// The three edge functions of a hard face along pixel row v, oriented by s = ±1 (the sign of the
// doubled signed area) so that the inside is ≥ 0:
// e_i(u) = s·((x_{i+1} − x_i)(v − y_i) − (y_{i+1} − y_i)(u − x_i)), the products with v − y_i
// made once per row. These are the operations of Cross2 at each pixel, so the values (and the
// covered pixels) are the same.
struct HardRow {
  double ex[3], ey[3], x[3], row[3], s;
  HardRow(const HardFace& f, double sign, int v) : s(sign) {
    for (int i = 0; i < 3; ++i) {
      const int j = (i + 1) % 3;
      ex[i] = f.x[j] - f.x[i];
      ey[i] = f.y[j] - f.y[i];
      x[i] = f.x[i];
      row[i] = ex[i] * (v - f.y[i]);
    }
  }
  // Pixel centre (u, v) inside or on the boundary (no edge function below 0; NaN counts as inside).
  bool Covers(int u) const {
    for (int i = 0; i < 3; ++i)
      if (s * (row[i] - ey[i] * (u - x[i])) < 0) return false;
    return true;
  }
};

// The pixels whose centres lie in [xmin, xmax] × [ymin, ymax], clamped to the image; empty (u0 = 1,
// u1 = 0) when the box misses the image. The same boxes as ceil / floor with int casts (the
// conversion of a value beyond the int range gives INT_MIN, which leaves such a box empty),
// with truncations of values known to be in range.
inline int CeilToPixel(double lo, int size) {
  if (!(lo > 0)) return 0;
  const double x = std::min(lo, static_cast<double>(size));  // beyond size - 1 the box is empty anyway
  const int i = static_cast<int>(x);
  return i + (static_cast<double>(i) < x);
}
inline int FloorToPixel(double hi, int size) {
  if (!(hi >= 0)) return -1;  // the box is empty anyway
  if (!(hi < 2147483648.0)) return std::numeric_limits<int>::min();
  return std::min(size - 1, static_cast<int>(hi));
}
BoxI PixelBox(double xmin, double ymin, double xmax, double ymax, int width, int height) {
  BoxI b;
  b.u0 = CeilToPixel(xmin, width);
  b.v0 = CeilToPixel(ymin, height);
  b.u1 = FloorToPixel(xmax, width);
  b.v1 = FloorToPixel(ymax, height);
  if (!(xmax >= 0 && ymax >= 0 && xmin <= width - 1 && ymin <= height - 1)) b.u0 = 1, b.u1 = 0;
  return b;
}

// The plane of a camera-frame triangle as PlaneDepthAtPixel uses it: n = x1×x2 + x2×x0 + x0×x1
// and a = x0·(x1×x2); the depth at a pixel is a / (d·n) with d the pixel's ray (unit z).
struct FacePlane {
  Vec3d n;
  double a;
};
inline FacePlane MakeFacePlane(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2) {
  const Vec3d c12 = x1.cross(x2), c20 = x2.cross(x0), c01 = x0.cross(x1);
  return {c12 + c20 + c01, x0.dot(c12)};
}
// The rays of the pixel centres with unit z, d = ((u − cx)/fx, (v − cy)/fy, 1): x per column,
// y per row (computed once per render instead of at every covered pixel).
struct PixelRays {
  std::vector<double> x, y;
};
PixelRays MakePixelRays(const Intrinsics& k, int width, int height) {
  PixelRays r;
  r.x.resize(width);
  r.y.resize(height);
  for (int u = 0; u < width; ++u) r.x[u] = (static_cast<double>(u) - k.cx) / k.fx;
  for (int v = 0; v < height; ++v) r.y[v] = (static_cast<double>(v) - k.cy) / k.fy;
  return r;
}
// Same operations, same result as PlaneDepthAtPixel(k, u, v, x0, x1, x2).
inline double PlaneDepth(const FacePlane& p, const PixelRays& rays, int u, int v) {
  const Vec3d d(rays.x[u], rays.y[v], 1.0);
  const double b = d.dot(p.n);
  if (b == 0 || !std::isfinite(b)) return 0.0;
  return p.a / b;
}

// The largest depth the z-buffer holds on the pixels u0..u1 × v0..v1, or -1 if one of them is
// not covered yet.
double HeldDepth(const RenderBuffers& out, int u0, int u1, int v0, int v1) {
  double held = 0;
  for (int v = v0; v <= v1; ++v) {
    const size_t row = static_cast<size_t>(v) * out.width;
    for (int u = u0; u <= u1; ++u) {
      if (out.face_id[row + u] < 0) return -1;
      held = std::max(held, out.depth[row + u]);
    }
  }
  return held;
}

// True when a face with `plane` cannot change the z-buffer on the pixels u0..u1 × v0..v1 (its
// box, clipped to a strip), all of them covered already with depths of at most `held`
// (HeldDepth): the depth PlaneDepth would compute for the face is above `held` at every pixel of
// the box, inside the face or not. The ray dot product b = d·n is affine in the ray's x and y, so
// over the box it lies between its extremes at the corners, within the rounding of a 3-term dot
// product (|error| ≤ γ₃ Σ|terms| < 4u·S with u = 2⁻⁵³; the margin is 1e-15·S ≈ 9u·S). Where b
// keeps one sign over the box, z = a / b is monotone in b, so its least value is a over one end
// of b's range, lowered by 1e-15 relative for the divisions' rounding. The z-test keeps the least
// (depth, face), so a face whose every z is above the held depths changes nothing (no tie).
// False (the face is rasterised) when any of this fails: NaN, or b's range containing 0, or a
// bound at or below `held`.
bool Occluded(const FacePlane& plane, const PixelRays& rays, double held, int u0, int u1, int v0, int v1) {
  const double n0 = plane.n.x(), n1 = plane.n.y(), n2 = plane.n.z();
  const double xa = rays.x[u0] * n0, xb = rays.x[u1] * n0, ya = rays.y[v0] * n1, yb = rays.y[v1] * n1;
  const double lo = n2 + std::min(xa, xb) + std::min(ya, yb);
  const double hi = n2 + std::max(xa, xb) + std::max(ya, yb);
  const double margin = 1e-15 * (std::abs(n2) + std::max(std::abs(xa), std::abs(xb)) + std::max(std::abs(ya), std::abs(yb)));
  double least = 0;
  if (lo - margin > 0 && plane.a > 0)
    least = plane.a / (hi + margin);
  else if (hi + margin < 0 && plane.a < 0)
    least = plane.a / (lo - margin);
  else
    return false;
  least *= 1.0 - 1e-15;
  return least > held;
}

// Sets the pixels of `rect` in the row-major `width`-wide image to `value`.
template <class T>
void ClearRect(const PixelRect& rect, int width, T value, std::vector<T>* image) {
  for (int v = rect.v0; v <= rect.v1; ++v) {
    auto row = image->begin() + static_cast<ptrdiff_t>(v) * width;
    std::fill(row + rect.u0, row + rect.u1 + 1, value);
  }
}

// Bins boxes to tiles in box order: offsets (ntiles + 1) and the concatenated lists.
void BinBoxes(const std::vector<BoxI>& boxes, const std::vector<uint8_t>& use_tile, int tile, int tiles_x,
              int tiles_y, std::vector<int32_t>* offsets, std::vector<int32_t>* lists) {
  const int ntiles = tiles_x * tiles_y;
  std::vector<int32_t> counts(ntiles + 1, 0);
  auto visit = [&](auto&& fn) {
    for (size_t f = 0; f < boxes.size(); ++f) {
      const BoxI& b = boxes[f];
      if (b.u0 > b.u1 || b.v0 > b.v1) continue;
      for (int ty = b.v0 / tile; ty <= b.v1 / tile; ++ty)
        for (int tx = b.u0 / tile; tx <= b.u1 / tile; ++tx) {
          const int t = ty * tiles_x + tx;
          if (use_tile.empty() || use_tile[t]) fn(t, static_cast<int32_t>(f));
        }
    }
  };
  visit([&](int t, int32_t) { ++counts[t + 1]; });
  for (int t = 0; t < ntiles; ++t) counts[t + 1] += counts[t];
  offsets->assign(counts.begin(), counts.end());
  lists->assign(counts[ntiles], 0);
  std::vector<int32_t> cursor(counts.begin(), counts.end() - 1);
  visit([&](int t, int32_t f) { (*lists)[cursor[t]++] = f; });
}

}  // namespace

double SoftRasterOptions::InfluenceRadius() const { return std::sqrt(sigma_px2 * std::log(1.0 / prob_eps - 1.0)); }

double SignedSquaredEdgeDistance(const Vec2d& q, const Vec2d& p0, const Vec2d& p1, const Vec2d& p2, double* grad) {
  MatX2d p(3, 2);
  p.row(0) = p0;
  p.row(1) = p1;
  p.row(2) = p2;
  const Face2D f = MakeFace2D(p, 0, 1, 2);
  return FaceSignedDist2(f, q.x(), q.y(), grad);
}

namespace {
// What the planar depth of a face and its gradient need from the face alone (the backward pass
// keeps it while consecutive pixels show the same face): the cross products, their sum n (the
// plane's normal, as FacePlane has it) and the edge vectors of ∂b/∂x.
struct FaceDepth {
  Vec3d c12, c20, c01, n, e21, e02, e10;  // e21 = x2 − x1, e02 = x0 − x2, e10 = x1 − x0
  double a;
};
inline FaceDepth MakeFaceDepth(const Vec3d& x0, const Vec3d& x1, const Vec3d& x2) {
  FaceDepth f{x1.cross(x2), x2.cross(x0), x0.cross(x1), Vec3d(), x2 - x1, x0 - x2, x1 - x0, 0.0};
  f.n = f.c12 + f.c20 + f.c01;
  f.a = x0.dot(f.c12);
  return f;
}
// Depth along the ray d (unit z) and its gradient (see PlaneDepthAtPixel).
inline double FaceDepthAlongRay(const FaceDepth& f, const Vec3d& d, Vec3d* dz_dx0, Vec3d* dz_dx1, Vec3d* dz_dx2) {
  const double b = d.dot(f.n);
  if (b == 0 || !std::isfinite(b)) {
    if (dz_dx0) dz_dx0->setZero();
    if (dz_dx1) dz_dx1->setZero();
    if (dz_dx2) dz_dx2->setZero();
    return 0.0;
  }
  const double z = f.a / b;
  if (dz_dx0) {
    // ∂a/∂x0 = x1×x2 (cyclic), ∂b/∂x0 = d × (x2 - x1) (cyclic).
    *dz_dx0 = (f.c12 - z * d.cross(f.e21)) / b;
    *dz_dx1 = (f.c20 - z * d.cross(f.e02)) / b;
    *dz_dx2 = (f.c01 - z * d.cross(f.e10)) / b;
  }
  return z;
}
}  // namespace

double PlaneDepthAtPixel(const Intrinsics& k, double u, double v, const Vec3d& x0, const Vec3d& x1, const Vec3d& x2,
                         Vec3d* dz_dx0, Vec3d* dz_dx1, Vec3d* dz_dx2) {
  // Ray direction with unit z: d = ((u - cx)/fx, (v - cy)/fy, 1); the plane n·x = n·x0 with
  // n = (x1 - x0) × (x2 - x0). z = a / b with a = x0·(x1 × x2) and b = d·n.
  const Vec3d d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  return FaceDepthAlongRay(MakeFaceDepth(x0, x1, x2), d, dz_dx0, dz_dx1, dz_dx2);
}

SoftRenderer::SoftRenderer(const Intrinsics& intrinsics, MatX3i faces, SoftRasterOptions options)
    : intrinsics_(intrinsics), faces_(std::move(faces)), options_(options) {
  intrinsics_.Check("soft renderer");
  options_.Check();
  if (faces_.size() > 0) min_face_index_ = faces_.minCoeff(), max_face_index_ = faces_.maxCoeff();
  // Edge adjacency (topology is fixed for the renderer's lifetime).
  const int nf = static_cast<int>(faces_.rows());
  neighbors_.assign(3 * static_cast<size_t>(nf), -1);
  std::unordered_map<uint64_t, int32_t> first;  // undirected edge -> first half-edge index
  first.reserve(3 * static_cast<size_t>(nf));
  for (int f = 0; f < nf; ++f)
    for (int i = 0; i < 3; ++i) {
      const uint32_t a = static_cast<uint32_t>(faces_(f, i)), b = static_cast<uint32_t>(faces_(f, (i + 1) % 3));
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      auto [it, inserted] = first.emplace(key, 3 * f + i);
      if (inserted) continue;
      const int32_t other = it->second;
      if (other < 0) {  // already non-manifold
        neighbors_[3 * f + i] = -2;
        continue;
      }
      if (neighbors_[other] == -1) {
        neighbors_[other] = f;
        neighbors_[3 * f + i] = other / 3;
      } else {  // a third face on this edge: mark all as non-manifold (always contour)
        neighbors_[other] = -2;
        neighbors_[3 * f + i] = -2;
        it->second = -1;
      }
    }
}

void SoftRenderer::set_sigma_px2(double sigma_px2) {
  if (!(sigma_px2 > 0)) throw ValueError("", fmt::format("sigma must be positive, got {}", sigma_px2));
  options_.sigma_px2 = sigma_px2;
}

void SoftRenderer::Render(const MatX3d& vertices, RenderBuffers* out) const {
  const int nv = static_cast<int>(vertices.rows());
  if (faces_.size() > 0 && (min_face_index_ < 0 || max_face_index_ >= nv))
    throw ValueError("", fmt::format("face index outside [0, {}) in the soft renderer", nv),
                     "faces and vertices come from different meshes");
  const int w = intrinsics_.width, h = intrinsics_.height;
  const size_t npix = static_cast<size_t>(w) * h;
  // Buffers of an earlier render at this size are reused: only the rectangles that render wrote
  // are cleared (the animal covers a small part of the image).
  const bool reuse = out->width == w && out->height == h && out->depth.size() == npix && out->face_id.size() == npix &&
                     out->coverage.size() == npix && out->band.size() == npix && out->silhouette.size() == npix &&
                     out->hard_inside.size() == npix;
  if (reuse) {
    ClearRect(out->cover_rect, w, 0.0, &out->depth);
    ClearRect(out->cover_rect, w, int32_t{-1}, &out->face_id);
    ClearRect(out->cover_rect, w, uint8_t{0}, &out->coverage);
    ClearRect(out->cover_rect, w, uint8_t{0}, &out->hard_inside);
    ClearRect(out->band_rect, w, uint8_t{0}, &out->band);
    ClearRect(out->cover_rect.Union(out->band_rect), w, 0.0, &out->silhouette);
  } else {
    out->depth.assign(npix, 0.0);
    out->face_id.assign(npix, -1);
    out->coverage.assign(npix, 0);
    out->hard_inside.assign(npix, 0);
    out->band.assign(npix, 0);
    out->silhouette.assign(npix, 0.0);
  }
  out->width = w;
  out->height = h;
  out->projected.resize(nv, 2);
  for (int i = 0; i < nv; ++i) {
    const double z = vertices(i, 2);
    out->projected(i, 0) = intrinsics_.fx * vertices(i, 0) / z + intrinsics_.cx;
    out->projected(i, 1) = intrinsics_.fy * vertices(i, 1) / z + intrinsics_.cy;
  }
  const int nf = static_cast<int>(faces_.rows());
  // A face is valid when its three vertices are finite and in front of the near plane.
  out->vertex_valid.resize(nv);
  for (int i = 0; i < nv; ++i)
    out->vertex_valid[i] = vertices(i, 2) > options_.near && std::isfinite(vertices(i, 0)) &&
                           std::isfinite(vertices(i, 1)) && std::isfinite(vertices(i, 2));
  out->face_valid.assign(nf, 0);
  out->face_front.assign(nf, 0);
  for (int f = 0; f < nf; ++f) {
    const int a = faces_(f, 0), b = faces_(f, 1), c = faces_(f, 2);
    if (!(out->vertex_valid[a] && out->vertex_valid[b] && out->vertex_valid[c])) continue;
    out->face_valid[f] = 1;
    const Vec3d x0 = vertices.row(a), x1 = vertices.row(b), x2 = vertices.row(c);
    // Outward normal n (counter-clockwise seen from outside) faces the camera at the origin.
    out->face_front[f] = (x1 - x0).cross(x2 - x0).dot(x0) < 0;
  }
  out->face_edges.assign(nf, 7);
  if (options_.contour_edges)
    for (int f = 0; f < nf; ++f) {
      int mask = 0;
      for (int i = 0; i < 3; ++i) {
        const int32_t g = neighbors_[3 * f + i];
        if (g < 0 || !out->face_valid[g] || out->face_front[g] != out->face_front[f]) mask |= 1 << i;
      }
      out->face_edges[f] = static_cast<uint8_t>(mask);
    }
  HardPass(vertices, out);
  ComputeBand(out);
  BinFaces(out);
  SoftPass(out);
}

void SoftRenderer::HardPass(const MatX3d& vertices, RenderBuffers* out) const {
  const int w = out->width, h = out->height;
  // Strips of rows run in parallel; within a strip each face is set up once. The z-test keeps
  // the least (depth, face id) at each pixel, so the order of the faces does not matter.
  const int strip = 2 * options_.tile_size;
  const int nstrips = (h + strip - 1) / strip;
  const int nf = static_cast<int>(faces_.rows());
  out->cover_rect = PixelRect();
  out->face_box.assign(nf, PixelRect());
  std::vector<int32_t>& offsets = out->strip_offsets;
  offsets.assign(nstrips + 1, 0);
  for (int f = 0; f < nf; ++f) {
    if (!out->face_valid[f]) continue;
    double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
    for (int k = 0; k < 3; ++k) {
      const double x = out->projected(faces_(f, k), 0), y = out->projected(faces_(f, k), 1);
      xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, y), ymax = std::max(ymax, y);
    }
    const BoxI b = PixelBox(xmin, ymin, xmax, ymax, w, h);
    if (b.u0 > b.u1 || b.v0 > b.v1) continue;
    out->face_box[f] = PixelRect{b.u0, b.v0, b.u1, b.v1};
    out->cover_rect = out->cover_rect.Union(out->face_box[f]);
    for (int k = b.v0 / strip; k <= b.v1 / strip; ++k) ++offsets[k + 1];
  }
  for (int k = 0; k < nstrips; ++k) offsets[k + 1] += offsets[k];
  // Each strip lists its front faces first (in face order), then its back faces (in reverse face
  // order), so that a back face meets the front faces' depths: where they hide its whole box it
  // is not rasterised (Occluded: exact, the z-buffer is the same).
  std::vector<int32_t>& lists = out->strip_faces;
  lists.resize(offsets[nstrips]);
  {
    std::vector<int32_t> front(offsets.begin(), offsets.end() - 1), back(offsets.begin() + 1, offsets.end());
    for (int f = 0; f < nf; ++f) {
      const PixelRect& b = out->face_box[f];
      if (b.empty()) continue;
      if (out->face_front[f])
        for (int k = b.v0 / strip; k <= b.v1 / strip; ++k) lists[front[k]++] = f;
      else
        for (int k = b.v0 / strip; k <= b.v1 / strip; ++k) lists[--back[k]] = f;
    }
  }
  const MatX2d& p = out->projected;
  const PixelRays rays = MakePixelRays(intrinsics_, w, h);
  tbb::parallel_for(tbb::blocked_range<int>(0, nstrips, 1), [&](const tbb::blocked_range<int>& range) {
    for (int t = range.begin(); t < range.end(); ++t) {
      const int tv0 = t * strip, tv1 = std::min(h - 1, tv0 + strip - 1);
      for (int i = offsets[t]; i < offsets[t + 1]; ++i) {
        const int f = lists[i];
        const int a = faces_(f, 0), b = faces_(f, 1), c = faces_(f, 2);
        const HardFace hf{{p(a, 0), p(b, 0), p(c, 0)}, {p(a, 1), p(b, 1), p(c, 1)}};
        const double area2 = Cross2(hf.x[1] - hf.x[0], hf.y[1] - hf.y[0], hf.x[2] - hf.x[0], hf.y[2] - hf.y[0]);
        if (area2 == 0) continue;
        const double s = area2 > 0 ? 1.0 : -1.0;
        const PixelRect& bx = out->face_box[f];
        // A face without contour edges that the soft term counts: its inside is hard_inside. The
        // covered pixels below are those of InsideFace (the same expressions), before the depth test.
        const bool hard_soft = out->face_edges[f] == 0 && (!options_.cull_backfaces || out->face_front[f]);
        std::optional<FacePlane> plane;  // made at the face's first covered pixel
        const int sv0 = std::max(bx.v0, tv0), sv1 = std::min(bx.v1, tv1);
        if (!out->face_front[f] && !hard_soft) {
          // The plane's depth over the box is at most the least vertex depth (the box holds the
          // face), so where that is not beyond the held depth the test would fail: not tried.
          const double held = HeldDepth(*out, bx.u0, bx.u1, sv0, sv1);
          const double zmin = std::min({vertices(a, 2), vertices(b, 2), vertices(c, 2)});
          if (held >= 0 && zmin > held) {
            plane = MakeFacePlane(vertices.row(a), vertices.row(b), vertices.row(c));
            if (Occluded(*plane, rays, held, bx.u0, bx.u1, sv0, sv1)) continue;
          }
        }
        // With moderate finite coordinates every edge function is a monotone function of u also
        // in floating point (each operation rounds monotonically, no overflow), so the covered
        // pixels of a row are one run and only its two ends are searched. Otherwise (NaN, inf
        // or huge coordinates) every pixel is tested.
        bool runs = true;
        for (int k = 0; k < 3; ++k) runs = runs && std::abs(hf.x[k]) <= 1e150 && std::abs(hf.y[k]) <= 1e150;
        const int ua = bx.u0, ub = bx.u1;
        for (int v = sv0; v <= sv1; ++v) {
          const HardRow row(hf, s, v);
          int lo = ua, hi = ub;
          if (runs) {
            while (lo <= hi && !row.Covers(lo)) ++lo;
            while (hi > lo && !row.Covers(hi)) --hi;
          }
          for (int u = lo; u <= hi; ++u) {
            if (!runs && !row.Covers(u)) continue;
            const size_t q = static_cast<size_t>(v) * w + u;
            if (hard_soft) out->hard_inside[q] = 1;
            if (!plane) plane = MakeFacePlane(vertices.row(a), vertices.row(b), vertices.row(c));
            const double z = PlaneDepth(*plane, rays, u, v);
            if (!(z > options_.near)) continue;
            const int cur = out->face_id[q];
            if (cur < 0 || z < out->depth[q] || (z == out->depth[q] && f < cur)) {
              out->depth[q] = z;
              out->face_id[q] = f;
              out->coverage[q] = 1;
            }
          }
        }
      }
    }
  });
}

void SoftRenderer::ComputeBand(RenderBuffers* out) const {
  const int w = out->width, h = out->height;
  out->band_rect = PixelRect();
  if (!options_.band) {
    std::fill(out->band.begin(), out->band.end(), 1);
    out->band_rect = PixelRect::Full(w, h);
    return;
  }
  const int radius = static_cast<int>(std::ceil(options_.InfluenceRadius())) + 1;
  // Pixels where the coverage changes to a 4-neighbour: inside the covered rectangle grown by one.
  const PixelRect edges = out->cover_rect.Grown(1, w, h);
  if (edges.empty()) return;
  const PixelRect r = edges.Grown(radius, w, h);  // the band lies inside: the dilation below
  const int rw = r.u1 - r.u0 + 1, rh = r.v1 - r.v0 + 1;
  // The edge pixels of r, in a buffer padded by `radius` zeros on every side (row pitch pw):
  // pixel (u, v) at (v − r.v0 + radius) · pw + u − r.u0 + radius.
  const int pw = rw + 2 * radius, ph = rh + 2 * radius;
  std::vector<uint8_t>& edge = out->band_scratch;
  edge.assign(2 * static_cast<size_t>(pw) * ph, 0);
  uint8_t* const e0 = edge.data();
  uint8_t* const rows = e0 + static_cast<size_t>(pw) * ph;  // the row dilation, same layout
  auto at = [&](uint8_t* buf, int u, int v) { return buf + static_cast<size_t>(v - r.v0 + radius) * pw + (u - r.u0 + radius); };
  PixelRect edge_box;
  const uint8_t* cov = out->coverage.data();
  for (int v = edges.v0; v <= edges.v1; ++v) {
    const uint8_t* c = cov + static_cast<size_t>(v) * w;
    uint8_t* e = at(e0, 0, v);  // e[u] for u in edges
    // Interior columns compare with all four neighbours; the image border has fewer.
    const int ia = std::max(edges.u0, 1), ib = std::min(edges.u1, w - 2);
    if (v > 0 && v + 1 < h) {
      const uint8_t *up = c - w, *dn = c + w;
      for (int u = ia; u <= ib; ++u)
        e[u] = static_cast<uint8_t>((c[u + 1] != c[u]) | (c[u - 1] != c[u]) | (dn[u] != c[u]) | (up[u] != c[u]));
    } else {
      for (int u = ia; u <= ib; ++u)
        e[u] = static_cast<uint8_t>((c[u + 1] != c[u]) | (c[u - 1] != c[u]) | (v + 1 < h && c[u + w] != c[u]) |
                                    (v > 0 && c[u - w] != c[u]));
    }
    for (const int u : {edges.u0, edges.u1}) {
      if (u >= ia && u <= ib) continue;
      e[u] = static_cast<uint8_t>((u + 1 < w && c[u + 1] != c[u]) || (u > 0 && c[u - 1] != c[u]) ||
                                  (v + 1 < h && c[u + w] != c[u]) || (v > 0 && c[u - w] != c[u]));
    }
    int first = edges.u0;
    while (first <= edges.u1 && !e[first]) ++first;
    if (first > edges.u1) continue;
    int last = edges.u1;
    while (!e[last]) --last;
    edge_box = edge_box.Union(PixelRect{first, v, last, v});
  }
  if (edge_box.empty()) return;
  out->band_rect = edge_box.Grown(radius, w, h);
  // Square dilation by `radius`, separable: an edge pixel within `radius` along the row, then
  // along the column (the padding holds zeros; no edge pixel is within `radius` of a pixel
  // outside r).
  // (Both buffers start at 0 here: `rows` from the assign, the band from Render's clearing.)
  for (int v = r.v0; v <= r.v1; ++v) {
    const uint8_t* e = at(e0, r.u0, v);
    uint8_t* rr = at(rows, r.u0, v);
    for (int d = -radius; d <= radius; ++d)
      for (int i = 0; i < rw; ++i) rr[i] |= e[i + d];
  }
  for (int v = r.v0; v <= r.v1; ++v) {
    uint8_t* band = out->band.data() + static_cast<size_t>(v) * w + r.u0;
    const uint8_t* rr = at(rows, r.u0, v);
    for (int d = -radius; d <= radius; ++d) {
      const uint8_t* src = rr + static_cast<ptrdiff_t>(d) * pw;
      for (int i = 0; i < rw; ++i) band[i] |= src[i];
    }
  }
}

void SoftRenderer::BinFaces(RenderBuffers* out) const {
  const int w = out->width, h = out->height, tile = options_.tile_size;
  out->tiles_x = (w + tile - 1) / tile;
  out->tiles_y = (h + tile - 1) / tile;
  std::vector<uint8_t> use_tile(out->tiles_x * out->tiles_y, 0);
  int64_t nband = 0;
  const PixelRect& br = out->band_rect;
  for (int v = br.v0; v <= br.v1; ++v)
    for (int u = br.u0; u <= br.u1; ++u)
      if (out->band[static_cast<size_t>(v) * w + u]) {
        use_tile[(v / tile) * out->tiles_x + u / tile] = 1;
        ++nband;
      }
  out->num_band_pixels = nband;
  const double r = options_.InfluenceRadius();
  const int nf = static_cast<int>(faces_.rows());
  // Faces with contour edges are binned by their r-grown boxes. A face without contour edges only
  // sets A = 1 inside itself (hard_inside, from the hard pass); the tiles its box reaches are
  // marked, since the soft pass writes the band pixels of every tile some counted face reaches.
  std::vector<BoxI> boxes(nf, BoxI{1, 1, 0, 0});
  out->tile_hard.assign(static_cast<size_t>(out->tiles_x) * out->tiles_y, 0);
  for (int f = 0; f < nf; ++f) {
    if (!(options_.cull_backfaces ? out->face_front[f] : out->face_valid[f])) continue;
    if (out->face_edges[f]) {
      double xmin = 1e300, ymin = 1e300, xmax = -1e300, ymax = -1e300;
      for (int k = 0; k < 3; ++k) {
        const double x = out->projected(faces_(f, k), 0), y = out->projected(faces_(f, k), 1);
        xmin = std::min(xmin, x), xmax = std::max(xmax, x), ymin = std::min(ymin, y), ymax = std::max(ymax, y);
      }
      boxes[f] = PixelBox(xmin - r, ymin - r, xmax + r, ymax + r, w, h);
      continue;
    }
    const PixelRect& b = out->face_box[f];  // the hard pass's box: the same PixelBox of the same extent
    if (b.empty()) continue;
    for (int ty = b.v0 / tile; ty <= b.v1 / tile; ++ty)
      for (int tx = b.u0 / tile; tx <= b.u1 / tile; ++tx) {
        const int t = ty * out->tiles_x + tx;
        if (use_tile[t]) out->tile_hard[t] = 1;
      }
  }
  BinBoxes(boxes, use_tile, tile, out->tiles_x, out->tiles_y, &out->tile_offsets, &out->tile_faces);
}

// The contour edges of each counted face that bound the silhouette (kNearest): the pixel 0.75 px
// beyond the edge's midpoint, on the side away from the face, is not covered (or off the image).
// A contour edge in front of another part of the animal (a near leg over the body) is no edge of
// the silhouette: it gets no soft ramp, so it leaves no seam inside the silhouette.
std::vector<uint8_t> SoftRenderer::SilhouetteEdges(const RenderBuffers& buf) const {
  const int nf = static_cast<int>(faces_.rows()), w = buf.width, h = buf.height;
  std::vector<uint8_t> masks(nf, 0);
  for (int f = 0; f < nf; ++f) {
    if (!buf.face_edges[f] || !(options_.cull_backfaces ? buf.face_front[f] : buf.face_valid[f])) continue;
    const Face2D face = MakeFace2D(buf.projected, faces_(f, 0), faces_(f, 1), faces_(f, 2), buf.face_edges[f]);
    if (face.area_sign == 0) continue;
    for (int i = 0; i < 3; ++i) {
      if (!(face.edge_mask & (1 << i)) || face.inv_len2[i] == 0) continue;
      // (ey, −ex)·area_sign points away from the face's inside (the inside is where the cross
      // product of the edge and the point has the area's sign).
      const double len = std::sqrt(1.0 / face.inv_len2[i]);
      const double nx = face.ey[i] / len * face.area_sign, ny = -face.ex[i] / len * face.area_sign;
      const double px = face.x[i] + 0.5 * face.ex[i] + 0.75 * nx, py = face.y[i] + 0.5 * face.ey[i] + 0.75 * ny;
      const int u = static_cast<int>(std::lround(px)), v = static_cast<int>(std::lround(py));
      const bool outside_image = !(u >= 0 && u < w && v >= 0 && v < h);
      if (outside_image || !buf.coverage[static_cast<size_t>(v) * w + u]) masks[f] |= static_cast<uint8_t>(1 << i);
    }
  }
  return masks;
}

void SoftRenderer::SoftPass(RenderBuffers* out) const {
  const int w = out->width, h = out->height, tile = options_.tile_size;
  // A = hard coverage outside the band (0 outside the covered rectangle: cleared by Render).
  const PixelRect& cr = out->cover_rect;
  for (int v = cr.v0; v <= cr.v1; ++v)
    for (int u = cr.u0; u <= cr.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * w + u;
      out->silhouette[q] = out->coverage[q];
    }
  const double r = options_.InfluenceRadius();
  const double inv_sigma = 1.0 / options_.sigma_px2;
  const double r2 = r * r;
  const double eps = options_.prob_eps, inv_one_minus_eps = 1.0 / (1.0 - options_.prob_eps);
  const bool nearest = options_.soft_union == SoftRasterOptions::Union::kNearest;
  const std::vector<uint8_t> silhouette_edges = nearest ? SilhouetteEdges(*out) : std::vector<uint8_t>();
  const int ntiles = out->tiles_x * out->tiles_y;
  std::vector<int64_t> pairs(ntiles, 0);
  out->tile_pairs.resize(ntiles);
  out->pair_end.resize(out->tile_faces.size());
  out->soft_sigma_px2 = options_.sigma_px2;
  out->soft_union = options_.soft_union;
  tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& range) {
    // Per pixel of the tile: kProduct Π(1 − D̃); kNearest the largest g = sigmoid(−d²/σ) over
    // the silhouette edges in reach, and its pair.
    std::vector<double> acc(static_cast<size_t>(tile) * tile);
    std::vector<int32_t> best(nearest ? static_cast<size_t>(tile) * tile : 0);
    for (int t = range.begin(); t < range.end(); ++t) {
      std::vector<SoftPair>& kept = out->tile_pairs[t];
      kept.clear();
      if (out->tile_offsets[t] == out->tile_offsets[t + 1] && !out->tile_hard[t]) continue;
      const int tu0 = (t % out->tiles_x) * tile, tv0 = (t / out->tiles_x) * tile;
      const int tu1 = std::min(w - 1, tu0 + tile - 1), tv1 = std::min(h - 1, tv0 + tile - 1);
      std::fill(acc.begin(), acc.end(), nearest ? 0.0 : 1.0);
      std::fill(best.begin(), best.end(), -1);
      int64_t npairs = 0;
      for (int i = out->tile_offsets[t]; i < out->tile_offsets[t + 1]; ++i) {
        const int f = out->tile_faces[i];
        const int edge_mask = nearest ? silhouette_edges[f] : out->face_edges[f];
        if (edge_mask == 0) {  // kNearest: no edge of this face bounds the silhouette
          out->pair_end[i] = static_cast<int32_t>(kept.size());
          continue;
        }
        const Face2D face = MakeFace2D(out->projected, faces_(f, 0), faces_(f, 1), faces_(f, 2), edge_mask);
        const double xmin = std::min({face.x[0], face.x[1], face.x[2]}) - r;
        const double xmax = std::max({face.x[0], face.x[1], face.x[2]}) + r;
        const double ymin = std::min({face.y[0], face.y[1], face.y[2]}) - r;
        const double ymax = std::max({face.y[0], face.y[1], face.y[2]}) + r;
        const BoxI b = PixelBox(xmin, ymin, xmax, ymax, w, h);
        for (int v = std::max(b.v0, tv0); v <= std::min(b.v1, tv1); ++v)
          for (int u = std::max(b.u0, tu0); u <= std::min(b.u1, tu1); ++u) {
            const size_t q = static_cast<size_t>(v) * w + u;
            const size_t local = static_cast<size_t>(v - tv0) * tile + (u - tu0);
            if (nearest) {
              // A = sigmoid(s·d²/σ) of the nearest silhouette edge, s = +1 on the hard coverage
              // and −1 off it: 0.5 on the outline, the same ramp on both sides. Stored as a pair
              // with inside = covered, so that the backward pass differentiates s·d².
              if (!out->band[q]) continue;
              ++npairs;
              const EdgeDistance e = FaceEdgeDistance(face, u, v);
              const double d2 = std::abs(e.sd2);
              if (d2 > r2) continue;
              const double g = Sigmoid(-d2 * inv_sigma);
              if (g <= eps || g <= acc[local]) continue;  // strict: the first face in bin order wins a tie
              const bool covered = out->coverage[q] != 0;
              acc[local] = g;
              best[local] = static_cast<int32_t>(kept.size());
              kept.push_back(SoftPair{static_cast<int32_t>(q), static_cast<uint8_t>(e.edge), covered, false,
                                      covered ? 1.0 - g : g, e.t, e.rx, e.ry});
              continue;
            }
            // Inside a face without contour edges A = 1 whatever the other faces give (that
            // face's factor 1 − D̃ is 0), and every pair there has dA/d(sd2) = D (1 − A)/σ = 0.
            if (!out->band[q] || out->hard_inside[q]) continue;
            ++npairs;
            const EdgeDistance e = FaceEdgeDistance(face, u, v);
            if (e.sd2 < -r2) continue;
            // D̃ = (D − ε)/(1 − ε) so that a face fades out continuously at the cut-off radius:
            // 1 − D̃ = (1 − D)/(1 − ε).
            const double d = Sigmoid(e.sd2 * inv_sigma);
            if (d <= eps) continue;
            acc[local] *= (1.0 - d) * inv_one_minus_eps;
            kept.push_back(SoftPair{static_cast<int32_t>(q), static_cast<uint8_t>(e.edge), e.inside, false, d, e.t,
                                    e.rx, e.ry});
          }
        out->pair_end[i] = static_cast<int32_t>(kept.size());
      }
      for (int v = tv0; v <= tv1; ++v)
        for (int u = tu0; u <= tu1; ++u) {
          const size_t q = static_cast<size_t>(v) * w + u;
          if (!out->band[q]) continue;
          const size_t local = static_cast<size_t>(v - tv0) * tile + (u - tu0);
          if (!nearest) {
            out->silhouette[q] = out->hard_inside[q] ? 1.0 : 1.0 - acc[local];
          } else if (best[local] >= 0) {
            // Ũ = (g − ε)/(1 − ε) fades the edge out at the cut-off radius: A = Ũ off the hard
            // coverage, 1 − Ũ on it; the coverage itself where no silhouette edge reaches.
            const double fade = (acc[local] - eps) * inv_one_minus_eps;
            out->silhouette[q] = out->coverage[q] ? 1.0 - fade : fade;
            kept[best[local]].nearest = true;
          }
        }
      pairs[t] = npairs;
    }
  });
  out->num_pairs = 0;
  for (int64_t n : pairs) out->num_pairs += n;
}

void SoftRenderer::Backward(const MatX3d& vertices, const RenderBuffers& buf, const std::vector<double>& grad_sil,
                            const std::vector<double>& grad_depth, MatX3d* grad_vertices) const {
  const int nv = static_cast<int>(vertices.rows());
  if (grad_vertices->rows() != nv) grad_vertices->setZero(nv, 3);
  const int w = buf.width, h = buf.height;
  const size_t npix = static_cast<size_t>(w) * h;
  PAW4D_CHECK(grad_sil.empty() || grad_sil.size() == npix, "silhouette gradient size {} != {}", grad_sil.size(), npix);
  PAW4D_CHECK(grad_depth.empty() || grad_depth.size() == npix, "depth gradient size {} != {}", grad_depth.size(),
              npix);
  MatX2d grad2d = MatX2d::Zero(nv, 2);

  if (!grad_sil.empty()) {
    const int ntiles = buf.tiles_x * buf.tiles_y;
    std::vector<double> pair_grad(6 * buf.tile_faces.size(), 0.0);
    PAW4D_CHECK(buf.tile_pairs.size() == static_cast<size_t>(ntiles) && buf.pair_end.size() == buf.tile_faces.size(),
                "soft backward: the buffers do not come from Render");
    // The pairs the soft pass kept (D_f > ε at a band pixel, faces with a contour edge; kNearest:
    // only the pixel's nearest silhouette edge has a gradient), in the order it met them, with σ
    // and the union of that render.
    const double inv_sigma = 1.0 / buf.soft_sigma_px2;
    const bool nearest = buf.soft_union == SoftRasterOptions::Union::kNearest;
    const double inv_one_minus_eps = 1.0 / (1.0 - options_.prob_eps);
    tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& range) {
      for (int t = range.begin(); t < range.end(); ++t) {
        const std::vector<SoftPair>& kept = buf.tile_pairs[t];
        int32_t begin = 0;
        for (int i = buf.tile_offsets[t]; i < buf.tile_offsets[t + 1]; ++i) {
          const int32_t end = buf.pair_end[i];
          double acc[6] = {0, 0, 0, 0, 0, 0};
          double g[6];
          for (int32_t k = begin; k < end; ++k) {
            const SoftPair& pr = kept[k];
            if (grad_sil[pr.pixel] == 0 || (nearest && !pr.nearest)) continue;
            EdgeDistanceGradient(pr.edge, pr.t, pr.rx, pr.ry, pr.inside, g);
            // kProduct: A = 1 − Π(1 − D̃_g) with 1 − D̃ = (1 − D)/(1 − ε): dA/d(sd2_f) = D_f (1 − A) / σ.
            // kNearest: A = Ũ or 1 − Ũ of the nearest silhouette edge (s = ±1 by the coverage),
            // Ũ = (sigmoid(−d²/σ) − ε)/(1 − ε): dA/d(s·d²) = D (1 − D) / ((1 − ε) σ), D = sigmoid(s·d²/σ).
            const double dA = nearest ? pr.d * (1.0 - pr.d) * inv_one_minus_eps : pr.d * (1.0 - buf.silhouette[pr.pixel]);
            const double coef = grad_sil[pr.pixel] * dA * inv_sigma;
            for (int k6 = 0; k6 < 6; ++k6) acc[k6] += coef * g[k6];
          }
          if (end > begin)
            for (int k6 = 0; k6 < 6; ++k6) pair_grad[6 * static_cast<size_t>(i) + k6] = acc[k6];
          begin = end;
        }
      }
    });
    // Fixed-order reduction: tiles in order, faces in bin order.
    for (size_t i = 0; i < buf.tile_faces.size(); ++i) {
      const int f = buf.tile_faces[i];
      for (int k = 0; k < 3; ++k) {
        grad2d(faces_(f, k), 0) += pair_grad[6 * i + 2 * k];
        grad2d(faces_(f, k), 1) += pair_grad[6 * i + 2 * k + 1];
      }
    }
  }
  // Projection u = fx x/z + cx, v = fy y/z + cy.
  for (int i = 0; i < nv; ++i) {
    const double gu = grad2d(i, 0), gv = grad2d(i, 1);
    if (gu == 0 && gv == 0) continue;
    const double x = vertices(i, 0), y = vertices(i, 1), z = vertices(i, 2);
    (*grad_vertices)(i, 0) += gu * intrinsics_.fx / z;
    (*grad_vertices)(i, 1) += gv * intrinsics_.fy / z;
    (*grad_vertices)(i, 2) -= (gu * intrinsics_.fx * x + gv * intrinsics_.fy * y) / (z * z);
  }
  if (!grad_depth.empty()) {
    Vec3d g0, g1, g2;
    const PixelRect& cr = buf.cover_rect;
    const PixelRays rays = MakePixelRays(intrinsics_, w, h);
    int face = -1;  // the face of `fd`
    FaceDepth fd = MakeFaceDepth(Vec3d::Zero(), Vec3d::Zero(), Vec3d::Zero());
    for (int v = cr.v0; v <= cr.v1; ++v)
      for (int u = cr.u0; u <= cr.u1; ++u) {
        const size_t q = static_cast<size_t>(v) * w + u;
        const int f = buf.face_id[q];
        if (f < 0 || grad_depth[q] == 0) continue;
        const int a = faces_(f, 0), b = faces_(f, 1), c = faces_(f, 2);
        if (f != face) fd = MakeFaceDepth(vertices.row(a), vertices.row(b), vertices.row(c)), face = f;
        FaceDepthAlongRay(fd, Vec3d(rays.x[u], rays.y[v], 1.0), &g0, &g1, &g2);
        grad_vertices->row(a) += grad_depth[q] * g0.transpose();
        grad_vertices->row(b) += grad_depth[q] * g1.transpose();
        grad_vertices->row(c) += grad_depth[q] * g2.transpose();
      }
  }
}

void SoftRasterOptions::Check() const {
  RequirePositive("SoftRasterOptions.sigma_px2 (pixels²)", sigma_px2);
  Require(prob_eps > 0 && prob_eps < 0.5, fmt::format("SoftRasterOptions.prob_eps must be in (0, 0.5) (got {})", prob_eps),
          "the influence radius needs log(1/eps - 1) > 0");
  RequirePositive("SoftRasterOptions.near (metres)", near);
  RequireAtLeast("SoftRasterOptions.tile_size (pixels)", tile_size, 4);
}

}  // namespace paw4d::recon
