#include "eval/image_metrics.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <limits>
#include <tuple>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"

namespace paw4d::eval {

cv::Mat ToBgr8(const cv::Mat& image, const std::string& file) {
  cv::Mat img = image;
  if (img.depth() == CV_16U) img.convertTo(img, CV_8U, 1.0 / 257.0);
  if (img.depth() != CV_8U) throw FormatError(file, "expected an 8- or 16-bit PNG", "re-export as 8-bit RGB(A)");
  if (img.channels() == 3) return img;
  cv::Mat out;
  if (img.channels() == 4) cv::cvtColor(img, out, cv::COLOR_BGRA2BGR);
  else if (img.channels() == 1) cv::cvtColor(img, out, cv::COLOR_GRAY2BGR);
  else throw FormatError(file, fmt::format("{} channels", img.channels()), "expected RGB or RGBA");
  return out;
}


// Implementation notes (docs/performance.md, "## Evaluator"). Everything is float64: SSIM's
// variances are differences of second moments (E[x²] − E[x]²) that cancel to ~1e-4 of the
// moments in flat regions, so float32 moments would miss skimage's float64 values by far more
// than 1e-6. Speed comes from structure instead: 8-bit rows converted on the fly (no full-image
// float planes), four moment maps instead of five, symmetric 11-tap passes (6 multiplies), a
// ring of 11 horizontally filtered rows per moment so that the vertical pass, the SSIM/CS
// formula and the sums are fused per output row, AVX2 clones of the hot loops, and per-thread
// scratch buffers (no allocation per call once warm). No TBB inside: frames are the parallel
// unit, so the per-thread scratch is never shared by two calls at once.

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckPair(const cv::Mat& a, const cv::Mat& b, const char* what) {
  if (a.size() != b.size() || a.type() != b.type())
    throw ValueError("", fmt::format("{}: images differ in size or type ({}x{} vs {}x{})", what, a.cols, a.rows, b.cols,
                                     b.rows),
                     "renders must have the dataset's image size");
  if (a.depth() != CV_8U)
    throw ValueError("", fmt::format("{}: expected 8-bit images, got depth {}", what, a.depth()),
                     "convert to 8-bit (CV_8UC1 / CV_8UC3) first");
}

// Row-major float64 plane.
struct Plane {
  int rows = 0, cols = 0;
  std::vector<double> data;
  void Resize(int r, int c) {
    rows = r;
    cols = c;
    data.resize(static_cast<size_t>(r) * c);  // keeps capacity
  }
  double* row(int r) { return data.data() + static_cast<size_t>(r) * cols; }
  const double* row(int r) const { return data.data() + static_cast<size_t>(r) * cols; }
};

// 11-tap σ = 1.5 Gaussian, normalised (skimage / scipy.ndimage truncate 3.5 → radius 5).
const std::array<double, 11>& Gaussian11() {
  static const std::array<double, 11> g = [] {
    std::array<double, 11> k{};
    double sum = 0;
    for (int i = 0; i < 11; ++i) {
      const double x = i - 5;
      k[i] = std::exp(-(x * x) / (2 * 1.5 * 1.5));
      sum += k[i];
    }
    for (double& v : k) v /= sum;
    return k;
  }();
  return g;
}

// d[c] = Σ_k g[k] s[c + k] for c < n, folded on the kernel's symmetry.
inline __attribute__((always_inline)) void Horizontal11(const double* __restrict s, double* __restrict d, int n,
                                                        const double* g) {
  const double g0 = g[0], g1 = g[1], g2 = g[2], g3 = g[3], g4 = g[4], g5 = g[5];
  for (int c = 0; c < n; ++c)
    d[c] = g5 * s[c + 5] + g0 * (s[c] + s[c + 10]) + g1 * (s[c + 1] + s[c + 9]) + g2 * (s[c + 2] + s[c + 8]) +
           g3 * (s[c + 3] + s[c + 7]) + g4 * (s[c + 4] + s[c + 6]);
}

// d[c] = Σ_k g[k] rows[k][c] for c < n.
inline __attribute__((always_inline)) void Vertical11(const double* const* rows, double* __restrict d, int n,
                                                      const double* g) {
  const double g0 = g[0], g1 = g[1], g2 = g[2], g3 = g[3], g4 = g[4], g5 = g[5];
  const double *__restrict r0 = rows[0], *__restrict r1 = rows[1], *__restrict r2 = rows[2], *__restrict r3 = rows[3];
  const double *__restrict r4 = rows[4], *__restrict r5 = rows[5], *__restrict r6 = rows[6], *__restrict r7 = rows[7];
  const double *__restrict r8 = rows[8], *__restrict r9 = rows[9], *__restrict r10 = rows[10];
  for (int c = 0; c < n; ++c)
    d[c] = g5 * r5[c] + g0 * (r0[c] + r10[c]) + g1 * (r1[c] + r9[c]) + g2 * (r2[c] + r8[c]) + g3 * (r3[c] + r7[c]) +
           g4 * (r4[c] + r6[c]);
}

// Σ v[c] in four interleaved partial sums (fixed order: same bits for any vector width).
inline __attribute__((always_inline)) double Sum4(const double* v, int n) {
  double a0 = 0, a1 = 0, a2 = 0, a3 = 0;
  int c = 0;
  for (; c + 4 <= n; c += 4) a0 += v[c], a1 += v[c + 1], a2 += v[c + 2], a3 += v[c + 3];
  for (; c < n; ++c) a0 += v[c];
  return (a0 + a1) + (a2 + a3);
}

struct SsimScratch {
  std::vector<double> ring;  // 4 moments × 11 rows × wv: horizontally filtered rows
  std::vector<double> row;   // 4 × w: x, y, x² + y², xy of one input row
  std::vector<double> v;     // 4 × wv: vertically filtered moments of one output row
  std::vector<double> out;   // 2 × wv: SSIM and CS of one output row
  std::vector<int> row_lo, row_hi, first, last;  // differing spans per input / output row
  std::vector<char> need;                        // input rows that a computed output row uses
};
SsimScratch& Scratch() {
  thread_local SsimScratch s;
  return s;
}

// piq _ssim_per_channel for one channel of h × w: (ssim, cs) means over the valid region (no
// padding: border pixels only feed their neighbours' windows). `load_row(i, x, y)` returns input
// row i of both images (values in [0, 1]), written to the scratch rows x, y or elsewhere (w
// values each). Four moment maps suffice:
// SSIM needs σx² + σy² only as a sum, = E[x² + y²] − μx² − μy².
template <class LoadRow, class DiffRange>
inline __attribute__((always_inline)) std::pair<double, double> SsimCsImpl(int h, int w, const LoadRow& load_row,
                                                                           const DiffRange& diff_range) {
  const double* g = Gaussian11().data();
  constexpr double c1 = 0.01 * 0.01, c2 = 0.03 * 0.03;
  const int wv = w - 10, hv = h - 10;
  SsimScratch& s = Scratch();
  s.ring.resize(static_cast<size_t>(44) * wv);
  s.row.resize(static_cast<size_t>(4) * w);
  s.v.resize(static_cast<size_t>(4) * wv);
  s.out.resize(static_cast<size_t>(2) * wv);
  // Windows in which the two images are identical (the composite's background is the GT frame)
  // have SSIM = CS = 1 exactly (μx = μy, σx² = σy² = σxy); the full formula would return 1 up to
  // its cancellation error (~1e-13). Only output pixels whose window holds a differing input
  // pixel are computed: per output row the column span [first[o], last[o]] (empty: first > last),
  // and only the input rows that such rows need are filtered.
  s.first.resize(hv);
  s.last.resize(hv);
  s.need.assign(h, 0);
  int col_first = wv, col_last = -1;
  {
    s.row_lo.resize(h);
    s.row_hi.resize(h);
    for (int i = 0; i < h; ++i) std::tie(s.row_lo[i], s.row_hi[i]) = diff_range(i);  // lo > hi: identical
    for (int o = 0; o < hv; ++o) {
      int lo = w, hi = -1;
      for (int k = 0; k < 11; ++k) lo = std::min(lo, s.row_lo[o + k]), hi = std::max(hi, s.row_hi[o + k]);
      s.first[o] = std::max(0, lo - 10);  // window c .. c + 10 meets [lo, hi]
      s.last[o] = std::min(wv - 1, hi);
      if (s.first[o] <= s.last[o]) {
        for (int k = 0; k < 11; ++k) s.need[o + k] = 1;
        col_first = std::min(col_first, s.first[o]);
        col_last = std::max(col_last, s.last[o]);
      }
    }
  }
  // Horizontal results are needed in columns [col_first, col_last] only (inputs up to +10).
  const int hn = col_last - col_first + 1;
  auto ring = [&](int m, int slot) { return s.ring.data() + (static_cast<size_t>(m) * 11 + slot) * wv; };
  double* const x_row = s.row.data();
  double* const y_row = x_row + w;
  double* __restrict sq = y_row + w;
  double* __restrict xy = sq + w;
  double sum_ssim = 0, sum_cs = 0;
  for (int i = 0; i < h; ++i) {
    const int slot = i % 11;
    if (s.need[i]) {
      const auto [px, py] = load_row(i, x_row, y_row);
      for (int c = col_first; c < col_last + 11; ++c) {
        sq[c] = px[c] * px[c] + py[c] * py[c];
        xy[c] = px[c] * py[c];
      }
      Horizontal11(px + col_first, ring(0, slot) + col_first, hn, g);
      Horizontal11(py + col_first, ring(1, slot) + col_first, hn, g);
      Horizontal11(sq + col_first, ring(2, slot) + col_first, hn, g);
      Horizontal11(xy + col_first, ring(3, slot) + col_first, hn, g);
    }
    if (i < 10) continue;
    const int first = i - 10;  // output row `first` uses input rows first .. i
    const int c0 = s.first[first], n = s.last[first] - c0 + 1;
    const int ones = wv - std::max(0, n);  // identical windows: SSIM = CS = 1
    sum_ssim += ones;
    sum_cs += ones;
    if (n <= 0) continue;
    for (int m = 0; m < 4; ++m) {
      const double* rows[11];
      for (int k = 0; k < 11; ++k) rows[k] = ring(m, (first + k) % 11) + c0;
      Vertical11(rows, s.v.data() + static_cast<size_t>(m) * wv, n, g);
    }
    const double *__restrict mx = s.v.data(), *__restrict my = mx + wv, *__restrict esq = my + wv;
    const double* __restrict exy = esq + wv;
    double *__restrict ssim = s.out.data(), *__restrict cs = ssim + wv;
    for (int c = 0; c < n; ++c) {
      const double mxx = mx[c] * mx[c], myy = my[c] * my[c], mxy = mx[c] * my[c];
      const double v = (2 * (exy[c] - mxy) + c2) / ((esq[c] - mxx - myy) + c2);
      cs[c] = v;
      ssim[c] = (2 * mxy + c1) / (mxx + myy + c1) * v;
    }
    sum_ssim += Sum4(ssim, n);
    sum_cs += Sum4(cs, n);
  }
  const double n = static_cast<double>(hv) * wv;
  return {sum_ssim / n, sum_cs / n};
}

// First and last index where a[0..n) and b[0..n) differ (first > last when identical).
template <class T>
inline __attribute__((always_inline)) std::pair<int, int> DiffSpan(const T* a, const T* b, int n) {
  if constexpr (std::is_integral_v<T>) {
    if (std::memcmp(a, b, sizeof(T) * n) == 0) return {n, -1};
  }
  int lo = 0, hi = n - 1;
  while (lo < n && a[lo] == b[lo]) ++lo;
  if (lo == n) return {n, -1};
  while (a[hi] == b[hi]) --hi;
  return {lo, hi};
}

// Compiled twice where the compiler supports it (AVX2 and baseline, chosen at load time): both
// perform the same IEEE operations in the same order (no FMA contraction), so the numbers do
// not depend on the machine.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && defined(__linux__)
#define PAW4D_SIMD_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define PAW4D_SIMD_CLONES
#endif

constexpr double kInv255 = 1.0 / 255.0;

// Channel k of two 8-bit images (level 0 of SSIM / MS-SSIM).
PAW4D_SIMD_CLONES std::pair<double, double> SsimCs8(const cv::Mat& pred, const cv::Mat& gt, int k) {
  const int nc = pred.channels();
  return SsimCsImpl(pred.rows, pred.cols, [&](int i, double* x, double* y) {
    const uint8_t* a = pred.ptr<uint8_t>(i) + k;
    const uint8_t* b = gt.ptr<uint8_t>(i) + k;
    if (nc == 1) {
      for (int c = 0; c < pred.cols; ++c) x[c] = a[c] * kInv255;
      for (int c = 0; c < pred.cols; ++c) y[c] = b[c] * kInv255;
    } else {
      for (int c = 0; c < pred.cols; ++c) {
        x[c] = a[static_cast<size_t>(c) * nc] * kInv255;
        y[c] = b[static_cast<size_t>(c) * nc] * kInv255;
      }
    }
    return std::pair<const double*, const double*>(x, y);
  }, [&](int i) {
    const uint8_t* a = pred.ptr<uint8_t>(i);
    const uint8_t* b = gt.ptr<uint8_t>(i);
    if (nc == 1) return DiffSpan(a + k, b + k, pred.cols);
    int lo = pred.cols, hi = -1;
    for (int c = 0; c < pred.cols; ++c)
      if (a[static_cast<size_t>(c) * nc + k] != b[static_cast<size_t>(c) * nc + k]) lo = std::min(lo, c), hi = c;
    return std::pair<int, int>(lo, hi);
  });
}

// Two float64 planes (pooled MS-SSIM levels).
PAW4D_SIMD_CLONES std::pair<double, double> SsimCsPlanes(const Plane& xp, const Plane& yp) {
  return SsimCsImpl(
      xp.rows, xp.cols,
      [&](int i, double*, double*) { return std::pair<const double*, const double*>(xp.row(i), yp.row(i)); },
      [&](int i) { return DiffSpan(xp.row(i), yp.row(i), xp.cols); });
}

// piq's MS-SSIM downsampling: p = max(rows mod 2, cols mod 2) rows on top and p columns on the
// left replicated (F.pad mode "replicate"), then 2×2 average pooling with stride 2 that drops an
// odd last row / column: out = ¼ (a + b + c + d), (rows + p) / 2 × (cols + p) / 2 values.
// `row_values(r, buffer)` writes input row r (cols values).
template <class RowValues>
inline __attribute__((always_inline)) void AvgPool2Impl(int rows, int cols, const RowValues& row_values, Plane* out) {
  const int pad = std::max(rows % 2, cols % 2);
  const int h = (rows + pad) / 2, w = (cols + pad) / 2;
  out->Resize(h, w);
  thread_local std::vector<double> buffer;
  buffer.assign(static_cast<size_t>(2) * (cols + 1), 0.0);  // two rows with a replicated column -1
  double* a = buffer.data() + 1;
  double* b = a + cols + 1;
  for (int r = 0; r < h; ++r) {
    const int r0 = 2 * r - pad;  // ≥ −1; r0 + 1 ≤ rows − 1 since 2h ≤ rows + pad
    row_values(std::max(r0, 0), a);
    row_values(r0 + 1, b);
    a[-1] = a[0];
    b[-1] = b[0];
    double* dst = out->row(r);
    const double* pa = a - pad;  // pa[2c] is input column 2c − pad (column −1 replicates column 0)
    const double* pb = b - pad;
    for (int c = 0; c < w; ++c) dst[c] = 0.25 * (pa[2 * c] + pa[2 * c + 1] + pb[2 * c] + pb[2 * c + 1]);
  }
}
void AvgPool2(const Plane& x, Plane* out) {
  AvgPool2Impl(x.rows, x.cols, [&](int r, double* d) { std::copy(x.row(r), x.row(r) + x.cols, d); }, out);
}
PAW4D_SIMD_CLONES void AvgPool2(const cv::Mat& image, int k, Plane* out) {
  const int nc = image.channels();
  AvgPool2Impl(image.rows, image.cols,
               [&](int r, double* d) {
                 const uint8_t* src = image.ptr<uint8_t>(r) + k;
                 if (nc == 1) {
                   for (int c = 0; c < image.cols; ++c) d[c] = src[c] * kInv255;
                 } else {
                   for (int c = 0; c < image.cols; ++c) d[c] = src[static_cast<size_t>(c) * nc] * kInv255;
                 }
               },
               out);
}

// SSIM (and MS-SSIM when `ms_ssim_out`) of two 8-bit images; see image_metrics.h.
// Contiguous 8-bit channel planes of both images (reused per-thread buffers), so that the
// per-row conversions vectorise.
struct SplitChannels {
  std::vector<cv::Mat> pred, gt;
};
SplitChannels& Split(const cv::Mat& pred, const cv::Mat& gt) {
  thread_local SplitChannels s;
  cv::split(pred, s.pred);
  cv::split(gt, s.gt);
  return s;
}

void SsimImpl(const cv::Mat& pred, const SplitChannels& ch, double* ssim_out,
              double* ms_ssim_out) {
  *ssim_out = kNaN;
  if (ms_ssim_out) *ms_ssim_out = kNaN;
  if (pred.rows < 11 || pred.cols < 11) return;
  static constexpr std::array<double, 5> kWeights = {0.0448, 0.2856, 0.3001, 0.2363, 0.1333};
  const bool multi = ms_ssim_out && pred.rows > 160 && pred.cols > 160;
  thread_local Plane xa, ya, xb, yb;
  double total_ms = 0, total_ssim = 0;
  const int nc = pred.channels();
  const std::vector<cv::Mat>& pred_ch = ch.pred;
  const std::vector<cv::Mat>& gt_ch = ch.gt;
  for (int k = 0; k < nc; ++k) {
    double value = 1;
    const Plane *xc = nullptr, *yc = nullptr;
    for (int level = 0; level < (multi ? 5 : 1); ++level) {
      double ssim, cs;
      if (level == 0) {
        std::tie(ssim, cs) = SsimCs8(pred_ch[k], gt_ch[k], 0);
      } else {
        Plane* nx = (level % 2) ? &xa : &xb;
        Plane* ny = (level % 2) ? &ya : &yb;
        if (level == 1) {
          AvgPool2(pred_ch[k], 0, nx);
          AvgPool2(gt_ch[k], 0, ny);
        } else {
          AvgPool2(*xc, nx);
          AvgPool2(*yc, ny);
        }
        xc = nx;
        yc = ny;
        std::tie(ssim, cs) = SsimCsPlanes(*xc, *yc);
      }
      if (level == 0) total_ssim += ssim;
      const double v = std::max(0.0, level < 4 ? cs : ssim);
      value *= std::pow(v, kWeights[level]);
    }
    total_ms += value;
  }
  *ssim_out = total_ssim / nc;
  if (multi) *ms_ssim_out = total_ms / nc;
}

// GMSD of two 8-bit images; see image_metrics.h.
PAW4D_SIMD_CLONES double GmsdImpl(const SplitChannels& ch) {
  thread_local Plane pooled_p, pooled_g, gms;
  thread_local std::vector<double> lum;
  // Luminance (from the [0, 1] channels), bottom/right zero padding to even sides, 2×2 average
  // pooling, written into a plane with a one-pixel zero border (the Prewitt zero padding).
  auto prepare = [&](const std::vector<cv::Mat>& planes, Plane* pooled) {
    const int h = planes[0].rows, w = planes[0].cols, nc = static_cast<int>(planes.size());
    const int pad = std::max(h % 2, w % 2);
    const int ph = (h + pad) / 2, pw = (w + pad) / 2;
    pooled->Resize(ph + 2, pw + 2);
    std::fill(pooled->data.begin(), pooled->data.end(), 0.0);
    lum.assign(static_cast<size_t>(2) * (w + pad), 0.0);
    for (int r = 0; r < ph; ++r) {
      for (int k = 0; k < 2; ++k) {
        double* d = lum.data() + static_cast<size_t>(k) * (w + pad);
        const int y = 2 * r + k;
        if (y >= h) {
          std::fill(d, d + w, 0.0);
          continue;
        }
        if (nc == 1) {
          const uint8_t* src = planes[0].ptr<uint8_t>(y);
          for (int c = 0; c < w; ++c) d[c] = src[c] * kInv255;
        } else {  // BGR order: Y = 0.299 R + 0.587 G + 0.114 B
          const uint8_t *b = planes[0].ptr<uint8_t>(y), *g = planes[1].ptr<uint8_t>(y), *rr = planes[2].ptr<uint8_t>(y);
          for (int c = 0; c < w; ++c) d[c] = 0.299 * (rr[c] * kInv255) + 0.587 * (g[c] * kInv255) + 0.114 * (b[c] * kInv255);
        }
      }
      const double* a = lum.data();
      const double* b = a + (w + pad);
      double* d = pooled->row(r + 1) + 1;
      for (int c = 0; c < pw; ++c) d[c] = 0.25 * (a[2 * c] + a[2 * c + 1] + b[2 * c] + b[2 * c + 1]);
    }
  };
  prepare(ch.pred, &pooled_p);
  prepare(ch.gt, &pooled_g);
  // Prewitt / 3 cross-correlation (torch conv2d), gradient magnitudes of both images, GMS.
  const int h = pooled_p.rows - 2, w = pooled_p.cols - 2;
  gms.Resize(h, w);
  constexpr double k3 = 1.0 / 3.0, t = 170.0 / (255.0 * 255.0);
  auto magnitude = [](const double* up, const double* mid, const double* down, int c) {
    const double gx = k3 * ((up[c + 1] - up[c - 1]) + (mid[c + 1] - mid[c - 1]) + (down[c + 1] - down[c - 1]));
    const double gy = k3 * ((down[c - 1] - up[c - 1]) + (down[c] - up[c]) + (down[c + 1] - up[c + 1]));
    return std::sqrt(gx * gx + gy * gy);
  };
  // Where the two pooled luminances agree over a pixel's 3×3 neighbourhood the magnitudes are
  // bit-identical and GMS is exactly 1 ((2a·a + t) and (a·a + a·a + t) round alike), so only the
  // columns near differing pixels are evaluated: same bits as evaluating everything.
  thread_local std::vector<int> lo_of, hi_of;
  lo_of.resize(h + 2);
  hi_of.resize(h + 2);
  for (int r = 0; r < h + 2; ++r) std::tie(lo_of[r], hi_of[r]) = DiffSpan(pooled_p.row(r), pooled_g.row(r), w + 2);
  for (int r = 0; r < h; ++r) {
    const double *pu = pooled_p.row(r) + 1, *pm = pooled_p.row(r + 1) + 1, *pd = pooled_p.row(r + 2) + 1;
    const double *gu = pooled_g.row(r) + 1, *gm = pooled_g.row(r + 1) + 1, *gd = pooled_g.row(r + 2) + 1;
    double* d = gms.row(r);
    const int lo = std::min({lo_of[r], lo_of[r + 1], lo_of[r + 2]}), hi = std::max({hi_of[r], hi_of[r + 1], hi_of[r + 2]});
    const int c0 = std::max(0, lo - 2), c1 = std::min(w - 1, hi);  // output c reads padded c .. c + 2
    std::fill(d, d + w, 1.0);
    for (int c = c0; c <= c1; ++c) {
      const double a = magnitude(pu, pm, pd, c), b = magnitude(gu, gm, gd, c);
      d[c] = (2 * a * b + t) / (a * a + b * b + t);
    }
  }
  // Population standard deviation, two passes.
  const size_t n = gms.data.size();
  const double mean = Sum4(gms.data.data(), static_cast<int>(n)) / static_cast<double>(n);
  double a0 = 0, a1 = 0;
  size_t i = 0;
  for (; i + 2 <= n; i += 2) {
    const double d0 = gms.data[i] - mean, d1 = gms.data[i + 1] - mean;
    a0 += d0 * d0;
    a1 += d1 * d1;
  }
  for (; i < n; ++i) a0 += (gms.data[i] - mean) * (gms.data[i] - mean);
  return std::sqrt((a0 + a1) / static_cast<double>(n));
}

}  // namespace

double MaskIoU(const cv::Mat& pred_mask, const cv::Mat& gt_mask) {
  CheckPair(pred_mask, gt_mask, "IoU");
  int64_t inter = 0, uni = 0;
  for (int r = 0; r < pred_mask.rows; ++r) {
    const uint8_t* p = pred_mask.ptr<uint8_t>(r);
    const uint8_t* g = gt_mask.ptr<uint8_t>(r);
    int row_inter = 0, row_union = 0;
    for (int c = 0; c < pred_mask.cols; ++c) {
      const int a = p[c] > 0, b = g[c] > 0;
      row_inter += a & b;
      row_union += a | b;
    }
    inter += row_inter;
    uni += row_union;
  }
  return uni > 0 ? static_cast<double>(inter) / static_cast<double>(uni) : 1.0;
}

double Psnr(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& region) {
  CheckPair(pred, gt, "PSNR");
  if (!region.empty() && (region.size() != pred.size() || region.type() != CV_8UC1))
    throw ValueError("", fmt::format("PSNR: region is {}x{} type {}, the images {}x{}", region.cols, region.rows,
                                     region.type(), pred.cols, pred.rows),
                     "pass an 8-bit single-channel mask of the image size");
  const int channels = pred.channels();
  // Integer sums of squared 8-bit differences: exact (as the float64 sum was).
  int64_t sse = 0, count = 0;
  for (int r = 0; r < pred.rows; ++r) {
    const uint8_t* p = pred.ptr<uint8_t>(r);
    const uint8_t* g = gt.ptr<uint8_t>(r);
    int64_t row_sse = 0;
    if (region.empty()) {
      const int n = pred.cols * channels;
      for (int i = 0; i < n; ++i) {
        const int d = static_cast<int>(p[i]) - g[i];
        row_sse += d * d;
      }
      count += n;
    } else {
      const uint8_t* m = region.ptr<uint8_t>(r);
      for (int c = 0; c < pred.cols; ++c) {
        if (!m[c]) continue;
        for (int k = 0; k < channels; ++k) {
          const int d = static_cast<int>(p[c * channels + k]) - g[c * channels + k];
          row_sse += d * d;
        }
        count += channels;
      }
    }
    sse += row_sse;
  }
  if (count == 0) return kNaN;
  const double mse = static_cast<double>(sse) / static_cast<double>(count);
  if (mse == 0) return kPsnrCap;
  return std::min(kPsnrCap, 10.0 * std::log10(255.0 * 255.0 / mse));
}

double Ssim(const cv::Mat& pred, const cv::Mat& gt) {
  CheckPair(pred, gt, "SSIM");
  double ssim;
  SsimImpl(pred, Split(pred, gt), &ssim, nullptr);
  return ssim;
}

void SsimAndMsSsim(const cv::Mat& pred, const cv::Mat& gt, double* ssim_out, double* ms_ssim_out) {
  CheckPair(pred, gt, "SSIM");
  SsimImpl(pred, Split(pred, gt), ssim_out, ms_ssim_out);
}

double MsSsim(const cv::Mat& pred, const cv::Mat& gt) {
  double ssim, ms_ssim;
  SsimAndMsSsim(pred, gt, &ssim, &ms_ssim);
  return ms_ssim;
}

double Gmsd(const cv::Mat& pred, const cv::Mat& gt) {
  CheckPair(pred, gt, "GMSD");
  return GmsdImpl(Split(pred, gt));
}

ImageMetrics ComputeImageMetrics(const cv::Mat& pred, const cv::Mat& gt, const cv::Mat& region) {
  CheckPair(pred, gt, "image metrics");
  ImageMetrics m;
  if (region.size() != pred.size() || region.type() != CV_8UC1) {
    m.psnr = Psnr(pred, gt);
    m.psnr_masked = Psnr(pred, gt, region);  // empty region = every pixel; otherwise throws
  } else {
    // Both PSNRs in one pass: exact integer sums, as Psnr.
    const int nc = pred.channels();
    int64_t sse = 0, sse_region = 0, count_region = 0;
    for (int r = 0; r < pred.rows; ++r) {
      const uint8_t* p = pred.ptr<uint8_t>(r);
      const uint8_t* g = gt.ptr<uint8_t>(r);
      const uint8_t* mask = region.ptr<uint8_t>(r);
      int64_t row_all = 0, row_region = 0;
      int row_count = 0;
      const int n = pred.cols * nc;
      for (int i = 0; i < n; ++i) {  // vectorises: every byte
        const int d = static_cast<int>(p[i]) - g[i];
        row_all += d * d;
      }
      for (int c = 0; c < pred.cols; ++c) {  // the region is usually a small part of the frame
        if (!mask[c]) continue;
        for (int k = 0; k < nc; ++k) {
          const int d = static_cast<int>(p[c * nc + k]) - g[c * nc + k];
          row_region += d * d;
        }
        ++row_count;
      }
      sse += row_all;
      sse_region += row_region;
      count_region += static_cast<int64_t>(row_count) * nc;
    }
    auto psnr = [](int64_t e, int64_t n) {
      if (n == 0) return kNaN;
      const double mse = static_cast<double>(e) / static_cast<double>(n);
      return mse == 0 ? kPsnrCap : std::min(kPsnrCap, 10.0 * std::log10(255.0 * 255.0 / mse));
    };
    m.psnr = psnr(sse, static_cast<int64_t>(pred.rows) * pred.cols * nc);
    m.psnr_masked = psnr(sse_region, count_region);
  }
  const SplitChannels& ch = Split(pred, gt);
  SsimImpl(pred, ch, &m.ssim, &m.ms_ssim);
  m.gmsd = GmsdImpl(ch);
  return m;
}

}  // namespace paw4d::eval
