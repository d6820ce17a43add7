#pragma once
// The straightforward float64 image metrics (eval/image_metrics.cc before its optimisation,
// commit c53c8b8): the reference that the fast kernels must reproduce to ~1e-12 relative.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace paw4d::eval::reference {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckPair(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.size() != b.size() || a.type() != b.type())
    throw ValueError("", std::string(what) + ": images differ", "");
}

// Channels as CV_64F in [0, 1].
std::vector<cv::Mat> Channels01(const cv::Mat& image) {
  cv::Mat f;
  image.convertTo(f, CV_64F, 1.0 / 255.0);
  std::vector<cv::Mat> channels;
  cv::split(f, channels);
  return channels;
}

cv::Mat GaussianKernel1d() {
  cv::Mat k(11, 1, CV_64F);
  double sum = 0;
  for (int i = 0; i < 11; ++i) {
    const double x = i - 5;
    k.at<double>(i) = std::exp(-(x * x) / (2 * 1.5 * 1.5));
    sum += k.at<double>(i);
  }
  return k / sum;
}

// piq _ssim_per_channel for one channel: (ssim, cs) means over the valid region. The five
// Gaussian-filtered maps (x, y, x², y², xy) are computed in one separable valid-region pass in
// double precision (no padding: border pixels only feed their neighbours' windows).
std::pair<double, double> SsimCs(const cv::Mat& x, const cv::Mat& y) {
  static const cv::Mat kernel = GaussianKernel1d();
  const double* g = kernel.ptr<double>();
  constexpr double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  const int h = x.rows, w = x.cols, wv = w - 10, hv = h - 10;
  std::vector<double> horiz(static_cast<size_t>(5) * h * wv), q(static_cast<size_t>(5) * w);
  for (int r = 0; r < h; ++r) {
    const double* px = x.ptr<double>(r);
    const double* py = y.ptr<double>(r);
    for (int c = 0; c < w; ++c) {
      q[c] = px[c];
      q[w + c] = py[c];
      q[2 * w + c] = px[c] * px[c];
      q[3 * w + c] = py[c] * py[c];
      q[4 * w + c] = px[c] * py[c];
    }
    for (int m = 0; m < 5; ++m) {
      const double* src = &q[static_cast<size_t>(m) * w];
      double* dst = &horiz[(static_cast<size_t>(m) * h + r) * wv];
      for (int c = 0; c < wv; ++c) {
        double acc = 0;
        for (int k = 0; k < 11; ++k) acc += g[k] * src[c + k];
        dst[c] = acc;
      }
    }
  }
  double sum_ssim = 0, sum_cs = 0;
  std::vector<double> f(static_cast<size_t>(5) * wv);
  for (int r = 0; r < hv; ++r) {
    std::fill(f.begin(), f.end(), 0.0);
    for (int m = 0; m < 5; ++m)
      for (int k = 0; k < 11; ++k) {
        const double* src = &horiz[(static_cast<size_t>(m) * h + r + k) * wv];
        double* dst = &f[static_cast<size_t>(m) * wv];
        const double gk = g[k];
        for (int c = 0; c < wv; ++c) dst[c] += gk * src[c];
      }
    double row_ssim = 0, row_cs = 0;
    for (int c = 0; c < wv; ++c) {
      const double mx = f[c], my = f[wv + c];
      const double sxx = f[2 * wv + c] - mx * mx, syy = f[3 * wv + c] - my * my, sxy = f[4 * wv + c] - mx * my;
      const double cs = (2 * sxy + c2) / (sxx + syy + c2);
      row_cs += cs;
      row_ssim += (2 * mx * my + c1) / (mx * mx + my * my + c1) * cs;
    }
    sum_ssim += row_ssim;
    sum_cs += row_cs;
  }
  const double n = static_cast<double>(hv) * wv;
  return {sum_ssim / n, sum_cs / n};
}

// 2×2 average pooling with stride 2 after replicating `pad` rows on top and `pad` columns on the
// left (an odd last row / column is dropped), as piq's MS-SSIM.
cv::Mat AvgPool2(const cv::Mat& x, int pad) {
  const int h = (x.rows + pad) / 2, w = (x.cols + pad) / 2;
  cv::Mat out(h, w, CV_64F);
  auto at = [&](int r, int c) { return x.at<double>(std::max(r, 0), std::max(c, 0)); };
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) {
      const int r0 = 2 * r - pad, c0 = 2 * c - pad;
      out.at<double>(r, c) = 0.25 * (at(r0, c0) + at(r0, c0 + 1) + at(r0 + 1, c0) + at(r0 + 1, c0 + 1));
    }
  return out;
}

}  // namespace

inline double MaskIoU(const cv::Mat& pred_mask, const cv::Mat& gt_mask) {
  CheckPair(pred_mask, gt_mask, "IoU");
  int64_t inter = 0, uni = 0;
  for (int r = 0; r < pred_mask.rows; ++r) {
    const uint8_t* p = pred_mask.ptr<uint8_t>(r);
    const uint8_t* g = gt_mask.ptr<uint8_t>(r);
    for (int c = 0; c < pred_mask.cols; ++c) {
      const bool a = p[c] > 0, b = g[c] > 0;
      inter += a && b;
      uni += a || b;
    }
  }
  return uni > 0 ? static_cast<double>(inter) / static_cast<double>(uni) : 1.0;
}

inline double Psnr(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& region = cv::Mat()) {
  CheckPair(pred, gt, "PSNR");
  const int channels = pred.channels();
  double sse = 0;
  int64_t count = 0;
  for (int r = 0; r < pred.rows; ++r) {
    const uint8_t* p = pred.ptr<uint8_t>(r);
    const uint8_t* g = gt.ptr<uint8_t>(r);
    const uint8_t* m = region.empty() ? nullptr : region.ptr<uint8_t>(r);
    for (int c = 0; c < pred.cols; ++c) {
      if (m && !m[c]) continue;
      for (int k = 0; k < channels; ++k) {
        const double d = static_cast<double>(p[c * channels + k]) - g[c * channels + k];
        sse += d * d;
      }
      count += channels;
    }
  }
  if (count == 0) return kNaN;
  const double mse = sse / static_cast<double>(count);
  if (mse == 0) return kPsnrCap;
  return std::min(kPsnrCap, 10.0 * std::log10(255.0 * 255.0 / mse));
}

inline double Ssim(const cv::Mat& pred, const cv::Mat& gt) {
  CheckPair(pred, gt, "SSIM");
  if (pred.rows < 11 || pred.cols < 11) return kNaN;
  const auto x = Channels01(pred), y = Channels01(gt);
  double sum = 0;
  for (size_t c = 0; c < x.size(); ++c) sum += SsimCs(x[c], y[c]).first;
  return sum / static_cast<double>(x.size());
}

inline void SsimAndMsSsim(const cv::Mat& pred, const cv::Mat& gt, double* ssim_out, double* ms_ssim_out) {
  CheckPair(pred, gt, "SSIM");
  *ssim_out = *ms_ssim_out = kNaN;
  if (pred.rows < 11 || pred.cols < 11) return;
  static constexpr std::array<double, 5> kWeights = {0.0448, 0.2856, 0.3001, 0.2363, 0.1333};
  const bool multi = pred.rows > 160 && pred.cols > 160;
  auto x = Channels01(pred), y = Channels01(gt);
  double total_ms = 0, total_ssim = 0;
  for (size_t c = 0; c < x.size(); ++c) {
    cv::Mat xc = x[c], yc = y[c];
    double value = 1;
    for (int level = 0; level < (multi ? 5 : 1); ++level) {
      if (level > 0) {
        const int pad = std::max(xc.rows % 2, xc.cols % 2);
        xc = AvgPool2(xc, pad);
        yc = AvgPool2(yc, pad);
      }
      const auto [ssim, cs] = SsimCs(xc, yc);
      if (level == 0) total_ssim += ssim;
      const double v = std::max(0.0, level < 4 ? cs : ssim);
      value *= std::pow(v, kWeights[level]);
    }
    total_ms += value;
  }
  *ssim_out = total_ssim / static_cast<double>(x.size());
  if (multi) *ms_ssim_out = total_ms / static_cast<double>(x.size());
}

inline double MsSsim(const cv::Mat& pred, const cv::Mat& gt) {
  double ssim, ms_ssim;
  SsimAndMsSsim(pred, gt, &ssim, &ms_ssim);
  return ms_ssim;
}

inline double Gmsd(const cv::Mat& pred, const cv::Mat& gt) {
  CheckPair(pred, gt, "GMSD");
  auto luminance = [](const cv::Mat& image) {
    const auto ch = Channels01(image);
    if (ch.size() == 1) return ch[0].clone();
    return cv::Mat(0.299 * ch[2] + 0.587 * ch[1] + 0.114 * ch[0]);  // BGR order
  };
  auto prepare = [&](const cv::Mat& image) {
    cv::Mat yl = luminance(image);
    const int pad = std::max(yl.rows % 2, yl.cols % 2);
    cv::Mat padded;
    cv::copyMakeBorder(yl, padded, 0, pad, 0, pad, cv::BORDER_CONSTANT, 0);
    return AvgPool2(padded, 0);
  };
  auto gradient = [](const cv::Mat& x) {
    // Cross-correlation with Prewitt/3, zero padding 1 (as torch conv2d).
    cv::Mat kx = (cv::Mat_<double>(3, 3) << -1, 0, 1, -1, 0, 1, -1, 0, 1) / 3.0;
    cv::Mat ky = kx.t();
    cv::Mat gx, gy, mag;
    cv::filter2D(x, gx, CV_64F, kx, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
    cv::filter2D(x, gy, CV_64F, ky, cv::Point(-1, -1), 0, cv::BORDER_CONSTANT);
    cv::sqrt(gx.mul(gx) + gy.mul(gy), mag);
    return mag;
  };
  const cv::Mat gp = gradient(prepare(pred)), gg = gradient(prepare(gt));
  constexpr double t = 170.0 / (255.0 * 255.0);
  const cv::Mat gms = (2 * gp.mul(gg) + t) / (gp.mul(gp) + gg.mul(gg) + t);
  cv::Scalar mean, stddev;
  cv::meanStdDev(gms, mean, stddev);
  return stddev[0];
}

}  // namespace paw4d::eval::reference
