#include "reconstruct/soft_raster.h"

#include <gtest/gtest.h>

#include <random>

#include <tbb/global_control.h>

#include "core/errors.h"
#include "tests/reconstruct/test_meshes.h"

namespace paw4d::recon {
namespace {

struct Scene {
  Intrinsics k;
  MatX3d v;
  MatX3i f;
};

Scene MakeScene(int subdiv = 2) {
  Scene s;
  s.k = Intrinsics::FromFocal(70, 48, 40);
  testing::Icosphere(subdiv, 0.3, Vec3d(0.05, -0.03, 2.0), &s.v, &s.f);
  // An ellipsoid, slightly rotated: no symmetry that could hide a sign error.
  const Vec3d c(0.05, -0.03, 2.0);
  const Mat3d r = Eigen::AngleAxisd(0.4, Vec3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  for (int i = 0; i < s.v.rows(); ++i) {
    Vec3d p = s.v.row(i).transpose() - c;
    p = r * Vec3d(1.4 * p.x(), 0.8 * p.y(), p.z());
    s.v.row(i) = (p + c).transpose();
  }
  return s;
}

std::vector<double> RandomWeights(size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<double> w(n);
  for (auto& x : w) x = u(rng);
  return w;
}

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

TEST(SoftRasterTest, SignedDistanceGradientMatchesFiniteDifferences) {
  const Vec2d q(0.3, 0.4);
  Vec2d p[3] = {{0, 0}, {1.2, 0.1}, {0.2, 1.0}};
  double g[6];
  const double d = SignedSquaredEdgeDistance(q, p[0], p[1], p[2], g);
  EXPECT_GT(d, 0);  // inside
  for (int k = 0; k < 6; ++k) {
    Vec2d pp[3] = {p[0], p[1], p[2]}, pm[3] = {p[0], p[1], p[2]};
    const double h = 1e-6;
    pp[k / 2][k % 2] += h;
    pm[k / 2][k % 2] -= h;
    const double fd = (SignedSquaredEdgeDistance(q, pp[0], pp[1], pp[2], nullptr) -
                       SignedSquaredEdgeDistance(q, pm[0], pm[1], pm[2], nullptr)) / (2 * h);
    EXPECT_NEAR(g[k], fd, 1e-6) << k;
  }
  // Outside, nearest point a vertex: d = -|q - p0|².
  EXPECT_NEAR(SignedSquaredEdgeDistance(Vec2d(-1, -1), p[0], p[1], p[2], nullptr), -2.0, 1e-12);
}

TEST(SoftRasterTest, PlaneDepthAndGradient) {
  const Intrinsics k = Intrinsics::FromFocal(100, 64, 64);
  const Vec3d x0(0, 0, 2), x1(1, 0, 2), x2(0, 1, 2);
  EXPECT_NEAR(PlaneDepthAtPixel(k, 40, 31.5, x0, x1, x2), 2.0, 1e-12);  // fronto-parallel plane
  const Vec3d y0(-0.2, -0.1, 1.5), y1(0.3, 0.0, 2.5), y2(0.0, 0.4, 1.9);
  Vec3d g[3];
  const double z = PlaneDepthAtPixel(k, 33, 35, y0, y1, y2, &g[0], &g[1], &g[2]);
  // The point on the ray at depth z lies on the plane.
  const Vec3d x((33 - k.cx) / k.fx * z, (35 - k.cy) / k.fy * z, z);
  EXPECT_NEAR((y1 - y0).cross(y2 - y0).dot(x - y0), 0, 1e-12);
  for (int i = 0; i < 3; ++i)
    for (int c = 0; c < 3; ++c) {
      Vec3d a[3] = {y0, y1, y2}, b[3] = {y0, y1, y2};
      a[i][c] += 1e-6;
      b[i][c] -= 1e-6;
      const double fd = (PlaneDepthAtPixel(k, 33, 35, a[0], a[1], a[2]) - PlaneDepthAtPixel(k, 33, 35, b[0], b[1], b[2])) / 2e-6;
      EXPECT_NEAR(g[i][c], fd, 1e-6);
    }
}

// PlaneDepthAtPixel (whose operations the hard pass and the depth backward share) is the closed
// form z = a / b, a = x0·(x1×x2), b = d·(x1×x2 + x2×x0 + x0×x1), ∂z/∂x0 = (x1×x2 − z d×(x2 − x1)) / b
// (cyclic), evaluated as written here, bit for bit, on random triangles and pixels.
TEST(SoftRasterTest, PlaneDepthIsTheClosedFormBitForBit) {
  const Intrinsics k = Intrinsics::FromFocal(230, 256, 256);
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> xy(-0.5, 0.5), depth(1.0, 3.0), pixel(0, 255);
  for (int trial = 0; trial < 2000; ++trial) {
    const Vec3d x0(xy(rng), xy(rng), depth(rng)), x1(xy(rng), xy(rng), depth(rng)), x2(xy(rng), xy(rng), depth(rng));
    const double u = std::round(pixel(rng)), v = std::round(pixel(rng));
    const Vec3d d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
    const Vec3d c12 = x1.cross(x2), c20 = x2.cross(x0), c01 = x0.cross(x1);
    const double b = d.dot(c12 + c20 + c01);
    const double z = x0.dot(c12) / b;
    Vec3d g0, g1, g2;
    ASSERT_EQ(PlaneDepthAtPixel(k, u, v, x0, x1, x2, &g0, &g1, &g2), z);
    ASSERT_TRUE(g0 == Vec3d((c12 - z * d.cross(x2 - x1)) / b));
    ASSERT_TRUE(g1 == Vec3d((c20 - z * d.cross(x0 - x2)) / b));
    ASSERT_TRUE(g2 == Vec3d((c01 - z * d.cross(x1 - x0)) / b));
  }
}

TEST(SoftRasterTest, HardPassCoversTheProjectedSphere) {
  Scene s;
  s.k = Intrinsics::FromFocal(100, 64, 64);
  testing::Icosphere(3, 0.5, Vec3d(0, 0, 3), &s.v, &s.f);
  SoftRenderer r(s.k, s.f);
  RenderBuffers b;
  r.Render(s.v, &b);
  // Analytic: a sphere of radius R at distance D projects to a disc of radius f·R/sqrt(D²−R²).
  const double radius_px = 100 * 0.5 / std::sqrt(9 - 0.25);
  int covered = 0, wrong = 0;
  for (int v = 0; v < 64; ++v)
    for (int u = 0; u < 64; ++u) {
      const double d = std::hypot(u - s.k.cx, v - s.k.cy);
      const bool c = b.Coverage(u, v);
      covered += c;
      if (d < radius_px - 1.0 && !c) ++wrong;
      if (d > radius_px + 0.5 && c) ++wrong;
      if (c && d < 0.8 * radius_px) {
        // Depth close to the sphere's front surface along the ray (faceted: 1 cm).
        const Vec3d ray((u - s.k.cx) / s.k.fx, (v - s.k.cy) / s.k.fy, 1.0);
        const double a = ray.squaredNorm(), bb = -2 * 3 * ray.z(), cc = 9 - 0.25;
        const double disc = bb * bb - 4 * a * cc;
        if (disc > 0) {
          const double t = (-bb - std::sqrt(disc)) / (2 * a);
          EXPECT_NEAR(b.depth[v * 64 + u], t, 0.02);
        }
      }
    }
  EXPECT_EQ(wrong, 0);
  EXPECT_NEAR(covered, M_PI * radius_px * radius_px, 0.05 * M_PI * radius_px * radius_px);
  // Soft silhouette equals the hard coverage outside the band and lies in [0, 1].
  for (size_t q = 0; q < b.silhouette.size(); ++q) {
    EXPECT_GE(b.silhouette[q], 0.0);
    EXPECT_LE(b.silhouette[q], 1.0);
    if (!b.band[q]) {
      EXPECT_EQ(b.silhouette[q], b.coverage[q]);
    }
  }
  EXPECT_GT(b.num_band_pixels, 0);
  EXPECT_LT(b.num_band_pixels, 64 * 64);
}

// The hard pass's z-buffer by brute force: every valid face at every pixel, with the renderer's
// expressions (the projection, the edge functions of the pixel rows, PlaneDepthAtPixel), keeping
// the least (depth, face) with depth above the near plane.
struct ZBuffer {
  std::vector<double> depth;
  std::vector<int32_t> face_id;
  std::vector<uint8_t> coverage;
};
ZBuffer BruteForceZBuffer(const Intrinsics& k, const MatX3d& v, const MatX3i& f, double near) {
  const int w = k.width, h = k.height;
  ZBuffer z{std::vector<double>(w * h, 0.0), std::vector<int32_t>(w * h, -1), std::vector<uint8_t>(w * h, 0)};
  for (int i = 0; i < f.rows(); ++i) {
    double x[3], y[3];
    bool valid = true;
    for (int c = 0; c < 3; ++c) {
      const Vec3d p = v.row(f(i, c));
      valid = valid && p.z() > near;
      x[c] = k.fx * p.x() / p.z() + k.cx;
      y[c] = k.fy * p.y() / p.z() + k.cy;
    }
    const double area2 = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
    if (!valid || area2 == 0) continue;
    const double s = area2 > 0 ? 1.0 : -1.0;
    for (int pv = 0; pv < h; ++pv)
      for (int pu = 0; pu < w; ++pu) {
        bool inside = true;
        for (int e = 0; e < 3; ++e) {
          const int n = (e + 1) % 3;
          inside = inside && s * ((x[n] - x[e]) * (pv - y[e]) - (y[n] - y[e]) * (pu - x[e])) >= 0;
        }
        if (!inside) continue;
        const double d = PlaneDepthAtPixel(k, pu, pv, v.row(f(i, 0)), v.row(f(i, 1)), v.row(f(i, 2)));
        const int q = pv * w + pu;
        if (!(d > near)) continue;
        if (z.face_id[q] < 0 || d < z.depth[q] || (d == z.depth[q] && i < z.face_id[q])) {
          z.depth[q] = d;
          z.face_id[q] = i;
          z.coverage[q] = 1;
        }
      }
  }
  return z;
}

// Back faces hidden by the front faces are not rasterised (Occluded); the z-buffer must still be
// the least depth over all faces, also where a back face is the nearest surface: here an
// inside-out sphere (all its faces point inwards) in front of an ellipsoid and across its
// silhouette, and a third sphere that intersects the ellipsoid.
TEST(SoftRasterTest, HardPassIsTheNearestOfAllFacesWithHiddenBackFacesSkipped) {
  Scene s = MakeScene(3);
  MatX3d inv_v, third_v;
  MatX3i inv_f, third_f;
  testing::Icosphere(2, 0.12, Vec3d(0.28, 0.1, 1.55), &inv_v, &inv_f);
  inv_f.col(1).swap(inv_f.col(2));  // inside out
  testing::Icosphere(2, 0.15, Vec3d(-0.2, -0.15, 1.8), &third_v, &third_f);
  const int n0 = static_cast<int>(s.v.rows()), n1 = n0 + static_cast<int>(inv_v.rows());
  MatX3d v(n1 + third_v.rows(), 3);
  v << s.v, inv_v, third_v;
  MatX3i f(s.f.rows() + inv_f.rows() + third_f.rows(), 3);
  f << s.f, (inv_f.array() + n0).matrix(), (third_f.array() + n1).matrix();
  SoftRenderer r(s.k, f);
  RenderBuffers b;
  for (int pass = 0; pass < 2; ++pass) {  // the second render reuses the buffers
    r.Render(v, &b);
    const ZBuffer z = BruteForceZBuffer(s.k, v, f, r.options().near);
    EXPECT_EQ(b.coverage, z.coverage);
    EXPECT_EQ(b.face_id, z.face_id);
    EXPECT_EQ(b.depth, z.depth);
  }
  int back_visible = 0, back_faces = 0;
  for (int32_t id : b.face_id) back_visible += id >= 0 && !b.face_front[id];
  for (int i = 0; i < f.rows(); ++i) back_faces += b.face_valid[i] && !b.face_front[i];
  EXPECT_GT(back_visible, 20);  // the inside-out sphere is seen
  EXPECT_GT(back_faces, 1000);
}

void CheckSilhouetteGradient(const SoftRasterOptions& options) {
  const Scene s = MakeScene();
  SoftRenderer r(s.k, s.f, options);
  RenderBuffers b;
  r.Render(s.v, &b);
  const auto w = RandomWeights(b.silhouette.size(), 7);
  MatX3d g;
  r.Backward(s.v, b, w, {}, &g);
  ASSERT_EQ(g.rows(), s.v.rows());
  EXPECT_GT(g.norm(), 0);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> pick(0, static_cast<int>(s.v.rows()) - 1);
  int checked = 0;
  double max_err = 0, max_g = 0;
  for (int trial = 0; trial < 200 && checked < 40; ++trial) {
    const int i = pick(rng);
    if (g.row(i).norm() == 0) continue;
    for (int c = 0; c < 3; ++c) {
      const double h = 1e-6;
      MatX3d vp = s.v, vm = s.v;
      vp(i, c) += h;
      vm(i, c) -= h;
      RenderBuffers bp, bm;
      r.Render(vp, &bp);
      r.Render(vm, &bm);
      if (bp.coverage != b.coverage || bm.coverage != b.coverage) continue;  // hard edge crossed
      const double fd = (Dot(w, bp.silhouette) - Dot(w, bm.silhouette)) / (2 * h);
      max_err = std::max(max_err, std::abs(fd - g(i, c)));
      max_g = std::max(max_g, std::abs(g(i, c)));
      EXPECT_NEAR(g(i, c), fd, 1e-4 * std::max(1.0, std::abs(fd))) << "vertex " << i << " axis " << c;
    }
    ++checked;
  }
  EXPECT_GE(checked, 20);
  EXPECT_GT(max_g, 0.1);
}

TEST(SoftRasterTest, SilhouetteGradientMatchesFiniteDifferencesInBand) {
  SoftRasterOptions o;
  o.sigma_px2 = 2.0;
  CheckSilhouetteGradient(o);
}

TEST(SoftRasterTest, SilhouetteGradientMatchesFiniteDifferencesWithoutBandOrCulling) {
  SoftRasterOptions o;
  o.sigma_px2 = 3.0;
  o.band = false;
  o.cull_backfaces = false;
  CheckSilhouetteGradient(o);
}

TEST(SoftRasterTest, ClassicSoftRasGradientMatchesFiniteDifferences) {
  SoftRasterOptions o;
  o.sigma_px2 = 2.0;
  o.contour_edges = false;
  CheckSilhouetteGradient(o);
}

TEST(SoftRasterTest, NearestUnionGradientMatchesFiniteDifferences) {
  SoftRasterOptions o;
  o.sigma_px2 = 2.0;
  o.soft_union = SoftRasterOptions::Union::kNearest;
  CheckSilhouetteGradient(o);
}

// The soft silhouette of a finely tessellated sphere against its hard coverage: how far A's 0.5
// level lies outside the outline (pixels outside the hard silhouette with A > 0.5) and the soft
// area's excess over the hard area, in pixels.
struct UnionBias {
  int uncovered_above_half = 0, covered_below_half = 0;
  double area_excess_px = 0;
  double perimeter_px = 0;
};
UnionBias MeasureUnionBias(SoftRasterOptions::Union soft_union, double sigma_px2) {
  const Intrinsics k = Intrinsics::FromFocal(100, 64, 64);
  MatX3d v;
  MatX3i f;
  testing::Icosphere(3, 0.5, Vec3d(0, 0, 3), &v, &f);  // outline segments of about 1 px
  SoftRasterOptions o;
  o.sigma_px2 = sigma_px2;
  o.soft_union = soft_union;
  RenderBuffers b;
  SoftRenderer(k, f, o).Render(v, &b);
  UnionBias u;
  for (size_t q = 0; q < b.silhouette.size(); ++q) {
    u.uncovered_above_half += !b.coverage[q] && b.silhouette[q] > 0.5;
    u.covered_below_half += b.coverage[q] && b.silhouette[q] < 0.5;
    u.area_excess_px += b.silhouette[q] - b.coverage[q];
  }
  u.perimeter_px = 2 * M_PI * 100 * 0.5 / std::sqrt(9 - 0.25);
  return u;
}

TEST(SoftRasterTest, NearestUnionIsHalfExactlyAtTheHardSilhouette) {
  for (double sigma : {0.15, 0.4, 1.5}) {
    // SoftRas's product counts the outline's neighbouring segments as independent faces: outside
    // pixels next to the outline pass 0.5 and the soft area exceeds the hard one (the fit then
    // shrinks the model to match the mask with the wider soft silhouette).
    const UnionBias product = MeasureUnionBias(SoftRasterOptions::Union::kProduct, sigma);
    EXPECT_GT(product.uncovered_above_half, 0) << "sigma " << sigma;
    EXPECT_GT(product.area_excess_px, 0.1 * product.perimeter_px) << "sigma " << sigma;
    // The nearest silhouette edge's sigmoid is 0.5 on the outline: A > 0.5 exactly on the hard
    // coverage, and the ramp's symmetry leaves the soft area within 0.1 px per pixel of outline of
    // the hard area (measured: −0.5 to −5.7 px against the product's +18 to +112 px).
    const UnionBias nearest = MeasureUnionBias(SoftRasterOptions::Union::kNearest, sigma);
    EXPECT_EQ(nearest.uncovered_above_half, 0) << "sigma " << sigma;
    EXPECT_EQ(nearest.covered_below_half, 0) << "sigma " << sigma;
    EXPECT_LT(std::abs(nearest.area_excess_px), 0.1 * nearest.perimeter_px) << "sigma " << sigma;
  }
}

TEST(SoftRasterTest, ContourEdgesLeaveNoInteriorSeams) {
  // A finely tessellated sphere: with contour edges the inside is exactly 1 once a pixel is
  // farther than r from the outline; classic SoftRas has A < 1 along interior edges there.
  Intrinsics k = Intrinsics::FromFocal(100, 64, 64);
  MatX3d v;
  MatX3i f;
  testing::Icosphere(2, 0.5, Vec3d(0, 0, 3), &v, &f);  // faces of a few pixels
  SoftRasterOptions classic;
  classic.contour_edges = false;
  classic.band = false;
  SoftRasterOptions contour = classic;
  contour.contour_edges = true;
  RenderBuffers a, b;
  SoftRenderer(k, f, contour).Render(v, &a);
  SoftRenderer(k, f, classic).Render(v, &b);
  const double radius_px = 100 * 0.5 / std::sqrt(9 - 0.25), r = contour.InfluenceRadius();
  double min_contour = 1, min_classic = 1;
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      if (std::hypot(x - k.cx, y - k.cy) < radius_px - r - 1) {
        min_contour = std::min(min_contour, a.silhouette[y * 64 + x]);
        min_classic = std::min(min_classic, b.silhouette[y * 64 + x]);
      }
  EXPECT_GT(min_contour, 1.0 - 1e-6);
  EXPECT_LT(min_classic, 0.99);
  // Only faces near the outline carry soft edges.
  int contour_faces = 0;
  for (uint8_t m : a.face_edges) contour_faces += m != 0;
  EXPECT_GT(contour_faces, 0);
  EXPECT_LT(contour_faces, f.rows() / 4);
}

TEST(SoftRasterTest, BandAgreesWithFullEvaluation) {
  const Scene s = MakeScene();
  SoftRasterOptions full;
  full.band = false;
  SoftRenderer rb(s.k, s.f), rf(s.k, s.f, full);
  RenderBuffers bb, bf;
  rb.Render(s.v, &bb);
  rf.Render(s.v, &bf);
  for (size_t q = 0; q < bb.silhouette.size(); ++q) {
    if (bb.band[q]) {
      EXPECT_DOUBLE_EQ(bb.silhouette[q], bf.silhouette[q]);
    } else if (!bb.coverage[q]) {
      EXPECT_LT(bf.silhouette[q], 1e-3);  // far outside: no face reaches
    }
  }
  // The band evaluates fewer pixels softly; the pairs (faces with contour edges, outside the
  // faces without) lie near the silhouette, so no more of them.
  EXPECT_LT(bb.num_band_pixels, bf.num_band_pixels);
  EXPECT_LE(bb.num_pairs, bf.num_pairs);
}

TEST(SoftRasterTest, DepthGradientMatchesFiniteDifferences) {
  const Scene s = MakeScene();
  SoftRenderer r(s.k, s.f);
  RenderBuffers b;
  r.Render(s.v, &b);
  std::vector<double> w = RandomWeights(b.depth.size(), 11);
  MatX3d g;
  r.Backward(s.v, b, {}, w, &g);
  int checked = 0;
  for (int i = 0; i < s.v.rows() && checked < 30; i += 3) {
    if (g.row(i).norm() == 0) continue;
    for (int c = 0; c < 3; ++c) {
      MatX3d vp = s.v, vm = s.v;
      vp(i, c) += 1e-6;
      vm(i, c) -= 1e-6;
      RenderBuffers bp, bm;
      r.Render(vp, &bp);
      r.Render(vm, &bm);
      if (bp.face_id != b.face_id || bm.face_id != b.face_id) continue;
      const double fd = (Dot(w, bp.depth) - Dot(w, bm.depth)) / 2e-6;
      EXPECT_NEAR(g(i, c), fd, 1e-5 * std::max(1.0, std::abs(fd)));
    }
    ++checked;
  }
  EXPECT_GE(checked, 10);
}

TEST(SoftRasterTest, DeterministicForAnyThreadCount) {
  const Scene s = MakeScene(3);
  SoftRenderer r(s.k, s.f);
  auto run = [&](int threads) {
    tbb::global_control gc(tbb::global_control::max_allowed_parallelism, threads);
    RenderBuffers b;
    r.Render(s.v, &b);
    MatX3d g;
    r.Backward(s.v, b, RandomWeights(b.silhouette.size(), 5), RandomWeights(b.silhouette.size(), 6), &g);
    return std::make_pair(b.silhouette, g);
  };
  const auto a = run(1), c = run(4);
  EXPECT_EQ(a.first, c.first);
  EXPECT_TRUE(a.second == c.second);
}

TEST(SoftRasterTest, BadInput) {
  const Scene s = MakeScene(0);
  SoftRasterOptions o;
  o.sigma_px2 = -1;
  EXPECT_THROW(SoftRenderer(s.k, s.f, o), ValueError);
  SoftRenderer r(s.k, s.f);
  RenderBuffers b;
  EXPECT_THROW(r.Render(s.v.topRows(5), &b), ValueError);
}

}  // namespace
}  // namespace paw4d::recon
