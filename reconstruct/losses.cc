#include "reconstruct/losses.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "model/model.h"

namespace paw4d::recon {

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

EdgeMap::EdgeMap(const Image& x, int w, int h, const PixelRect& r, double eps) { Compute(x, w, h, r, eps); }

void EdgeMap::ClearSpans() {
  for (const Span& s : spans_) std::fill_n(mag_.begin() + static_cast<ptrdiff_t>(Local(s.u0, s.v)), s.u1 - s.u0 + 1, 0.0);
  spans_.clear();
}

void EdgeMap::MakeSpans(const std::vector<uint8_t>* soft, const Image* other) {
  row_spans_.assign(1, 0);
  if (!sparse_) {
    for (int v = r_.v0; v <= r_.v1; ++v) {
      spans_.push_back(Span{v, r_.u0, r_.u1});
      row_spans_.push_back(static_cast<int32_t>(spans_.size()));
    }
    return;
  }
  // Per row v: col[i] = a soft pixel in rows v − 1 .. v + 1 of column r.u0 − 1 + i (0 outside
  // the image), on[i] = col[i .. i + 2] has one, or `other` is non-zero at (r.u0 + i, v).
  const int nc = rw_ + 2;
  near_soft_.assign(static_cast<size_t>(2 * nc + w_ + 2), 0);
  uint8_t* col = near_soft_.data();
  uint8_t* on = col + nc;
  const uint8_t* zero_row = on + nc;  // w_ + 2 zeros
  const int ua = std::max(0, r_.u0 - 1), ub = std::min(w_ - 1, r_.u1 + 1);
  const int ia = ua - (r_.u0 - 1), n = ub - ua + 1;  // col index of column ua, columns inside the image
  auto soft_row = [&](int v) { return v < 0 || v >= h_ ? zero_row : soft->data() + static_cast<size_t>(v) * w_ + ua; };
  for (int v = r_.v0; v <= r_.v1; ++v) {
    const uint8_t *s0 = soft_row(v - 1), *s1 = soft_row(v), *s2 = soft_row(v + 1);
    uint8_t* c = col + ia;
    for (int i = 0; i < n; ++i) c[i] = s0[i] | s1[i] | s2[i];
    for (int i = 0; i < rw_; ++i) on[i] = col[i] | col[i + 1] | col[i + 2];
    if (other) {
      const double* o = other->data() + static_cast<size_t>(v) * w_ + r_.u0;
      for (int i = 0; i < rw_; ++i) on[i] |= static_cast<uint8_t>(o[i] != 0);
    }
    // The Sobel of the image border reads the zero padding.
    if (v == 0 || v == h_ - 1) std::fill_n(on, rw_, 1);
    if (r_.u0 == 0) on[0] = 1;
    if (r_.u1 == w_ - 1) on[rw_ - 1] = 1;
    for (int i = 0; i < rw_;) {
      if (!on[i]) {
        ++i;
        continue;
      }
      int j = i;
      while (j + 1 < rw_ && on[j + 1]) ++j;
      spans_.push_back(Span{v, r_.u0 + i, r_.u0 + j});
      i = j + 1;
    }
    row_spans_.push_back(static_cast<int32_t>(spans_.size()));
  }
}

void EdgeMap::Compute(const Image& x, int w, int h, const PixelRect& r, double eps, const std::vector<uint8_t>* soft,
                      const Image* other) {
  PAW4D_CHECK(x.size() == static_cast<size_t>(w) * h, "sobel: size {} != {}x{}", x.size(), w, h);
  PAW4D_CHECK(!soft || soft->size() == x.size(), "sobel: soft mask size {} != {}", soft ? soft->size() : 0, x.size());
  PAW4D_CHECK(!other || other->size() == x.size(), "sobel: other map size {} != {}", other ? other->size() : 0, x.size());
  ClearSpans();  // mag_ is 0 again everywhere (in the old layout, hence in any)
  w_ = w, h_ = h, r_ = r;
  rw_ = r.empty() ? 0 : r.u1 - r.u0 + 1;
  rh_ = r.empty() ? 0 : r.v1 - r.v0 + 1;
  const size_t n = size();
  if (mag_.size() < n) mag_.resize(n, 0.0);
  if (gx_.size() < n) gx_.resize(n), gy_.resize(n), norm_.resize(n);
  // Flat pixels (Gx = Gy = 0) have E = sqrt(eps²) − eps: skipped only where that is exactly 0.
  sparse_ = soft != nullptr && std::sqrt(eps * eps) - eps == 0;
  other_ = sparse_ ? other : nullptr;
  MakeSpans(soft, other_);
  // Correlation with the Sobel kernels, zero padding outside the image.
  auto pixel = [&](int u, int v) -> double {
    return (u < 0 || v < 0 || u >= w || v >= h) ? 0.0 : x[static_cast<size_t>(v) * w + u];
  };
  for (const Span& s : spans_) {
    const int v = s.v;
    for (int u = s.u0; u <= s.u1; ++u) {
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
}

template <class GradAt>
void EdgeMap::BackwardImpl(GradAt&& grad_at, Image* grad_image) const {
  if (r_.empty()) return;
  // dE/dGx = Gx / sqrt(Gx² + Gy² + eps²), held in buffers padded by 2 pixels of zeros: the
  // adjoint reads one pixel beyond the rectangle grown by one, where the gradient is 0. Outside
  // the spans Gx = Gy = 0, so dE/dG is 0 there (the buffers' zeros).
  const int pw = rw_ + 4, ph = rh_ + 4;
  const size_t np = static_cast<size_t>(pw) * ph;
  if (dgx_.size() < np) dgx_.resize(np, 0.0), dgy_.resize(np, 0.0);
  auto padded = [&](int u, int v) { return static_cast<size_t>(v - r_.v0 + 2) * pw + (u - r_.u0 + 2); };
  for (const Span& s : spans_)
    for (int u = s.u0; u <= s.u1; ++u) {
      const size_t k = Local(u, s.v), pk = padded(u, s.v);
      dgx_[pk] = grad_at(k) * gx_[k] / norm_[k];
      dgy_[pk] = grad_at(k) * gy_[k] / norm_[k];
    }
  // Adjoint of correlation with kernel K: dX(p) = Σ_k K(k) dG(p − k) (the sums and their order
  // of a zero-padded whole-image pass), at the pixels within one pixel of a span (elsewhere every
  // dG read is 0 and the sum is +0).
  const PixelRect out = r_.Grown(1, w_, h_);
  for (int v = out.v0; v <= out.v1; ++v) {
    // The runs of row v: the spans of rows v − 1 .. v + 1 grown by one pixel, merged.
    out_spans_.clear();
    for (int j = std::max(0, v - 1 - r_.v0); j <= std::min(rh_ - 1, v + 1 - r_.v0); ++j)
      for (int k = row_spans_[j]; k < row_spans_[j + 1]; ++k)
        out_spans_.push_back(Span{v, std::max(out.u0, spans_[k].u0 - 1), std::min(out.u1, spans_[k].u1 + 1)});
    std::sort(out_spans_.begin(), out_spans_.end(), [](const Span& a, const Span& b) { return a.u0 < b.u0; });
    // Rows v − 1, v, v + 1 of the padded buffers; column u is at index u − r.u0 + 2.
    const size_t row = static_cast<size_t>(v - r_.v0 + 1) * pw;
    const double* xm = dgx_.data() + row + 2;
    const double* x0 = xm + pw;
    const double* xp = x0 + pw;
    const double* ym = dgy_.data() + row + 2;
    const double* yp = ym + 2 * pw;
    double* gi = grad_image->data() + static_cast<size_t>(v) * w_;
    int done = out.u0 - 1;  // the columns up to here are written (runs may overlap)
    for (const Span& s : out_spans_)
      for (int u = std::max(s.u0, done + 1); u <= s.u1; ++u) {
        const int i = u - r_.u0;
        double sum = 0;
        sum += (xp[i - 1] + 2 * x0[i - 1] + xm[i - 1]);
        sum -= (xp[i + 1] + 2 * x0[i + 1] + xm[i + 1]);
        sum += (ym[i + 1] + 2 * ym[i] + ym[i - 1]);
        sum -= (yp[i + 1] + 2 * yp[i] + yp[i - 1]);
        gi[u] += sum;
        done = u;
      }
  }
  for (const Span& s : spans_) {
    const size_t pk = padded(s.u0, s.v);
    std::fill_n(dgx_.begin() + static_cast<ptrdiff_t>(pk), s.u1 - s.u0 + 1, 0.0);
    std::fill_n(dgy_.begin() + static_cast<ptrdiff_t>(pk), s.u1 - s.u0 + 1, 0.0);
  }
}

void EdgeMap::Backward(const std::vector<double>& grad_mag, Image* grad_image) const {
  if (r_.empty()) return;
  PAW4D_CHECK(grad_mag.size() >= size(), "edge map gradient: {} values for {}", grad_mag.size(), size());
  BackwardImpl([&](size_t k) { return grad_mag[k]; }, grad_image);
}

void EdgeMap::BackwardUniform(double grad, Image* grad_image) const {
  BackwardImpl([&](size_t) { return grad; }, grad_image);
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

namespace {
// Calls fn(u, v) for the pixels of e.rect() where E or `obs_edges` may be non-zero, in row-major
// order: the spans when they cover `obs_edges`, otherwise the whole rectangle. The boundary sums
// see the same non-zero terms in the same order either way (the other pixels add exact zeros).
template <class Fn>
void ForEachEdgePixel(const EdgeMap& e, const Image& obs_edges, Fn&& fn) {
  if (e.SpansCover(obs_edges)) {
    for (const EdgeMap::Span& s : e.spans())
      for (int u = s.u0; u <= s.u1; ++u) fn(u, s.v);
    return;
  }
  const PixelRect& r = e.rect();
  for (int v = r.v0; v <= r.v1; ++v)
    for (int u = r.u0; u <= r.u1; ++u) fn(u, v);
}
}  // namespace

double BoundaryRatioLoss(const EdgeMap& e, const Image& obs_edges, double beta, double scale, Image* grad_pred) {
  double sum_pred = 0, sum_obs = 1e-6;
  ForEachEdgePixel(e, obs_edges, [&](int u, int v) {
    sum_pred += e.at(u, v);
    sum_obs += obs_edges[static_cast<size_t>(v) * e.width() + u];
  });
  const double x = sum_pred / sum_obs - 1.0;
  const double loss = SmoothL1(x, beta);
  if (grad_pred) e.BackwardUniform(scale * SmoothL1Derivative(x, beta) / sum_obs, grad_pred);
  return loss;
}

double BoundaryAlignLoss(const EdgeMap& e, const Image& obs_edges, double beta, double scale, Image* grad_pred) {
  double sum_obs = 1e-6, total = 0;
  ForEachEdgePixel(e, obs_edges, [&](int u, int v) {
    const size_t q = static_cast<size_t>(v) * e.width() + u;
    sum_obs += obs_edges[q];
    total += SmoothL1(e.at(u, v) - obs_edges[q], beta);
  });
  if (grad_pred) {
    // dL/dE on the spans (the backward pass reads it there only).
    std::vector<double>& g = e.GradientScratch();
    for (const EdgeMap::Span& s : e.spans())
      for (int u = s.u0; u <= s.u1; ++u)
        g[e.Local(u, s.v)] =
            scale * SmoothL1Derivative(e.at(u, s.v) - obs_edges[static_cast<size_t>(s.v) * e.width() + u], beta) / sum_obs;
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
