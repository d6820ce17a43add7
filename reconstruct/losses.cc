#include "reconstruct/losses.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "model/model.h"

namespace paw4d::recon {

double SmoothL1(double x, double beta) {
  const double a = std::abs(x);
  return a < beta ? 0.5 * x * x / beta : a - 0.5 * beta;
}

double SmoothL1Derivative(double x, double beta) {
  if (std::abs(x) < beta) return x / beta;
  return x > 0 ? 1.0 : -1.0;
}

double DiceLoss(const Image& pred, const Image& obs, double eps, double scale, Image* grad_pred) {
  PAW4D_CHECK(pred.size() == obs.size(), "dice: sizes {} and {}", pred.size(), obs.size());
  double inter = 0, sum = eps;
  for (size_t q = 0; q < pred.size(); ++q) {
    inter += pred[q] * obs[q];
    sum += pred[q] + obs[q];
  }
  const double loss = 1.0 - 2.0 * inter / sum;
  if (grad_pred) {
    // d/dA_q of −2I/S = −2 (M_q S − I) / S².
    const double s2 = sum * sum;
    for (size_t q = 0; q < pred.size(); ++q) (*grad_pred)[q] += scale * -2.0 * (obs[q] * sum - inter) / s2;
  }
  return loss;
}

PixelRect PixelRect::Union(const PixelRect& o) const {
  if (empty()) return o;
  if (o.empty()) return *this;
  return {std::min(u0, o.u0), std::min(v0, o.v0), std::max(u1, o.u1), std::max(v1, o.v1)};
}

PixelRect PixelRect::Grown(int pixels, int width, int height) const {
  if (empty()) return *this;
  return {std::max(0, u0 - pixels), std::max(0, v0 - pixels), std::min(width - 1, u1 + pixels),
          std::min(height - 1, v1 + pixels)};
}

namespace {

// Correlation with the Sobel kernels, zero padding, inside `r` only.
void SobelXY(const Image& x, int w, int h, const PixelRect& r, Image* gx, Image* gy) {
  auto at = [&](int u, int v) -> double {
    return (u < 0 || v < 0 || u >= w || v >= h) ? 0.0 : x[static_cast<size_t>(v) * w + u];
  };
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * w + u;
      double a, b, c, d, f, g, hh, i;
      if (u > 0 && v > 0 && u + 1 < w && v + 1 < h) {
        const double* p = &x[q];
        a = p[-w - 1], b = p[-w], c = p[-w + 1], d = p[-1], f = p[1], g = p[w - 1], hh = p[w], i = p[w + 1];
      } else {
        a = at(u - 1, v - 1), b = at(u, v - 1), c = at(u + 1, v - 1), d = at(u - 1, v), f = at(u + 1, v);
        g = at(u - 1, v + 1), hh = at(u, v + 1), i = at(u + 1, v + 1);
      }
      (*gx)[q] = (c + 2 * f + i) - (a + 2 * d + g);
      (*gy)[q] = (g + 2 * hh + i) - (a + 2 * b + c);
    }
}

PixelRect RoiOrFull(const PixelRect* roi, int w, int h) { return roi ? *roi : PixelRect::Full(w, h); }

}  // namespace

Image SobelMagnitude(const Image& image, int width, int height, double eps, const PixelRect* roi) {
  PAW4D_CHECK(image.size() == static_cast<size_t>(width) * height, "sobel: size {} != {}x{}", image.size(), width,
              height);
  const PixelRect r = RoiOrFull(roi, width, height);
  Image gx(image.size(), 0.0), gy(image.size(), 0.0), mag(image.size(), 0.0);
  SobelXY(image, width, height, r, &gx, &gy);
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * width + u;
      mag[q] = std::sqrt(gx[q] * gx[q] + gy[q] * gy[q] + eps * eps) - eps;
    }
  return mag;
}

void SobelMagnitudeBackward(const Image& image, int w, int h, double eps, const Image& grad_mag, Image* grad_image,
                            const PixelRect* roi) {
  const PixelRect r = RoiOrFull(roi, w, h);
  Image gx(image.size(), 0.0), gy(image.size(), 0.0);
  SobelXY(image, w, h, r, &gx, &gy);
  // dE/dGx = Gx / sqrt(Gx² + Gy² + eps²); zero outside r.
  Image dgx(image.size(), 0.0), dgy(image.size(), 0.0);
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * w + u;
      const double n = std::sqrt(gx[q] * gx[q] + gy[q] * gy[q] + eps * eps);
      dgx[q] = grad_mag[q] * gx[q] / n;
      dgy[q] = grad_mag[q] * gy[q] / n;
    }
  // Adjoint of correlation with kernel K: dX(p) = Σ_k K(k) dG(p − k).
  auto at = [&](const Image& img, int u, int v) -> double {
    return (u < 0 || v < 0 || u >= w || v >= h) ? 0.0 : img[static_cast<size_t>(v) * w + u];
  };
  const PixelRect out = r.Grown(1, w, h);
  for (int v = out.v0; v <= out.v1; ++v)
    for (int u = out.u0; u <= out.u1; ++u) {
      double s = 0;
      s += (at(dgx, u - 1, v + 1) + 2 * at(dgx, u - 1, v) + at(dgx, u - 1, v - 1));
      s -= (at(dgx, u + 1, v + 1) + 2 * at(dgx, u + 1, v) + at(dgx, u + 1, v - 1));
      s += (at(dgy, u + 1, v - 1) + 2 * at(dgy, u, v - 1) + at(dgy, u - 1, v - 1));
      s -= (at(dgy, u + 1, v + 1) + 2 * at(dgy, u, v + 1) + at(dgy, u - 1, v + 1));
      (*grad_image)[static_cast<size_t>(v) * w + u] += s;
    }
}

double BoundaryRatioLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi) {
  const PixelRect r = RoiOrFull(roi, width, height);
  const Image e = SobelMagnitude(pred, width, height, edge_eps, &r);
  double sum_pred = 0, sum_obs = 1e-6;
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * width + u;
      sum_pred += e[q];
      sum_obs += obs_edges[q];
    }
  const double x = sum_pred / sum_obs - 1.0;
  const double loss = SmoothL1(x, beta);
  if (grad_pred) {
    Image grad_e(e.size(), scale * SmoothL1Derivative(x, beta) / sum_obs);
    SobelMagnitudeBackward(pred, width, height, edge_eps, grad_e, grad_pred, &r);
  }
  return loss;
}

double BoundaryAlignLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi) {
  const PixelRect r = RoiOrFull(roi, width, height);
  const Image e = SobelMagnitude(pred, width, height, edge_eps, &r);
  double sum_obs = 1e-6, total = 0;
  Image grad_e;
  if (grad_pred) grad_e.assign(e.size(), 0.0);
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * width + u;
      sum_obs += obs_edges[q];
      total += SmoothL1(e[q] - obs_edges[q], beta);
    }
  if (grad_pred) {
    for (int v = r.v0; v <= r.v1; ++v)
      for (int u = r.u0; u <= r.u1; ++u) {
        const size_t q = static_cast<size_t>(v) * width + u;
        grad_e[q] = scale * SmoothL1Derivative(e[q] - obs_edges[q], beta) / sum_obs;
      }
    SobelMagnitudeBackward(pred, width, height, edge_eps, grad_e, grad_pred, &r);
  }
  return total / sum_obs;
}

double SurfaceDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                        double beta, double scale, Image* grad, int64_t* num_pixels) {
  double ref = 0;
  int64_t nref = 0;
  for (size_t q = 0; q < obs_depth.size(); ++q)
    if (obs_mask[q] && obs_depth[q] > 0) ref += obs_depth[q], ++nref;
  int64_t n = 0;
  for (size_t q = 0; q < obs_depth.size(); ++q)
    if (obs_mask[q] && obs_depth[q] > 0 && pred_depth[q] > 0) ++n;
  if (num_pixels) *num_pixels = n;
  if (n == 0 || nref == 0) return 0.0;
  ref /= nref;
  double total = 0;
  for (size_t q = 0; q < obs_depth.size(); ++q) {
    if (!(obs_mask[q] && obs_depth[q] > 0 && pred_depth[q] > 0)) continue;
    const double r = (pred_depth[q] - obs_depth[q]) / ref;
    total += SmoothL1(r, beta);
    if (grad) (*grad)[q] += scale * SmoothL1Derivative(r, beta) / (ref * n);
  }
  return total / n;
}

double RootDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                     double beta, double scale, Image* grad) {
  double sp = 0, so = 0;
  int64_t np = 0, no = 0;
  for (size_t q = 0; q < obs_depth.size(); ++q) {
    if (pred_depth[q] > 0) sp += pred_depth[q], ++np;
    if (obs_mask[q] && obs_depth[q] > 0) so += obs_depth[q], ++no;
  }
  if (np == 0 || no == 0) return 0.0;
  const double zp = sp / np, zo = so / no;
  const double r = (zp - zo) / zo;
  if (grad) {
    const double g = scale * SmoothL1Derivative(r, beta) / (zo * np);
    for (size_t q = 0; q < obs_depth.size(); ++q)
      if (pred_depth[q] > 0) (*grad)[q] += g;
  }
  return SmoothL1(r, beta);
}

double PoseMseLoss(const MatX3d& pose, const MatX3d& pose_init, double scale, MatX3d* grad) {
  PAW4D_CHECK(pose.rows() == pose_init.rows(), "pose rows {} vs {}", pose.rows(), pose_init.rows());
  const int n = 3 * (static_cast<int>(pose.rows()) - 1);
  if (n <= 0) return 0.0;
  double total = 0;
  for (int k = 1; k < pose.rows(); ++k)
    for (int c = 0; c < 3; ++c) {
      const double d = pose(k, c) - pose_init(k, c);
      total += d * d;
      if (grad) (*grad)(k, c) += scale * 2.0 * d / n;
    }
  return total / n;
}

double SecondDifferenceLoss(const MatXd& x, double scale, MatXd* grad) {
  const int t_count = static_cast<int>(x.rows());
  if (t_count < 3) return 0.0;
  const double norm = 1.0 / (t_count - 2);
  double total = 0;
  for (int t = 1; t + 1 < t_count; ++t) {
    const Eigen::RowVectorXd a = x.row(t + 1) - 2.0 * x.row(t) + x.row(t - 1);
    total += a.squaredNorm();
    if (grad) {
      const Eigen::RowVectorXd g = scale * 2.0 * norm * a;
      grad->row(t + 1) += g;
      grad->row(t) -= 2.0 * g;
      grad->row(t - 1) += g;
    }
  }
  return total * norm;
}

double RotationSecondDifferenceLoss(const MatX3d& aa, double scale, MatX3d* grad) {
  const int t_count = static_cast<int>(aa.rows());
  if (t_count < 3) return 0.0;
  std::vector<Mat3d> r(t_count), dr(3 * t_count);
  for (int t = 0; t < t_count; ++t) model::AxisAngleToMatrixJacobian(aa.row(t).transpose(), &r[t], &dr[3 * t]);
  const double norm = 1.0 / (t_count - 2);
  std::vector<Mat3d> g(t_count, Mat3d::Zero());
  double total = 0;
  for (int t = 1; t + 1 < t_count; ++t) {
    const Mat3d a = r[t + 1] - 2.0 * r[t] + r[t - 1];
    total += a.squaredNorm();
    const Mat3d ga = 2.0 * norm * a;
    g[t + 1] += ga;
    g[t] -= 2.0 * ga;
    g[t - 1] += ga;
  }
  if (grad)
    for (int t = 0; t < t_count; ++t)
      for (int c = 0; c < 3; ++c) (*grad)(t, c) += scale * g[t].cwiseProduct(dr[3 * t + c]).sum();
  return total * norm;
}

}  // namespace paw4d::recon
