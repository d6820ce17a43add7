#include "core/raster.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/concurrent_vector.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/option_checks.h"

// How it works (see docs/conventions.md, "Rasteriser"):
//  1. Vertices go to camera coordinates (OpenCV axes). Each face is clipped in camera space
//     against the near plane z = near and against a guard band 2^20 px outside the image (so
//     that fixed-point coordinates stay far from int64 overflow). Clipping only ever happens for
//     faces that cross those planes; the intersection point of an edge is computed from its
//     inside end towards its outside end, so two faces sharing the edge get identical points.
//  2. Polygon corners are projected and snapped to 1/256 pixel (int64). Coverage of the pixel
//     centre (u, v) by each fan triangle is decided by exact integer edge functions with the
//     top-left rule: every pixel centre in the plane belongs to exactly one of two triangles
//     that share an edge (with the same orientation on screen).
//  3. Depth and barycentrics come from intersecting the pixel's ray with the face's plane, in
//     double precision, from the unsnapped camera-space vertices: 1/z and b_i/z are affine in
//     (u, v), so each covered pixel costs a few multiply-adds.
//  4. The z-test keeps the smaller depth, and on exactly equal depth the smaller face id: the
//     result does not depend on the order in which faces are drawn.
//  5. The image is cut into bands of rows; faces are binned per band and bands are drawn in
//     parallel, each by one task, so any thread count gives identical output.

namespace paw4d {
namespace {

constexpr int64_t kSubpixel = 256;        // fixed point: 1/256 pixel
constexpr double kGuardBandPx = 1 << 20;  // clip planes this far outside the image
constexpr int kMaxImageSide = 1 << 16;
constexpr int kNumPlanes = 5;             // near, left, right, top, bottom
constexpr int kMaxPolygon = 3 + kNumPlanes;
constexpr int kBandRows = 16;

int64_t FloorDiv(int64_t a, int64_t b) {  // b > 0
  int64_t q = a / b;
  if ((a % b != 0) && (a < 0)) --q;
  return q;
}
int64_t CeilDiv(int64_t a, int64_t b) { return -FloorDiv(-a, b); }  // b > 0

struct Plane {
  double a, b, c, d;  // inside: a x + b y + c z + d >= 0 (camera coordinates)
  double Eval(const Vec3d& p) const { return a * p.x() + b * p.y() + c * p.z() + d; }
};

// Per face, what drawing needs: the snapped screen polygon, its pixel bounds and the affine
// functions of the pixel centre (u, v) that give 1/z and b1/z, b2/z.
// (Trivially constructible on purpose: the per-face array is not zero-filled.)
struct FaceSetup {
  int num_corners;  // 0: the face draws nothing
  int polygon;      // -1: the corners are the face's own snapped vertices; else index of the clipped polygon
  int x0, x1, y0, y1;
  std::array<double, 3> inv_z, w1, w2;  // f(u, v) = c[0] u + c[1] v + c[2]
};

struct ClippedPolygon {
  std::array<int64_t, kMaxPolygon> sx, sy;
};

double Affine(const std::array<double, 3>& c, double u, double v) { return c[0] * u + c[1] * v + c[2]; }

class Rasterizer {
 public:
  Rasterizer(const Camera& camera, const MatX3d& vertices, const MatX3i& faces, const RasterOptions& options)
      : k_(camera.intrinsics), faces_(faces), options_(options) {
    const Intrinsics& k = k_;
    planes_[0] = {0, 0, 1, -options.near};
    planes_[1] = {k.fx, 0, k.cx + kGuardBandPx, 0};
    planes_[2] = {-k.fx, 0, k.width - 1 + kGuardBandPx - k.cx, 0};
    planes_[3] = {0, k.fy, k.cy + kGuardBandPx, 0};
    planes_[4] = {0, -k.fy, k.height - 1 + kGuardBandPx - k.cy, 0};
    const Isometry3d camera_from_world = camera.camera_from_world();
    const Eigen::Index nv = vertices.rows();
    camera_vertices_.resize(nv);
    outside_.resize(nv);
    snapped_.resize(nv);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, nv, 4096), [&](const auto& range) {
      for (Eigen::Index i = range.begin(); i < range.end(); ++i) {
        const Vec3d p = camera_from_world * Vec3d(vertices.row(i).transpose());
        camera_vertices_[i] = p;
        unsigned mask = 0;
        for (int j = 0; j < kNumPlanes; ++j) mask |= (planes_[j].Eval(p) >= 0 ? 0u : 1u) << j;
        outside_[i] = mask;
        if (mask == 0) snapped_[i] = Snap(p);
      }
    });
  }

  void Run(RasterResult& result) {
    const int W = k_.width, H = k_.height;
    const Eigen::Index nf = faces_.rows();
    setups_.reset(new FaceSetup[static_cast<size_t>(nf)]);
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, nf, 1024), [&](const auto& range) {
      for (Eigen::Index f = range.begin(); f < range.end(); ++f) SetUp(f, setups_[f]);
    });
    // Bin faces into bands of rows (face ids stay ascending within a band).
    const int num_bands = (H + kBandRows - 1) / kBandRows;
    std::vector<int64_t> band_start(num_bands + 1, 0);
    for (Eigen::Index f = 0; f < nf; ++f) {
      const FaceSetup& s = setups_[f];
      if (s.num_corners == 0) continue;
      for (int b = s.y0 / kBandRows; b <= s.y1 / kBandRows; ++b) ++band_start[b + 1];
    }
    for (int b = 0; b < num_bands; ++b) band_start[b + 1] += band_start[b];
    std::vector<int32_t> band_faces(band_start[num_bands]);
    {
      std::vector<int64_t> fill(band_start.begin(), band_start.end() - 1);
      for (Eigen::Index f = 0; f < nf; ++f) {
        const FaceSetup& s = setups_[f];
        if (s.num_corners == 0) continue;
        for (int b = s.y0 / kBandRows; b <= s.y1 / kBandRows; ++b) band_faces[fill[b]++] = static_cast<int32_t>(f);
      }
    }
    // Every output pixel is written exactly once by the band that owns its row.
    result.depth.create(H, W, CV_32FC1);
    result.face_id.create(H, W, CV_32SC1);
    result.bary.create(H, W, CV_32FC3);
    face_id_ = &result.face_id;
    tbb::enumerable_thread_specific<std::vector<double>> zbuffers;  // one band's z-buffer per thread
    tbb::parallel_for(tbb::blocked_range<int>(0, num_bands, 1), [&](const tbb::blocked_range<int>& range) {
      std::vector<double>& zbuffer = zbuffers.local();
      for (int b = range.begin(); b < range.end(); ++b) {
        const int row0 = b * kBandRows, row1 = std::min(H, row0 + kBandRows) - 1;
        zbuffer.assign(static_cast<size_t>(row1 - row0 + 1) * W, std::numeric_limits<double>::infinity());
        for (int v = row0; v <= row1; ++v) std::fill_n(result.face_id.ptr<int32_t>(v), W, -1);
        for (int64_t i = band_start[b]; i < band_start[b + 1]; ++i) DrawFace(band_faces[i], row0, row1, zbuffer.data());
        // Depth and barycentrics of the winning face at each pixel.
        for (int v = row0; v <= row1; ++v) {
          const int32_t* id = result.face_id.ptr<int32_t>(v);
          const double* z = zbuffer.data() + static_cast<size_t>(v - row0) * W;
          float* depth = result.depth.ptr<float>(v);
          cv::Vec3f* bary = result.bary.ptr<cv::Vec3f>(v);
          for (int u = 0; u < W; ++u) {
            if (id[u] < 0) {
              depth[u] = 0;
              bary[u] = cv::Vec3f(0, 0, 0);
              continue;
            }
            const FaceSetup& s = setups_[id[u]];
            const double q = Affine(s.inv_z, u, v);
            const double b1 = Affine(s.w1, u, v) / q, b2 = Affine(s.w2, u, v) / q;
            depth[u] = static_cast<float>(z[u]);
            bary[u] = cv::Vec3f(static_cast<float>(1.0 - b1 - b2), static_cast<float>(b1), static_cast<float>(b2));
          }
        }
      }
    });
  }

 private:
  std::array<int64_t, 2> Snap(const Vec3d& p) const {
    const double u = k_.fx * p.x() / p.z() + k_.cx, v = k_.fy * p.y() / p.z() + k_.cy;
    return {std::llround(u * kSubpixel), std::llround(v * kSubpixel)};
  }

  void SetUp(Eigen::Index f, FaceSetup& s) {
    s.num_corners = 0;
    s.polygon = -1;
    const int32_t idx[3] = {faces_(f, 0), faces_(f, 1), faces_(f, 2)};
    const Vec3d& p0 = camera_vertices_[idx[0]];
    const Vec3d& p1 = camera_vertices_[idx[1]];
    const Vec3d& p2 = camera_vertices_[idx[2]];
    const unsigned o0 = outside_[idx[0]], o1 = outside_[idx[1]], o2 = outside_[idx[2]];
    if (o0 & o1 & o2) return;  // all corners outside one plane
    // Plane of the face: n · x = h in camera coordinates (camera centre at the origin).
    const Vec3d e1 = p1 - p0, e2 = p2 - p0;
    const Vec3d n = e1.cross(e2);
    const double h = n.dot(p0);
    // h < 0: the face turns its front (counter-clockwise) side to the camera.
    if (options_.cull_backfaces && !(h < 0)) return;
    // Edge-on faces (plane through the camera centre) cover no area.
    if (!(std::abs(h) > 1e-12 * n.norm() * p0.norm())) return;
    // 1/z along the ray d(u, v) = ((u - cx)/fx, (v - cy)/fy, 1) is (n · d) / h; b_i / z is
    // (c_i · d) / h with c1 = p2 × p0 and c2 = p0 × p1.
    const Vec3d c1 = e2.cross(p0), c2 = p0.cross(e1);
    auto affine = [&](const Vec3d& c) {
      return std::array<double, 3>{c.x() / (k_.fx * h), c.y() / (k_.fy * h),
                                   (c.z() - c.x() * k_.cx / k_.fx - c.y() * k_.cy / k_.fy) / h};
    };
    s.inv_z = affine(n);
    s.w1 = affine(c1);
    s.w2 = affine(c2);

    std::array<int64_t, kMaxPolygon> sx, sy;
    if ((o0 | o1 | o2) == 0) {
      for (int j = 0; j < 3; ++j) {
        sx[j] = snapped_[idx[j]][0];
        sy[j] = snapped_[idx[j]][1];
      }
      s.num_corners = 3;
    } else {
      // Sutherland–Hodgman against the planes some corner is outside of.
      // origin: the face corner a polygon vertex is (its snapped position is shared with
      // every other face using that vertex), or -1 for a point made by clipping.
      std::array<Vec3d, kMaxPolygon> poly{p0, p1, p2}, next;
      std::array<int32_t, kMaxPolygon> origin{idx[0], idx[1], idx[2]}, next_origin;
      int count = 3;
      const unsigned any_outside = o0 | o1 | o2;
      for (int j = 0; j < kNumPlanes && count > 0; ++j) {
        if (!(any_outside & (1u << j))) continue;
        const Plane& plane = planes_[j];
        int out = 0;
        for (int i = 0; i < count; ++i) {
          const Vec3d& a = poly[i];
          const Vec3d& b = poly[(i + 1) % count];
          const double fa = plane.Eval(a), fb = plane.Eval(b);
          const bool in_a = fa >= 0, in_b = fb >= 0;
          if (in_a) {
            next_origin[out] = origin[i];
            next[out++] = a;
          }
          if (in_a != in_b) {
            // From the inside end to the outside end, whichever way the polygon runs.
            const Vec3d& pin = in_a ? a : b;
            const Vec3d& pout = in_a ? b : a;
            const double fin = in_a ? fa : fb, fout = in_a ? fb : fa;
            Vec3d x = pin + (fin / (fin - fout)) * (pout - pin);
            if (j == 0) x.z() = options_.near;
            next_origin[out] = -1;
            next[out++] = x;
          }
        }
        poly = next;
        origin = next_origin;
        count = out;
      }
      if (count < 3) return;
      for (int i = 0; i < count; ++i) {
        const std::array<int64_t, 2> q = origin[i] >= 0 ? snapped_[origin[i]] : Snap(poly[i]);
        sx[i] = q[0];
        sy[i] = q[1];
      }
      s.num_corners = count;
    }
    int64_t minx = sx[0], maxx = sx[0], miny = sy[0], maxy = sy[0];
    for (int i = 1; i < s.num_corners; ++i) {
      minx = std::min(minx, sx[i]);
      maxx = std::max(maxx, sx[i]);
      miny = std::min(miny, sy[i]);
      maxy = std::max(maxy, sy[i]);
    }
    const int64_t x0 = std::max<int64_t>(0, CeilDiv(minx, kSubpixel));
    const int64_t x1 = std::min<int64_t>(k_.width - 1, FloorDiv(maxx, kSubpixel));
    const int64_t y0 = std::max<int64_t>(0, CeilDiv(miny, kSubpixel));
    const int64_t y1 = std::min<int64_t>(k_.height - 1, FloorDiv(maxy, kSubpixel));
    if (x0 > x1 || y0 > y1) {
      s.num_corners = 0;
      return;
    }
    s.x0 = static_cast<int>(x0);
    s.x1 = static_cast<int>(x1);
    s.y0 = static_cast<int>(y0);
    s.y1 = static_cast<int>(y1);
    if ((o0 | o1 | o2) != 0) {
      // Rare (faces crossing the near plane or the guard band): kept aside. The index depends on
      // thread timing, the content does not.
      auto it = clipped_.push_back(ClippedPolygon{sx, sy});
      s.polygon = static_cast<int>(it - clipped_.begin());
    }
  }

  // Draws face `f` into rows [row0, row1] (one band: no other task touches these rows).
  void DrawFace(int32_t f, int row0, int row1, double* zbuffer) {
    const FaceSetup& s = setups_[f];
    if (s.polygon < 0) {
      DrawTriangle(f, s, snapped_[faces_(f, 0)], snapped_[faces_(f, 1)], snapped_[faces_(f, 2)], row0, row1, zbuffer);
      return;
    }
    const ClippedPolygon& p = clipped_[s.polygon];
    for (int i = 1; i + 1 < s.num_corners; ++i)
      DrawTriangle(f, s, {p.sx[0], p.sy[0]}, {p.sx[i], p.sy[i]}, {p.sx[i + 1], p.sy[i + 1]}, row0, row1, zbuffer);
  }

  struct Edge {
    int64_t a, b;  // E(px, py) = a (px - x0) + b (py - y0) + c, px, py in 1/256 pixel
    int64_t c;
    int64_t bias;  // 0 for top-left edges, -1 otherwise: covered iff E + bias >= 0
  };

  static Edge MakeEdge(const std::array<int64_t, 2>& p, const std::array<int64_t, 2>& q) {
    // Interior on the positive side: E(x) = (q - p) × (x - p) with the triangle's area > 0.
    const int64_t dx = q[0] - p[0], dy = q[1] - p[1];
    Edge e;
    e.a = -dy;
    e.b = dx;
    e.c = 0;
    // Top-left rule (image y down): a "left" edge has its interior to the right (dy < 0 with
    // this orientation), a "top" edge is horizontal with the interior below (dx > 0).
    const bool top_left = dy < 0 || (dy == 0 && dx > 0);
    e.bias = top_left ? 0 : -1;
    return e;
  }

  void DrawTriangle(int32_t f, const FaceSetup& s, std::array<int64_t, 2> p0, std::array<int64_t, 2> p1,
                    std::array<int64_t, 2> p2, int row0, int row1, double* zbuffer) {
    const int64_t area = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]);
    if (area == 0) return;
    if (area < 0) std::swap(p1, p2);  // both orientations are drawn; make the interior positive
    const int64_t minx = std::min({p0[0], p1[0], p2[0]}), maxx = std::max({p0[0], p1[0], p2[0]});
    const int64_t miny = std::min({p0[1], p1[1], p2[1]}), maxy = std::max({p0[1], p1[1], p2[1]});
    const int64_t x0 = std::max<int64_t>(s.x0, CeilDiv(minx, kSubpixel));
    const int64_t x1 = std::min<int64_t>(s.x1, FloorDiv(maxx, kSubpixel));
    const int64_t y0 = std::max<int64_t>(row0, CeilDiv(miny, kSubpixel));
    const int64_t y1 = std::min<int64_t>(row1, FloorDiv(maxy, kSubpixel));
    if (x0 > x1 || y0 > y1) return;
    const std::array<int64_t, 2>* corners[3] = {&p0, &p1, &p2};
    Edge edges[3];
    for (int j = 0; j < 3; ++j) {
      const auto& p = *corners[j];
      const auto& q = *corners[(j + 1) % 3];
      edges[j] = MakeEdge(p, q);
      // Value at the pixel centre (x0, y0).
      edges[j].c = edges[j].a * (x0 * kSubpixel - p[0]) + edges[j].b * (y0 * kSubpixel - p[1]);
    }
    const int W = k_.width;
    for (int64_t v = y0; v <= y1; ++v) {
      // Exact span of covered pixel centres on this row: each edge bounds k = u - x0.
      int64_t kmin = 0, kmax = x1 - x0;
      for (const Edge& e : edges) {
        const int64_t value = e.c + e.b * (v - y0) * kSubpixel + e.bias;  // at u = x0
        const int64_t step = e.a * kSubpixel;                             // per pixel in u
        if (step > 0) kmin = std::max(kmin, CeilDiv(-value, step));
        else if (step < 0) kmax = std::min(kmax, FloorDiv(value, -step));
        else if (value < 0) kmax = -1;
        if (kmin > kmax) break;
      }
      if (kmin > kmax) continue;
      int32_t* id = face_id_->ptr<int32_t>(static_cast<int>(v));
      double* zrow = zbuffer + static_cast<size_t>(v - row0) * W;
      const double qv = s.inv_z[1] * static_cast<double>(v) + s.inv_z[2];
      for (int64_t u = x0 + kmin; u <= x0 + kmax; ++u) {
        const double q = s.inv_z[0] * static_cast<double>(u) + qv;
        if (!(q > 0)) continue;  // only possible through snapping at the near plane
        const double z = 1.0 / q;
        if (z < zrow[u] || (z == zrow[u] && f < id[u])) {
          zrow[u] = z;
          id[u] = f;
        }
      }
    }
  }

  const Intrinsics& k_;
  const MatX3i& faces_;
  const RasterOptions& options_;
  std::array<Plane, kNumPlanes> planes_;
  std::vector<Vec3d> camera_vertices_;
  std::vector<unsigned> outside_;
  std::vector<std::array<int64_t, 2>> snapped_;
  std::unique_ptr<FaceSetup[]> setups_;
  tbb::concurrent_vector<ClippedPolygon> clipped_;
  cv::Mat* face_id_ = nullptr;
};

}  // namespace

cv::Mat RasterResult::Mask() const {
  cv::Mat mask(face_id.rows, face_id.cols, CV_8UC1, cv::Scalar(0));
  for (int v = 0; v < face_id.rows; ++v) {
    const int32_t* id = face_id.ptr<int32_t>(v);
    uint8_t* m = mask.ptr<uint8_t>(v);
    for (int u = 0; u < face_id.cols; ++u) m[u] = id[u] >= 0 ? 255 : 0;
  }
  return mask;
}

void RasterizeInto(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                   const RasterOptions& options, RasterResult& result) {
  camera.intrinsics.Check("rasterizer camera");
  const Intrinsics& k = camera.intrinsics;
  if (k.width > kMaxImageSide || k.height > kMaxImageSide)
    throw ValueError("", fmt::format("rasterizer: image {}x{} is larger than {} pixels per side", k.width, k.height,
                                     kMaxImageSide));
  if (k.fx > 1e9 || k.fy > 1e9)
    throw ValueError("", fmt::format("rasterizer: focal lengths fx={} fy={} px are implausibly large", k.fx, k.fy));
  if (!std::isfinite(k.cx) || !std::isfinite(k.cy) || std::abs(k.cx) > 4.0 * kMaxImageSide ||
      std::abs(k.cy) > 4.0 * kMaxImageSide)
    throw ValueError("", fmt::format("rasterizer: principal point ({}, {}) is far outside the image", k.cx, k.cy));
  options.Check();
  const Eigen::Index nv = vertices_in_world.rows();
  for (Eigen::Index f = 0; f < faces.rows(); ++f)
    for (int j = 0; j < 3; ++j)
      if (faces(f, j) < 0 || faces(f, j) >= nv)
        throw ValueError("", fmt::format("rasterizer: face {} refers to vertex {}, the mesh has {} vertices", f,
                                         faces(f, j), nv));
  // Coordinates beyond 1e12 m are rejected so that no product in the set-up can overflow.
  constexpr double kMaxCoordinate = 1e12;
  for (Eigen::Index v = 0; v < nv; ++v)
    if (!vertices_in_world.row(v).allFinite() || !(vertices_in_world.row(v).cwiseAbs().maxCoeff() < kMaxCoordinate))
      throw ValueError("", fmt::format("rasterizer: vertex {} is not finite or beyond 1e12 m: ({}, {}, {})", v,
                                       vertices_in_world(v, 0), vertices_in_world(v, 1), vertices_in_world(v, 2)),
                       "check the mesh with ValidateMesh");
  if (!camera.world_from_camera.matrix().allFinite() ||
      !(camera.world_from_camera.matrix().cwiseAbs().maxCoeff() < kMaxCoordinate))
    throw ValueError("", "rasterizer: camera pose is not finite or beyond 1e12 m");
  // More threads than TBB's worker limit would only print a warning: cap at the core count.
  const int threads = options.num_threads > 0 ? std::min(options.num_threads, tbb::info::default_concurrency())
                                              : tbb::task_arena::automatic;
  tbb::task_arena arena(threads);
  arena.execute([&] {
    Rasterizer rasterizer(camera, vertices_in_world, faces, options);
    rasterizer.Run(result);
  });
}

RasterResult Rasterize(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                       const RasterOptions& options) {
  RasterResult result;
  RasterizeInto(camera, vertices_in_world, faces, options, result);
  return result;
}

cv::Mat InterpolateVertexAttribute(const RasterResult& raster, const MatX3i& faces, const MatXd& attribute) {
  const int C = static_cast<int>(attribute.cols());
  if (C < 1 || C > 4)
    throw ValueError("", fmt::format("interpolation: attributes need 1 to 4 columns, got {}", C));
  if (raster.face_id.type() != CV_32SC1 || raster.bary.type() != CV_32FC3 || raster.bary.size() != raster.face_id.size())
    throw ValueError("", "interpolation: the raster result is incomplete");
  const Eigen::Index na = attribute.rows();
  const int H = raster.face_id.rows, W = raster.face_id.cols;
  cv::Mat out(H, W, CV_32FC(C), cv::Scalar::all(0));
  for (int v = 0; v < H; ++v) {
    const int32_t* id = raster.face_id.ptr<int32_t>(v);
    const cv::Vec3f* bary = raster.bary.ptr<cv::Vec3f>(v);
    float* o = out.ptr<float>(v);
    for (int u = 0; u < W; ++u) {
      const int32_t f = id[u];
      if (f < 0) continue;
      if (f >= faces.rows())
        throw ValueError("", fmt::format("interpolation: pixel ({}, {}) has face {}, the mesh has {} faces", u, v, f,
                                         faces.rows()));
      const int32_t i0 = faces(f, 0), i1 = faces(f, 1), i2 = faces(f, 2);
      if (std::min({i0, i1, i2}) < 0 || std::max({i0, i1, i2}) >= na)
        throw ValueError("", fmt::format("interpolation: face {} refers to a vertex outside the {} attribute rows", f, na));
      const double b0 = bary[u][0], b1 = bary[u][1], b2 = bary[u][2];
      for (int c = 0; c < C; ++c)
        o[u * C + c] = static_cast<float>(b0 * attribute(i0, c) + b1 * attribute(i1, c) + b2 * attribute(i2, c));
    }
  }
  return out;
}

namespace {
double LinearToSrgb(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055;
}
}  // namespace

cv::Mat ShadeMesh(const Camera& camera, const MatX3d& vertices_in_world, const MatX3i& faces,
                  const MatX3d& vertex_colors, const cv::Scalar& background) {
  const Eigen::Index nv = vertices_in_world.rows();
  if (vertex_colors.rows() != 0 && vertex_colors.rows() != nv)
    throw ValueError("", fmt::format("shading: {} vertex colours for {} vertices", vertex_colors.rows(), nv));
  const RasterResult raster = Rasterize(camera, vertices_in_world, faces);
  // Vertex normals in camera coordinates.
  const MatX3d normals_in_world = ComputeVertexNormals(vertices_in_world, faces);
  const Mat3d R = camera.camera_from_world().linear();
  MatXd normals_in_camera = (normals_in_world * R.transpose());
  const cv::Mat normal_image = InterpolateVertexAttribute(raster, faces, normals_in_camera);
  cv::Mat color_image;
  if (vertex_colors.rows() == nv) color_image = InterpolateVertexAttribute(raster, faces, MatXd(vertex_colors));
  // Light from the upper left behind the viewer (camera coordinates: x right, y down, z forward);
  // two-sided so that the inside of open meshes is visible too.
  const Vec3d to_light = Vec3d(-0.3, -0.5, -1.0).normalized();
  const int H = raster.face_id.rows, W = raster.face_id.cols;
  cv::Mat out(H, W, CV_8UC3, background);
  for (int v = 0; v < H; ++v) {
    const int32_t* id = raster.face_id.ptr<int32_t>(v);
    const cv::Vec3f* n = normal_image.ptr<cv::Vec3f>(v);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(v);
    for (int u = 0; u < W; ++u) {
      if (id[u] < 0) continue;
      Vec3d normal(n[u][0], n[u][1], n[u][2]);
      if (!(normal.norm() > 1e-12)) {  // fall back to the face normal
        const int32_t f = id[u];
        const Vec3d a = vertices_in_world.row(faces(f, 0)), b = vertices_in_world.row(faces(f, 1)),
                    c = vertices_in_world.row(faces(f, 2));
        normal = R * (b - a).cross(c - a);
      }
      const double len = normal.norm();
      const double shade = 0.2 + 0.8 * (len > 0 ? std::abs(normal.dot(to_light)) / len : 1.0);
      double rgb[3] = {0.6, 0.6, 0.6};
      if (!color_image.empty()) {
        const cv::Vec3f c = color_image.at<cv::Vec3f>(v, u);
        rgb[0] = c[0];
        rgb[1] = c[1];
        rgb[2] = c[2];
      }
      for (int ch = 0; ch < 3; ++ch)  // BGR on output
        o[u][2 - ch] = static_cast<uint8_t>(std::lround(255.0 * LinearToSrgb(rgb[ch] * shade)));
    }
  }
  return out;
}

void RasterOptions::Check() const {
  RequirePositive("RasterOptions.near (near plane, metres)", near);
  RequireAtLeast("RasterOptions.num_threads", num_threads, 0, "0 = TBB's default");
}

}  // namespace paw4d
