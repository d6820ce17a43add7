#include "reconstruct/losses.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>
#include <random>
#include <tuple>

#include "model/model.h"
#include "reconstruct/depth_points.h"
#include "reconstruct/fitter.h"
#include "tests/reconstruct/test_meshes.h"

namespace paw4d::recon {
namespace {

constexpr int kW = 20, kH = 16;

Image SoftBlob(double cx, double cy, double r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  Image img(kW * kH);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const double d = std::hypot(u - cx, v - cy) - r;
      img[v * kW + u] = std::clamp(1.0 / (1.0 + std::exp(2 * d)) + noise(rng), 0.0, 1.0);
    }
  return img;
}

Image HardBlob(double cx, double cy, double r) {
  Image img(kW * kH);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) img[v * kW + u] = std::hypot(u - cx, v - cy) < r ? 1.0 : 0.0;
  return img;
}

// Checks an image loss gradient against central differences at every pixel.
void CheckImageGradient(const std::function<double(const Image&, Image*)>& loss, Image x, double tol = 1e-6) {
  Image g(x.size(), 0.0);
  loss(x, &g);
  double norm = 0;
  for (size_t q = 0; q < x.size(); ++q) {
    const double h = 1e-6, x0 = x[q];
    x[q] = x0 + h;
    const double lp = loss(x, nullptr);
    x[q] = x0 - h;
    const double lm = loss(x, nullptr);
    x[q] = x0;
    EXPECT_NEAR(g[q], (lp - lm) / (2 * h), tol) << "pixel " << q;
    norm += g[q] * g[q];
  }
  EXPECT_GT(norm, 0);
}

TEST(LossesTest, SmoothL1) {
  EXPECT_DOUBLE_EQ(SmoothL1(0.05, 0.1), 0.5 * 0.0025 / 0.1);
  EXPECT_DOUBLE_EQ(SmoothL1(-2.0, 0.1), 2.0 - 0.05);
  EXPECT_DOUBLE_EQ(SmoothL1Derivative(-2.0, 0.1), -1.0);
  EXPECT_DOUBLE_EQ(SmoothL1Derivative(0.05, 0.1), 0.5);
}

TEST(LossesTest, DiceValuesAndGradient) {
  const Image m = HardBlob(9, 8, 5);
  EXPECT_NEAR(DiceLoss(m, m, 1e-9, 1, nullptr), 0.0, 1e-9);
  EXPECT_NEAR(DiceLoss(Image(m.size(), 0.0), m, 1e-9, 1, nullptr), 1.0, 1e-12);
  // Half overlap: A = left half of M: 1 − 2·|M|/2 / (|M|/2 + |M|) = 1/3.
  Image half = m;
  double n = 0, nh = 0;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      n += m[v * kW + u];
      if (u >= 9) half[v * kW + u] = 0;
      nh += half[v * kW + u];
    }
  EXPECT_NEAR(DiceLoss(half, m, 0, 1, nullptr), 1 - 2 * nh / (nh + n), 1e-12);
  CheckImageGradient([&](const Image& a, Image* g) { return DiceLoss(a, m, 1.0, 1.0, g); }, SoftBlob(10, 7, 4, 1));
}

TEST(LossesTest, SobelMagnitudeOfAStep) {
  // A vertical step 0 → 1 between columns 9 and 10: Gx = 4 on both columns, away from the border.
  Image step(kW * kH, 0.0);
  for (int v = 0; v < kH; ++v)
    for (int u = 10; u < kW; ++u) step[v * kW + u] = 1.0;
  const Image e = SobelMagnitude(step, kW, kH, 1e-9);
  EXPECT_NEAR(e[8 * kW + 9], 4.0, 1e-6);
  EXPECT_NEAR(e[8 * kW + 10], 4.0, 1e-6);
  EXPECT_NEAR(e[8 * kW + 5], 0.0, 1e-6);
  EXPECT_NEAR(e[8 * kW + 14], 0.0, 1e-6);
  CheckImageGradient(
      [&](const Image& a, Image* g) {
        const Image w = SoftBlob(3, 3, 8, 9);  // weights for a scalar: Σ w·E
        const Image mag = SobelMagnitude(a, kW, kH, 0.01);
        double s = 0;
        for (size_t q = 0; q < a.size(); ++q) s += w[q] * mag[q];
        if (g) SobelMagnitudeBackward(a, kW, kH, 0.01, w, g);
        return s;
      },
      SoftBlob(10, 7, 4, 2));
}

TEST(LossesTest, BoundaryTermsValuesAndGradients) {
  const Image m = HardBlob(9, 8, 5);
  const Image em = SobelMagnitude(m, kW, kH, 0.01);
  EXPECT_NEAR(BoundaryRatioLoss(m, em, kW, kH, 0.01, 0.1, 1, nullptr), 0.0, 1e-9);
  EXPECT_NEAR(BoundaryAlignLoss(m, em, kW, kH, 0.01, 0.1, 1, nullptr), 0.0, 1e-9);
  // A blob of twice the radius has about twice the boundary: L_per ≈ ρ(1) = 1 − β/2 > 0.5.
  const Image big = HardBlob(9, 8, 7.5);
  EXPECT_GT(BoundaryRatioLoss(big, em, kW, kH, 0.01, 0.1, 1, nullptr), 0.2);
  EXPECT_GT(BoundaryAlignLoss(HardBlob(12, 8, 5), em, kW, kH, 0.01, 0.1, 1, nullptr), 0.3);
  const Image x = SoftBlob(10, 7, 4, 3);
  CheckImageGradient([&](const Image& a, Image* g) { return BoundaryRatioLoss(a, em, kW, kH, 0.01, 0.1, 1.0, g); }, x);
  CheckImageGradient([&](const Image& a, Image* g) { return BoundaryAlignLoss(a, em, kW, kH, 0.01, 0.1, 1.0, g); }, x);
}

// A silhouette as the renderer makes it, in a W×H image: hard 0/1 coverage of a disc, soft
// (noisy) values on the band of pixels within 2 pixels (Chebyshev) of a coverage change, and
// `band` marking them. The disc may touch the image border.
struct BandedImage {
  Image image;
  std::vector<uint8_t> band;
};
BandedImage BandedDisc(int w, int h, double cx, double cy, double r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> soft(0.01, 0.99);
  BandedImage b{Image(static_cast<size_t>(w) * h), std::vector<uint8_t>(static_cast<size_t>(w) * h, 0)};
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) b.image[v * w + u] = std::hypot(u - cx, v - cy) < r ? 1.0 : 0.0;
  const Image hard = b.image;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const double c = hard[v * w + u];
      const bool edge = (u + 1 < w && hard[v * w + u + 1] != c) || (u > 0 && hard[v * w + u - 1] != c) ||
                        (v + 1 < h && hard[(v + 1) * w + u] != c) || (v > 0 && hard[(v - 1) * w + u] != c);
      if (!edge) continue;
      for (int dv = -2; dv <= 2; ++dv)
        for (int du = -2; du <= 2; ++du)
          if (u + du >= 0 && u + du < w && v + dv >= 0 && v + dv < h) b.band[(v + dv) * w + u + du] = 1;
    }
  for (size_t q = 0; q < b.image.size(); ++q)
    if (b.band[q]) b.image[q] = soft(rng);
  return b;
}

// E(A) on the spans near the band (and the observed edges) gives the whole rectangle's values,
// and the boundary terms on it give bit-identical losses and gradients, also when one EdgeMap is
// recomputed for other images and rectangles (its buffers are reused), with the disc on the image
// border, and with an eps whose flat value sqrt(eps²) − eps is not 0 (every pixel computed).
TEST(LossesTest, SparseEdgeMapIsBitIdenticalToTheWholeRectangle) {
  constexpr int w = 48, h = 40;
  auto disc = [&](double cx, double cy, double r) {
    Image d(w * h, 0.0);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) d[v * w + u] = std::hypot(u - cx, v - cy) < r ? 1.0 : 0.0;
    return d;
  };
  const Image m = disc(22.0, 19.0, 11.0), m2 = disc(30.0, 12.0, 8.0);  // observed masks
  EdgeMap sparse;  // reused across the cases
  int sparse_cases = 0;
  for (const double eps : {0.01, 1e-160})
    for (const auto& [cx, cy, r, rect] :
         std::vector<std::tuple<double, double, double, PixelRect>>{{20.5, 18.2, 12.0, PixelRect{3, 2, 44, 37}},
                                                                    {25.3, 20.7, 9.5, PixelRect{0, 0, w - 1, h - 1}},
                                                                    {3.2, 35.6, 10.0, PixelRect{0, 20, 30, h - 1}}}) {
      const BandedImage a = BandedDisc(w, h, cx, cy, r, 7);
      const Image em = SobelMagnitude(m, w, h, eps);
      const EdgeMap full(a.image, w, h, rect, eps);
      sparse.Compute(a.image, w, h, rect, eps, &a.band, &em);
      size_t span_pixels = 0;
      for (const EdgeMap::Span& s : sparse.spans()) span_pixels += s.u1 - s.u0 + 1;
      if (span_pixels < full.size()) ++sparse_cases;
      for (int v = rect.v0; v <= rect.v1; ++v)
        for (int u = rect.u0; u <= rect.u1; ++u) ASSERT_EQ(sparse.at(u, v), full.at(u, v)) << u << "," << v;
      for (const bool align : {false, true}) {
        Image g_full(w * h, 0.0), g_sparse(w * h, 0.0);
        const double l_full = align ? BoundaryAlignLoss(full, em, 0.1, 0.7, &g_full) : BoundaryRatioLoss(full, em, 0.1, 0.7, &g_full);
        const double l_sparse =
            align ? BoundaryAlignLoss(sparse, em, 0.1, 0.7, &g_sparse) : BoundaryRatioLoss(sparse, em, 0.1, 0.7, &g_sparse);
        EXPECT_EQ(l_sparse, l_full) << "align " << align << " eps " << eps;
        double norm = 0;
        for (size_t q = 0; q < g_full.size(); ++q) {
          ASSERT_EQ(g_sparse[q], g_full[q]) << "pixel " << q << " align " << align << " eps " << eps;
          norm += g_full[q] * g_full[q];
        }
        EXPECT_GT(norm, 0);
      }
      // Against another observed map than the spans were made for, the terms visit the whole
      // rectangle and still agree.
      const Image em2 = SobelMagnitude(m2, w, h, eps);
      EXPECT_EQ(BoundaryAlignLoss(sparse, em2, 0.1, 1, nullptr), BoundaryAlignLoss(full, em2, 0.1, 1, nullptr));
    }
  EXPECT_EQ(sparse_cases, 3);  // eps 0.01: sparse; 1e-160 (eps² subnormal): every pixel
}

TEST(LossesTest, DepthTermsValuesAndGradients) {
  const Image m = HardBlob(9, 8, 5);
  std::vector<uint8_t> mb(m.size());
  Image obs(m.size(), 0.0), pred(m.size(), 0.0);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  for (size_t q = 0; q < m.size(); ++q) {
    mb[q] = m[q] > 0.5;
    if (mb[q]) obs[q] = 2.0 + u(rng);
  }
  const Image pm = HardBlob(10, 8, 5);
  for (size_t q = 0; q < m.size(); ++q)
    if (pm[q] > 0.5) pred[q] = 2.3 + u(rng);
  // Perfect prediction: zero loss.
  EXPECT_NEAR(SurfaceDepthLoss(obs, obs, mb, 0.02, 1, nullptr), 0.0, 1e-15);
  EXPECT_NEAR(RootDepthLoss(obs, obs, mb, 0.02, 1, nullptr), 0.0, 1e-15);
  // Constant offset of 0.3 m at 2 m: relative 0.15, linear regime: ρ = 0.15 − 0.01.
  Image shifted = obs;
  for (auto& z : shifted)
    if (z > 0) z += 0.3;
  double mean = 0;
  int n = 0;
  for (double z : obs)
    if (z > 0) mean += z, ++n;
  mean /= n;
  EXPECT_NEAR(RootDepthLoss(shifted, obs, mb, 0.02, 1, nullptr), 0.3 / mean - 0.01, 1e-12);
  EXPECT_NEAR(SurfaceDepthLoss(shifted, obs, mb, 0.02, 1, nullptr), 0.3 / mean - 0.01, 1e-12);
  // Gradients w.r.t. the rendered depth (the coverage, pred > 0, is held fixed).
  auto check = [&](auto fn) {
    Image g(pred.size(), 0.0);
    fn(pred, &g);
    for (size_t q = 0; q < pred.size(); ++q) {
      if (pred[q] == 0) {
        EXPECT_EQ(g[q], 0.0);
        continue;
      }
      Image a = pred, b = pred;
      a[q] += 1e-7;
      b[q] -= 1e-7;
      EXPECT_NEAR(g[q], (fn(a, nullptr) - fn(b, nullptr)) / 2e-7, 1e-6);
    }
  };
  check([&](const Image& p, Image* g) { return SurfaceDepthLoss(p, obs, mb, 0.02, 1.0, g); });
  check([&](const Image& p, Image* g) { return RootDepthLoss(p, obs, mb, 0.02, 1.0, g); });
}

TEST(LossesTest, PoseMse) {
  MatX3d p = MatX3d::Zero(4, 3), p0 = MatX3d::Zero(4, 3);
  p(0, 0) = 5;  // the root row is not part of the prior
  p(2, 1) = 0.3;
  MatX3d g = MatX3d::Zero(4, 3);
  EXPECT_NEAR(PoseMseLoss(p, p0, 2.0, &g), 0.09 / 9, 1e-15);
  EXPECT_NEAR(g(2, 1), 2.0 * 2 * 0.3 / 9, 1e-15);
  EXPECT_EQ(g(0, 0), 0.0);
}

TEST(LossesTest, SecondDifferenceAnalytic) {
  // Constant velocity: zero. x_t = a t²: every second difference is 2a.
  MatXd lin(6, 2), quad(6, 2);
  for (int t = 0; t < 6; ++t) {
    lin.row(t) << 1 + 0.5 * t, -2 + 0.1 * t;
    quad.row(t) << 0.3 * t * t, -0.1 * t * t;
  }
  EXPECT_NEAR(SecondDifferenceLoss(lin, 1, nullptr), 0.0, 1e-20);
  EXPECT_NEAR(SecondDifferenceLoss(quad, 1, nullptr), 0.36 + 0.04, 1e-12);
  EXPECT_EQ(SecondDifferenceLoss(quad.topRows(2), 1, nullptr), 0.0);
  MatXd g = MatXd::Zero(6, 2);
  SecondDifferenceLoss(quad, 1.5, &g);
  for (int t = 0; t < 6; ++t)
    for (int c = 0; c < 2; ++c) {
      MatXd a = quad, b = quad;
      a(t, c) += 1e-6;
      b(t, c) -= 1e-6;
      EXPECT_NEAR(g(t, c), 1.5 * (SecondDifferenceLoss(a, 1, nullptr) - SecondDifferenceLoss(b, 1, nullptr)) / 2e-6,
                  1e-6);
    }
}

TEST(LossesTest, RotationSecondDifference) {
  // Constant angular velocity about a fixed axis is not zero on matrices (R(t) is not linear),
  // but a constant rotation is, and so is any rotation for T < 3. Also check it is invariant to
  // the 2π wrap-around of axis-angle, and its gradient.
  MatX3d constant(5, 3);
  for (int t = 0; t < 5; ++t) constant.row(t) << 0.2, -0.4, 1.1;
  EXPECT_NEAR(RotationSecondDifferenceLoss(constant, 1, nullptr), 0.0, 1e-20);
  // Small angular acceleration about z: R_{t±1} − 2R_t ≈ α·K for α ≪ 1; value matches the matrix formula.
  MatX3d acc(3, 3);
  acc << 0, 0, 0.0, 0, 0, 0.1, 0, 0, 0.3;  // angles 0, 0.1, 0.3: second difference 0.1
  const Mat3d d = model::AxisAngleToMatrix(Vec3d(0, 0, 0.3)) - 2 * model::AxisAngleToMatrix(Vec3d(0, 0, 0.1)) + Mat3d::Identity();
  EXPECT_NEAR(RotationSecondDifferenceLoss(acc, 1, nullptr), d.squaredNorm(), 1e-12);
  MatX3d wrapped = acc;
  wrapped.row(2) << 0, 0, 0.3 - 2 * M_PI;
  EXPECT_NEAR(RotationSecondDifferenceLoss(wrapped, 1, nullptr), d.squaredNorm(), 1e-9);
  MatX3d x(4, 3);
  x << 0.1, 0.2, 0.3, 0.15, 0.1, 0.35, 0.3, -0.1, 0.2, 0.2, 0.0, 0.5;
  MatX3d g = MatX3d::Zero(4, 3);
  RotationSecondDifferenceLoss(x, 1.0, &g);
  for (int t = 0; t < 4; ++t)
    for (int c = 0; c < 3; ++c) {
      MatX3d a = x, b = x;
      a(t, c) += 1e-6;
      b(t, c) -= 1e-6;
      EXPECT_NEAR(g(t, c), (RotationSecondDifferenceLoss(a, 1, nullptr) - RotationSecondDifferenceLoss(b, 1, nullptr)) / 2e-6,
                  1e-6);
    }
}

// The observed depth as world points: each point projects back onto its pixel centre with its
// planar depth; masked pixels without a finite positive depth and unmasked pixels are skipped; the
// stride is the smallest that keeps at most max_points; z̄ is the mean over every valid pixel.
// L_pts' margin (depth_points_margin_px): a square loses `margin` pixels on every side, a line
// thinner than the disc disappears, a pixel at the image border counts as next to background.
TEST(LossesTest, DepthPointsMarginErodesTheMaskByADisc) {
  const Intrinsics k = Intrinsics::FromFocal(20, 20, 16);
  std::vector<uint8_t> mask(20 * 16, 0);
  for (int v = 3; v < 13; ++v)
    for (int u = 4; u < 14; ++u) mask[v * 20 + u] = 1;  // a 10×10 square
  for (int v = 0; v < 16; ++v) mask[v * 20 + 17] = 1;   // a one-pixel line, touching the border
  EXPECT_EQ(ErodedMask(mask, k, 0), mask);
  const std::vector<uint8_t> eroded = ErodedMask(mask, k, 2);
  for (int v = 0; v < 16; ++v)
    for (int u = 0; u < 20; ++u) {
      const bool inner = v >= 5 && v < 11 && u >= 6 && u < 12;  // 2 px inside the square
      EXPECT_EQ(eroded[v * 20 + u], inner ? 1 : 0) << u << "," << v;
    }
  for (int v = 0; v < 16; ++v) mask[v * 20 + 0] = mask[v * 20 + 1] = mask[v * 20 + 2] = 1;  // 3 px at the left border
  const std::vector<uint8_t> border = ErodedMask(mask, k, 1);
  for (int v = 1; v < 15; ++v) {
    EXPECT_EQ(border[v * 20 + 0], 0) << v;  // next to the image's outside
    EXPECT_EQ(border[v * 20 + 1], 1) << v;
  }
}

TEST(LossesTest, BackProjectedDepthPointsLieOnTheirPixels) {
  const Intrinsics k = Intrinsics::FromFocal(30.0, kW, kH);
  const Camera cam = LookAt(Vec3d(0.5, -3.0, 1.0), Vec3d(0, 0, 0.4), k);
  const Image m = HardBlob(9, 8, 6);
  std::vector<uint8_t> mask(m.size());
  Image depth(m.size(), 0.0);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> z(2.5, 3.5);
  double sum = 0;
  int valid = 0;
  for (size_t q = 0; q < m.size(); ++q) {
    mask[q] = m[q] > 0.5;
    depth[q] = z(rng);  // depth outside the mask too: it must be ignored
    if (q % 7 == 0) depth[q] = 0.0;
    if (q % 11 == 0) depth[q] = std::numeric_limits<double>::quiet_NaN();
    if (mask[q] && std::isfinite(depth[q]) && depth[q] > 0) sum += depth[q], ++valid;
  }
  ASSERT_GT(valid, 40);
  const ObservedDepthPoints all = BackProjectObservedDepth(cam, depth, mask, 100000);
  EXPECT_EQ(all.stride, 1);
  EXPECT_EQ(all.points.rows(), valid);
  EXPECT_NEAR(all.mean_depth, sum / valid, 1e-12);
  const Isometry3d cw = cam.camera_from_world();
  for (int i = 0; i < all.points.rows(); ++i) {
    const Vec3d x = all.points.row(i).transpose();
    const Vec2d uv = cam.Project(x);
    const int u = static_cast<int>(std::lround(uv.x())), v = static_cast<int>(std::lround(uv.y()));
    EXPECT_NEAR(uv.x(), u, 1e-9);
    EXPECT_NEAR(uv.y(), v, 1e-9);
    const size_t q = static_cast<size_t>(v) * kW + u;
    EXPECT_TRUE(mask[q]);
    EXPECT_NEAR((cw * x).z(), depth[q], 1e-9);
  }
  const int cap = valid / 3;
  const ObservedDepthPoints sub = BackProjectObservedDepth(cam, depth, mask, cap);
  EXPECT_GE(sub.stride, 2);
  EXPECT_LE(sub.points.rows(), cap);
  EXPECT_GT(BackProjectObservedDepth(cam, depth, mask, sub.points.rows() - 1).stride, sub.stride);
  EXPECT_NEAR(sub.mean_depth, all.mean_depth, 1e-12);  // z̄ from every valid pixel, not the subsample
  EXPECT_EQ(BackProjectObservedDepth(cam, Image(), mask).points.rows(), 0);
}

// `count` points at uniformly random barycentrics of random faces of (v, f).
MatX3d PointsOnFaces(const MatX3d& v, const MatX3i& f, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_int_distribution<int> face(0, static_cast<int>(f.rows()) - 1);
  MatX3d on(count, 3);
  for (int i = 0; i < on.rows(); ++i) {
    double a = u01(rng), b = u01(rng);
    if (a + b > 1) a = 1 - a, b = 1 - b;
    const int k = face(rng);
    on.row(i) = (1 - a - b) * v.row(f(k, 0)) + a * v.row(f(k, 1)) + b * v.row(f(k, 2));
  }
  return on;
}

// L_pts: analytic values in both zones of ρ (a point above a triangle's interior, a point beyond
// its vertex), zero loss and zero gradient for points on the faces (not only at vertices), and
// the gradient w.r.t. the vertices against central differences.
TEST(LossesTest, DepthPointsValuesAndGradient) {
  const double zbar = 3.0, beta = 0.02;
  MatX3d tri(3, 3);
  tri << 0, 0, 3, 0.3, 0, 3, 0, 0.3, 3;
  MatX3i f1(1, 3);
  f1 << 0, 1, 2;
  MatX3d p(1, 3);
  p << 0.05, 0.06, 3.03;  // 3 cm above the face: r = 0.01 < β
  EXPECT_NEAR(DepthPointsLoss(p, zbar, tri, f1, beta, 1.0, nullptr), 0.5 * 0.01 * 0.01 / beta, 1e-15);
  p << 0.05, 0.06, 3.3;  // 0.3 m above: r = 0.1, linear zone
  EXPECT_NEAR(DepthPointsLoss(p, zbar, tri, f1, beta, 1.0, nullptr), 0.1 - 0.5 * beta, 1e-14);
  p << -0.18, -0.24, 3.0;  // beyond vertex 0, 0.3 m from it
  EXPECT_NEAR(DepthPointsLoss(p, zbar, tri, f1, beta, 1.0, nullptr), 0.1 - 0.5 * beta, 1e-14);

  // A sphere of radius 0.4 m at 3 m (642 vertices, acute faces): points at random barycentrics
  // of random faces lie on the model, so loss and gradient vanish.
  MatX3d v;
  MatX3i f;
  testing::Icosphere(3, 0.4, Vec3d(0.1, -0.1, 3.0), &v, &f);
  const MatX3d on = PointsOnFaces(v, f, 200, 11);
  MatX3d g = MatX3d::Zero(v.rows(), 3);
  EXPECT_LT(DepthPointsLoss(on, zbar, v, f, beta, 1.0, &g), 1e-25);
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-12);
  // Points off the surface along the normal (1 cm: quadratic zone; 15 cm: linear), inside and out.
  MatX3d off(40, 3);
  for (int i = 0; i < off.rows(); ++i) {
    const Vec3d x = on.row(i).transpose(), centre(0.1, -0.1, 3.0);
    const double h = (i % 2 ? 0.01 : 0.15) * (i % 4 < 2 ? 1.0 : -0.5);
    off.row(i) = (x + h * (x - centre).normalized()).transpose();
  }
  g.setZero();
  const double scale = 2.5;
  const double value = DepthPointsLoss(off, zbar, v, f, beta, scale, &g);
  EXPECT_GT(value, 0);
  double norm = 0;
  int compared = 0;
  for (int j = 0; j < v.rows(); ++j)
    for (int c = 0; c < 3; ++c) {
      MatX3d a = v, b = v;
      a(j, c) += 1e-7;
      b(j, c) -= 1e-7;
      const double fd =
          scale * (DepthPointsLoss(off, zbar, a, f, beta, 1.0, nullptr) - DepthPointsLoss(off, zbar, b, f, beta, 1.0, nullptr)) / 2e-7;
      EXPECT_NEAR(g(j, c), fd, 1e-6 + 1e-5 * std::abs(fd)) << "vertex " << j << " axis " << c;
      norm += g(j, c) * g(j, c);
      compared += std::abs(fd) > 1e-4;
    }
  EXPECT_GT(norm, 0);
  EXPECT_GT(compared, 60);
}

// L_pts's depth-error model (DepthPointsErrorModel). A known depth scale: points of the model seen
// at 1/k of their depth from the camera are back on the surface with a = log k (zero loss and
// gradient). The robustifier's value against its formula for three points above one face, and the
// gradients w.r.t. the vertices and a against central differences, with and without it.
TEST(LossesTest, DepthPointsErrorModelValuesAndGradients) {
  const double zbar = 3.0, beta = 0.02;
  MatX3d v;
  MatX3i f;
  testing::Icosphere(3, 0.4, Vec3d(0.1, -0.1, 3.0), &v, &f);
  const MatX3d on = PointsOnFaces(v, f, 150, 5);
  DepthPointsErrorModel error;
  error.camera_centre = Vec3d(0.2, -0.3, 0.1);
  const double k = 1.04;  // the observed depth is 1/k of the true one
  const MatX3d seen = (((on.rowwise() - error.camera_centre.transpose()) / k).rowwise() + error.camera_centre.transpose());
  DepthPointsWorkspace ws;
  EXPECT_GT(DepthPointsLoss(seen, zbar, v, f, beta, error, 1.0, nullptr, nullptr, &ws), 1e-3);
  error.log_scale = std::log(k);
  MatX3d g = MatX3d::Zero(v.rows(), 3);
  double ga = 0;
  EXPECT_LT(DepthPointsLoss(seen, zbar, v, f, beta, error, 1.0, &g, &ga, &ws), 1e-20);
  EXPECT_LT(g.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT(std::abs(ga), 1e-10);
  // a = 0 and no robustifier: the plain L_pts.
  EXPECT_EQ(DepthPointsLoss(seen, zbar, v, f, beta, DepthPointsErrorModel(), 1.0, nullptr, nullptr, &ws),
            DepthPointsLoss(seen, zbar, v, f, beta, 1.0, nullptr));

  // The robustifier's value: three points 3, 9 and 60 cm above a face (r = 0.01, 0.03, 0.2).
  MatX3d tri(3, 3);
  tri << 0, 0, 3, 0.3, 0, 3, 0, 0.3, 3;
  MatX3i f1(1, 3);
  f1 << 0, 1, 2;
  MatX3d three(3, 3);
  three << 0.05, 0.06, 3.03, 0.06, 0.05, 3.09, 0.04, 0.04, 3.6;
  DepthPointsErrorModel robust;
  robust.robust_k = 3;
  const double cauchy_a = SmoothL1(3 * 0.03, beta);  // A from m = 0.03
  double expected = 0;
  for (double r : {0.01, 0.03, 0.2}) expected += cauchy_a * std::log(1 + SmoothL1(r, beta) / cauchy_a) / 3;
  EXPECT_NEAR(DepthPointsLoss(three, zbar, tri, f1, beta, robust, 1.0, nullptr, nullptr, &ws), expected, 1e-14);
  double median = 0;
  DepthPointsLoss(three, zbar, tri, f1, beta, DepthPointsErrorModel(), 1.0, nullptr, nullptr, &ws, &median);
  EXPECT_NEAR(median, 0.03, 1e-14);
  // Each point pulls the face up (dL/dz < 0) with ρ'(r_i) × its weight 1/(1 + ρ_i/A), m held fixed.
  MatX3d g_robust = MatX3d::Zero(3, 3);
  DepthPointsLoss(three, zbar, tri, f1, beta, robust, 1.0, &g_robust, nullptr, &ws);
  double expected_pull = 0;
  for (double r : {0.01, 0.03, 0.2})
    expected_pull += SmoothL1Derivative(r, beta) / (1 + SmoothL1(r, beta) / cauchy_a) / (3 * zbar);
  EXPECT_NEAR(g_robust.col(2).sum(), -expected_pull, 1e-12);

  // Gradients against central differences: points off the sphere by 1 cm … 50 cm (a few far ones,
  // as the mask's edge gives), a = 0.03, with and without the robustifier.
  MatX3d off(60, 3);
  const Vec3d centre(0.1, -0.1, 3.0);
  for (int i = 0; i < off.rows(); ++i) {
    const Vec3d x = on.row(i).transpose();
    const double h = i % 10 == 0 ? 0.5 : (i % 2 ? 0.01 : 0.08) * (i % 4 < 2 ? 1.0 : -0.5);
    off.row(i) = (x + h * (x - centre).normalized()).transpose();
  }
  for (double kappa : {0.0, 3.0}) {
    SCOPED_TRACE(kappa);
    DepthPointsErrorModel e;
    e.camera_centre = error.camera_centre;
    e.log_scale = 0.03;
    e.robust_k = kappa;
    const double scale = 2.5;
    g.setZero();
    ga = 0;
    double m = 0;
    EXPECT_GT(DepthPointsLoss(off, zbar, v, f, beta, e, scale, &g, &ga, &ws, &m), 0);
    e.robust_median = m;  // the scale estimate is held fixed (the fit holds it between its epochs' gradients)
    auto loss = [&](const MatX3d& vertices, double a) {
      DepthPointsErrorModel q = e;
      q.log_scale = a;
      return DepthPointsLoss(off, zbar, vertices, f, beta, q, 1.0, nullptr, nullptr, &ws);
    };
    const double h = 1e-7;
    const double fd_a = scale * (loss(v, e.log_scale + h) - loss(v, e.log_scale - h)) / (2 * h);
    EXPECT_GT(std::abs(fd_a), 1e-3);
    EXPECT_NEAR(ga, fd_a, 1e-6 + 1e-5 * std::abs(fd_a));
    int compared = 0;
    for (int j = 0; j < v.rows(); ++j)
      for (int c = 0; c < 3; ++c) {
        MatX3d a = v, b = v;
        a(j, c) += h;
        b(j, c) -= h;
        const double fd = scale * (loss(a, e.log_scale) - loss(b, e.log_scale)) / (2 * h);
        EXPECT_NEAR(g(j, c), fd, 1e-6 + 1e-5 * std::abs(fd)) << "vertex " << j << " axis " << c;
        compared += std::abs(fd) > 1e-4;
      }
    EXPECT_GT(compared, 40);
  }
}

}  // namespace
}  // namespace paw4d::recon
