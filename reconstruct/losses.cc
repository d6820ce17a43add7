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

namespace {
// Calls fn(q) for the pixels of `roi` (all `npix` pixels when null) in row-major order: the
// sums below visit the pixels that contribute in the same order either way.
template <class Fn>
void ForEachPixel(size_t npix, const ImageRoi* roi, Fn&& fn) {
  if (roi == nullptr) {
    for (size_t q = 0; q < npix; ++q) fn(q);
    return;
  }
  const PixelRect& r = roi->rect;
  for (int v = r.v0; v <= r.v1; ++v) {
    const size_t row = static_cast<size_t>(v) * roi->width;
    for (int u = r.u0; u <= r.u1; ++u) fn(row + u);
  }
}
}  // namespace

double DiceLoss(const Image& pred, const Image& obs, double eps, double scale, Image* grad_pred, const ImageRoi* roi) {
  PAW4D_CHECK(pred.size() == obs.size(), "dice: sizes {} and {}", pred.size(), obs.size());
  double inter = 0, sum = eps;
  ForEachPixel(pred.size(), roi, [&](size_t q) {
    inter += pred[q] * obs[q];
    sum += pred[q] + obs[q];
  });
  const double loss = 1.0 - 2.0 * inter / sum;
  if (grad_pred) {
    // d/dA_q of −2I/S = −2 (M_q S − I) / S².
    const double s2 = sum * sum;
    ForEachPixel(pred.size(), roi, [&](size_t q) { (*grad_pred)[q] += scale * -2.0 * (obs[q] * sum - inter) / s2; });
  }
  return loss;
}

namespace {

PixelRect RoiOrFull(const PixelRect* roi, int w, int h) { return roi ? *roi : PixelRect::Full(w, h); }

}  // namespace

EdgeMap::EdgeMap(const Image& x, int w, int h, const PixelRect& r, double eps) : w_(w), h_(h), r_(r) {
  PAW4D_CHECK(x.size() == static_cast<size_t>(w) * h, "sobel: size {} != {}x{}", x.size(), w, h);
  rw_ = r.empty() ? 0 : r.u1 - r.u0 + 1;
  rh_ = r.empty() ? 0 : r.v1 - r.v0 + 1;
  const size_t n = static_cast<size_t>(rw_) * rh_;
  gx_.resize(n);
  gy_.resize(n);
  norm_.resize(n);
  mag_.resize(n);
  // Correlation with the Sobel kernels, zero padding outside the image.
  auto pixel = [&](int u, int v) -> double {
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
        a = pixel(u - 1, v - 1), b = pixel(u, v - 1), c = pixel(u + 1, v - 1), d = pixel(u - 1, v), f = pixel(u + 1, v);
        g = pixel(u - 1, v + 1), hh = pixel(u, v + 1), i = pixel(u + 1, v + 1);
      }
      const size_t k = Local(u, v);
      gx_[k] = (c + 2 * f + i) - (a + 2 * d + g);
      gy_[k] = (g + 2 * hh + i) - (a + 2 * b + c);
      norm_[k] = std::sqrt(gx_[k] * gx_[k] + gy_[k] * gy_[k] + eps * eps);
      mag_[k] = norm_[k] - eps;
    }
}

void EdgeMap::Backward(const std::vector<double>& grad_mag, Image* grad_image) const {
  if (r_.empty()) return;
  PAW4D_CHECK(grad_mag.size() == mag_.size(), "edge map gradient: {} values for {}", grad_mag.size(), mag_.size());
  // dE/dGx = Gx / sqrt(Gx² + Gy² + eps²), held in buffers padded by 2 pixels of zeros: the
  // adjoint reads one pixel beyond the rectangle grown by one, where the gradient is 0.
  const int pw = rw_ + 4, ph = rh_ + 4;
  std::vector<double> dgx(static_cast<size_t>(pw) * ph, 0.0), dgy(static_cast<size_t>(pw) * ph, 0.0);
  for (int j = 0; j < rh_; ++j)
    for (int i = 0; i < rw_; ++i) {
      const size_t k = static_cast<size_t>(j) * rw_ + i;
      const size_t pk = static_cast<size_t>(j + 2) * pw + (i + 2);
      dgx[pk] = grad_mag[k] * gx_[k] / norm_[k];
      dgy[pk] = grad_mag[k] * gy_[k] / norm_[k];
    }
  // Adjoint of correlation with kernel K: dX(p) = Σ_k K(k) dG(p − k) (the sums and their order
  // of a zero-padded whole-image pass).
  const PixelRect out = r_.Grown(1, w_, h_);
  for (int v = out.v0; v <= out.v1; ++v) {
    // Rows v − 1, v, v + 1 of the padded buffers; column u is at index u − r.u0 + 2.
    const size_t row = static_cast<size_t>(v - r_.v0 + 1) * pw;
    const double* xm = dgx.data() + row + 2;
    const double* x0 = xm + pw;
    const double* xp = x0 + pw;
    const double* ym = dgy.data() + row + 2;
    const double* yp = ym + 2 * pw;
    double* gi = grad_image->data() + static_cast<size_t>(v) * w_;
    for (int u = out.u0; u <= out.u1; ++u) {
      const int i = u - r_.u0;
      double s = 0;
      s += (xp[i - 1] + 2 * x0[i - 1] + xm[i - 1]);
      s -= (xp[i + 1] + 2 * x0[i + 1] + xm[i + 1]);
      s += (ym[i + 1] + 2 * ym[i] + ym[i - 1]);
      s -= (yp[i + 1] + 2 * yp[i] + yp[i - 1]);
      gi[u] += s;
    }
  }
}

Image SobelMagnitude(const Image& image, int width, int height, double eps, const PixelRect* roi) {
  PAW4D_CHECK(image.size() == static_cast<size_t>(width) * height, "sobel: size {} != {}x{}", image.size(), width,
              height);
  const PixelRect r = RoiOrFull(roi, width, height);
  const EdgeMap e(image, width, height, r, eps);
  Image mag(image.size(), 0.0);
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) mag[static_cast<size_t>(v) * width + u] = e.at(u, v);
  return mag;
}

void SobelMagnitudeBackward(const Image& image, int w, int h, double eps, const Image& grad_mag, Image* grad_image,
                            const PixelRect* roi) {
  const PixelRect r = RoiOrFull(roi, w, h);
  const EdgeMap e(image, w, h, r, eps);
  std::vector<double> g(e.size());
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) g[e.Local(u, v)] = grad_mag[static_cast<size_t>(v) * w + u];
  e.Backward(g, grad_image);
}

double BoundaryRatioLoss(const EdgeMap& e, const Image& obs_edges, double beta, double scale, Image* grad_pred) {
  const PixelRect& r = e.rect();
  double sum_pred = 0, sum_obs = 1e-6;
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      sum_pred += e.at(u, v);
      sum_obs += obs_edges[static_cast<size_t>(v) * e.width() + u];
    }
  const double x = sum_pred / sum_obs - 1.0;
  const double loss = SmoothL1(x, beta);
  if (grad_pred) e.Backward(std::vector<double>(e.size(), scale * SmoothL1Derivative(x, beta) / sum_obs), grad_pred);
  return loss;
}

double BoundaryAlignLoss(const EdgeMap& e, const Image& obs_edges, double beta, double scale, Image* grad_pred) {
  const PixelRect& r = e.rect();
  double sum_obs = 1e-6, total = 0;
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) {
      const size_t q = static_cast<size_t>(v) * e.width() + u;
      sum_obs += obs_edges[q];
      total += SmoothL1(e.at(u, v) - obs_edges[q], beta);
    }
  if (grad_pred) {
    std::vector<double> g(e.size());
    for (int v = r.v0; v <= r.v1; ++v)
      for (int u = r.u0; u <= r.u1; ++u)
        g[e.Local(u, v)] =
            scale * SmoothL1Derivative(e.at(u, v) - obs_edges[static_cast<size_t>(v) * e.width() + u], beta) / sum_obs;
    e.Backward(g, grad_pred);
  }
  return total / sum_obs;
}

double BoundaryRatioLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi) {
  return BoundaryRatioLoss(EdgeMap(pred, width, height, RoiOrFull(roi, width, height), edge_eps), obs_edges, beta,
                           scale, grad_pred);
}

double BoundaryAlignLoss(const Image& pred, const Image& obs_edges, int width, int height, double edge_eps,
                         double beta, double scale, Image* grad_pred, const PixelRect* roi) {
  return BoundaryAlignLoss(EdgeMap(pred, width, height, RoiOrFull(roi, width, height), edge_eps), obs_edges, beta,
                           scale, grad_pred);
}

double SurfaceDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                        double beta, double scale, Image* grad, int64_t* num_pixels, const ImageRoi* roi) {
  double ref = 0;
  int64_t nref = 0;
  int64_t n = 0;
  ForEachPixel(obs_depth.size(), roi, [&](size_t q) {
    if (obs_mask[q] && obs_depth[q] > 0) {
      ref += obs_depth[q], ++nref;
      if (pred_depth[q] > 0) ++n;
    }
  });
  if (num_pixels) *num_pixels = n;
  if (n == 0 || nref == 0) return 0.0;
  ref /= nref;
  double total = 0;
  ForEachPixel(obs_depth.size(), roi, [&](size_t q) {
    if (!(obs_mask[q] && obs_depth[q] > 0 && pred_depth[q] > 0)) return;
    const double r = (pred_depth[q] - obs_depth[q]) / ref;
    total += SmoothL1(r, beta);
    if (grad) (*grad)[q] += scale * SmoothL1Derivative(r, beta) / (ref * n);
  });
  return total / n;
}

double RootDepthLoss(const Image& pred_depth, const Image& obs_depth, const std::vector<uint8_t>& obs_mask,
                     double beta, double scale, Image* grad, const ImageRoi* roi) {
  double sp = 0, so = 0;
  int64_t np = 0, no = 0;
  ForEachPixel(obs_depth.size(), roi, [&](size_t q) {
    if (pred_depth[q] > 0) sp += pred_depth[q], ++np;
    if (obs_mask[q] && obs_depth[q] > 0) so += obs_depth[q], ++no;
  });
  if (np == 0 || no == 0) return 0.0;
  const double zp = sp / np, zo = so / no;
  const double r = (zp - zo) / zo;
  if (grad) {
    const double g = scale * SmoothL1Derivative(r, beta) / (zo * np);
    ForEachPixel(obs_depth.size(), roi, [&](size_t q) {
      if (pred_depth[q] > 0) (*grad)[q] += g;
    });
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
