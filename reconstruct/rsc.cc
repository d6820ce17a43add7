// Robust semantic correspondences (see rsc.h).
#include "reconstruct/rsc.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/option_checks.h"
#include "core/raster.h"

namespace paw4d::recon {

DescriptorImage ComputeDenseDescriptor(const cv::Mat& bgr, const cv::Mat& mask) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    throw ValueError("RSC descriptor", fmt::format("expected a non-empty 8-bit 3-channel image (got type {})", bgr.type()),
                     "read RGB frames with ReadImage");
  if (!mask.empty() && (mask.type() != CV_8U || mask.size() != bgr.size()))
    throw ValueError("RSC descriptor", "the mask must be 8-bit and the size of the image", "pass the frame's foreground mask");
  cv::Mat stats_mask;
  if (!mask.empty() && cv::countNonZero(mask > 127) > 0) stats_mask = mask > 127;
  cv::Mat lab, grey;
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3, 1.0 / 255);
  cv::cvtColor(f, lab, cv::COLOR_BGR2Lab);
  cv::cvtColor(f, grey, cv::COLOR_BGR2GRAY);
  std::vector<cv::Mat> chans;
  for (double sigma : {1.0, 2.0, 4.0}) {
    cv::Mat lb, gb, gx, gy;
    cv::GaussianBlur(lab, lb, cv::Size(), sigma);
    std::vector<cv::Mat> lc;
    cv::split(lb, lc);
    for (auto& c : lc) chans.push_back(c);
    cv::GaussianBlur(grey, gb, cv::Size(), sigma);
    cv::Sobel(gb, gx, CV_32F, 1, 0);
    cv::Sobel(gb, gy, CV_32F, 0, 1);
    // Magnitude-weighted 4-bin histogram of the unsigned orientation in [0, π), one bin per pixel.
    std::vector<cv::Mat> bins(4);
    for (auto& h : bins) h = cv::Mat::zeros(grey.size(), CV_32F);
    for (int y = 0; y < grey.rows; ++y) {
      const float* px = gx.ptr<float>(y);
      const float* py = gy.ptr<float>(y);
      for (int x = 0; x < grey.cols; ++x) {
        double a = std::atan2(py[x], px[x]);
        if (a < 0) a += std::numbers::pi;
        const int bin = static_cast<int>(a / std::numbers::pi * 4) % 4;
        bins[bin].ptr<float>(y)[x] = std::sqrt(px[x] * px[x] + py[x] * py[x]);
      }
    }
    for (auto& h : bins) {
      cv::GaussianBlur(h, h, cv::Size(), sigma);
      chans.push_back(h);
    }
  }
  DescriptorImage d;
  d.width = bgr.cols, d.height = bgr.rows, d.channels = static_cast<int>(chans.size());
  d.data.assign(static_cast<size_t>(d.width) * d.height * d.channels, 0.f);
  for (int c = 0; c < d.channels; ++c) {
    cv::Scalar mean, std;
    cv::meanStdDev(chans[c], mean, std, stats_mask);
    const double s = std[0] > 1e-8 ? std[0] : 1.0;
    for (int y = 0; y < d.height; ++y)
      for (int x = 0; x < d.width; ++x)
        d.data[(static_cast<size_t>(y) * d.width + x) * d.channels + c] = static_cast<float>((chans[c].at<float>(y, x) - mean[0]) / s);
  }
  for (size_t p = 0; p < static_cast<size_t>(d.width) * d.height; ++p) {
    float* v = d.data.data() + p * d.channels;
    double n = 0;
    for (int c = 0; c < d.channels; ++c) n += v[c] * v[c];
    n = std::sqrt(n);
    if (n > 1e-12)
      for (int c = 0; c < d.channels; ++c) v[c] = static_cast<float>(v[c] / n);
  }
  return d;
}

MatXd SampleDescriptor(const DescriptorImage& desc, const MatXd& uv) {
  MatXd out = MatXd::Zero(uv.rows(), desc.channels);
  for (int i = 0; i < uv.rows(); ++i) {
    if (!std::isfinite(uv(i, 0)) || !std::isfinite(uv(i, 1))) continue;
    const long x = std::lround(uv(i, 0)), y = std::lround(uv(i, 1));
    if (x < 0 || y < 0 || x >= desc.width || y >= desc.height) continue;
    const float* v = desc.At(static_cast<int>(x), static_cast<int>(y));
    for (int c = 0; c < desc.channels; ++c) out(i, c) = v[c];
  }
  return out;
}

MatchablePixels MakeMatchablePixels(const DescriptorImage& desc, const cv::Mat& mask) {
  if (mask.empty() || mask.type() != CV_8U || mask.cols != desc.width || mask.rows != desc.height)
    throw ValueError("RSC matching", "the mask must be 8-bit and the size of the descriptor image", "resize the mask");
  MatchablePixels t;
  t.width = desc.width, t.height = desc.height, t.channels = desc.channels;
  t.before.assign(static_cast<size_t>(desc.width) * desc.height + 1, 0);
  for (int y = 0; y < desc.height; ++y) {
    const uint8_t* m = mask.ptr<uint8_t>(y);
    for (int x = 0; x < desc.width; ++x) {
      const size_t p = static_cast<size_t>(y) * desc.width + x;
      t.before[p] = static_cast<int32_t>(t.pixel.size());
      if (m[x] <= 127) continue;
      const float* v = desc.At(x, y);
      double vn = 0;
      for (int c = 0; c < desc.channels; ++c) vn += double(v[c]) * v[c];
      if (vn < 1e-24) continue;  // a zero descriptor matches nothing
      t.pixel.push_back(static_cast<int32_t>(p));
      t.norm.push_back(std::sqrt(vn));
    }
  }
  t.before.back() = static_cast<int32_t>(t.pixel.size());
  // Channel-major per image row: a window row's run of entries reads each channel contiguously.
  const int channels = desc.channels;
  t.descriptor.resize(t.pixel.size() * channels);
  for (int y = 0; y < desc.height; ++y) {
    const int32_t first = t.before[static_cast<size_t>(y) * desc.width];
    const int32_t n = t.before[static_cast<size_t>(y + 1) * desc.width] - first;
    float* row = t.descriptor.data() + static_cast<size_t>(first) * channels;
    for (int32_t j = 0; j < n; ++j) {
      const int32_t p = t.pixel[first + j];
      const float* v = desc.At(p % desc.width, p / desc.width);
      for (int c = 0; c < channels; ++c) row[static_cast<size_t>(c) * n + j] = v[c];
    }
  }
  return t;
}

std::vector<RscMatch> FindMatches(const DescriptorImage& desc, const cv::Mat& mask, const MatXd& uv, const MatXd& features,
                                  const std::vector<bool>& visible, const RscOptions& o) {
  return FindMatches(MakeMatchablePixels(desc, mask), uv, features, visible, o);
}

namespace {
struct Candidate {
  int x, y;
  double s;
};

// Appends the cosine similarities of one feature (`feature`, C doubles, norm `fn`) with the
// table entries [k0, k1) of image row y. Each similarity is the same sequential sum over the
// channels as a plain per-pixel loop; the run's entries are summed side by side (independent
// sums over contiguous values, which the compiler vectorises).
void RunSimilarities(const MatchablePixels& table, int y, int32_t k0, int32_t k1, const double* feature, double fn,
                     std::vector<double>* s) {
  constexpr int kMaxRun = 64;
  const int channels = table.channels;
  const int32_t first = table.before[static_cast<size_t>(y) * table.width];
  const int32_t n = table.before[static_cast<size_t>(y + 1) * table.width] - first;
  const float* row = table.descriptor.data() + static_cast<size_t>(first) * channels;
  for (int32_t k = k0; k < k1; k += kMaxRun) {
    const int m = static_cast<int>(std::min<int32_t>(kMaxRun, k1 - k));
    double acc[kMaxRun];
    std::fill_n(acc, m, 0.0);
    const float* col = row + (k - first);
    for (int ch = 0; ch < channels; ++ch) {
      const double f = feature[ch];
      const float* src = col + static_cast<size_t>(ch) * n;
      for (int j = 0; j < m; ++j) acc[j] += f * src[j];
    }
    for (int j = 0; j < m; ++j) s->push_back(acc[j] / (fn * table.norm[k + j]));
  }
}
}  // namespace

std::vector<RscMatch> FindMatches(const MatchablePixels& table, const MatXd& uv, const MatXd& features,
                                  const std::vector<bool>& visible, const RscOptions& o) {
  o.Check();
  if (features.rows() != uv.rows() || features.cols() != table.channels || static_cast<Eigen::Index>(visible.size()) != uv.rows())
    throw ValueError("RSC matching", fmt::format("uv ({}), features ({}x{}) and visible ({}) disagree", uv.rows(), features.rows(),
                                                 features.cols(), visible.size()),
                     "bake features with SampleDescriptor on the same vertices");
  const int width = table.width, height = table.height;
  PAW4D_CHECK(table.before.size() == static_cast<size_t>(width) * height + 1, "matchable pixels: {} offsets for {}x{}",
              table.before.size(), width, height);
  std::vector<RscMatch> out;
  std::vector<Candidate> valid;
  std::vector<int32_t> entries;  // the window's table entries, in row-major pixel order
  std::vector<double> sims;      // their similarities
  std::vector<double> alphas;    // exp((s − best)/τ) of the valid pixels
  std::vector<double> feature(table.channels);
  // The vertices are matched in the order of their windows in the image (rows, then columns), so
  // that neighbouring windows share the table's rows in cache; each vertex's match is
  // independent of the others, and `out` lists them by vertex index.
  std::vector<int> order;
  for (int i = 0; i < uv.rows(); ++i)
    if (visible[i] && std::isfinite(uv(i, 0)) && std::isfinite(uv(i, 1))) order.push_back(i);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const long ya = std::lround(uv(a, 1)), yb = std::lround(uv(b, 1));
    return ya != yb ? ya < yb : std::lround(uv(a, 0)) < std::lround(uv(b, 0));
  });
  std::vector<std::optional<RscMatch>> found(uv.rows());
  for (const int i : order) {
    const double fn = features.row(i).norm();
    if (fn < 1e-12) continue;
    for (int c = 0; c < table.channels; ++c) feature[c] = features(i, c);
    const long cx = std::lround(uv(i, 0)), cy = std::lround(uv(i, 1));
    entries.clear();
    sims.clear();
    const long x0 = std::max(0L, cx - o.radius), x1 = std::min<long>(width - 1, cx + o.radius);
    if (x0 <= x1)
      for (long y = std::max(0L, cy - o.radius); y <= std::min<long>(height - 1, cy + o.radius); ++y) {
        const size_t row = static_cast<size_t>(y) * width;
        const int32_t k0 = table.before[row + x0], k1 = table.before[row + x1 + 1];
        for (int32_t k = k0; k < k1; ++k) entries.push_back(k);
        RunSimilarities(table, static_cast<int>(y), k0, k1, feature.data(), fn, &sims);
      }
    valid.clear();
    double best = -2;
    for (size_t k = 0; k < entries.size(); ++k) {
      const double s = sims[k];
      const int32_t p = table.pixel[entries[k]];
      if (s > o.eta) valid.push_back({p % width, p / width, s});
      best = std::max(best, s);
    }
    if (valid.empty()) continue;
    // α ∝ exp(s/τ), shifted by the best similarity for numerical safety.
    double wsum = 0;
    Vec2d target = Vec2d::Zero();
    alphas.resize(valid.size());
    for (size_t k = 0; k < valid.size(); ++k) {
      const Candidate& c = valid[k];
      const double a = std::exp((c.s - best) / o.tau);
      alphas[k] = a;
      wsum += a;
      target += a * Vec2d(c.x, c.y);
    }
    target /= wsum;
    double spread2 = 0;
    for (size_t k = 0; k < valid.size(); ++k)
      spread2 += alphas[k] / wsum * (Vec2d(valid[k].x, valid[k].y) - target).squaredNorm();
    const double spread = std::sqrt(spread2);
    if (o.max_spread > 0 && spread > o.max_spread) continue;
    found[i] = RscMatch{i, target, best, static_cast<int>(valid.size()), spread};
  }
  for (const auto& m : found)
    if (m) out.push_back(*m);
  return out;
}

double RscLoss(const MatXd& uv, const std::vector<RscMatch>& matches, MatXd* grad) {
  if (grad) *grad = MatXd::Zero(uv.rows(), 2);
  if (matches.empty()) return 0;
  const double inv = 1.0 / static_cast<double>(matches.size());
  double loss = 0;
  for (const auto& m : matches) {
    PAW4D_CHECK(m.vertex >= 0 && m.vertex < uv.rows(), "match vertex {} outside [0, {})", m.vertex, uv.rows());
    const Eigen::Vector2d d = uv.row(m.vertex).transpose() - m.target;
    loss += inv * d.squaredNorm();
    if (grad) grad->row(m.vertex) += (2 * inv) * d.transpose();
  }
  return loss;
}

bool VertexVisible(const Vec2d& uv, double z, const std::vector<double>& depth, int width, int height, double tolerance) {
  if (!(z > 0) || !std::isfinite(uv.x()) || !std::isfinite(uv.y())) return false;
  const long x = std::lround(uv.x()), y = std::lround(uv.y());
  if (x < 0 || y < 0 || x >= width || y >= height) return false;
  const double d = depth[static_cast<size_t>(y) * width + x];
  return d > 0 && z <= d * (1 + tolerance);
}

FeatureBaker::FeatureBaker(int num_vertices, int channels) : sum_(MatXd::Zero(num_vertices, channels)), count_(num_vertices, 0) {}

void FeatureBaker::AddView(const DescriptorImage& desc, const MatX2d& projected, const MatX3d& vertices_in_camera,
                           const std::vector<double>& depth, double depth_tolerance) {
  if (desc.channels != sum_.cols() || projected.rows() != sum_.rows() || vertices_in_camera.rows() != sum_.rows() ||
      depth.size() != static_cast<size_t>(desc.width) * desc.height)
    throw ValueError("RSC feature baking",
                     fmt::format("view sizes disagree: {} channels (expected {}), {} projected and {} camera vertices "
                                 "(expected {}), depth of {} pixels for a {}x{} descriptor",
                                 desc.channels, sum_.cols(), projected.rows(), vertices_in_camera.rows(), sum_.rows(),
                                 depth.size(), desc.width, desc.height),
                     "render the same mesh at the descriptor's resolution");
  for (int i = 0; i < sum_.rows(); ++i) {
    const Vec2d uv = projected.row(i).transpose();
    if (!VertexVisible(uv, vertices_in_camera(i, 2), depth, desc.width, desc.height, depth_tolerance)) continue;
    const float* f = desc.At(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
    for (int c = 0; c < sum_.cols(); ++c) sum_(i, c) += f[c];
    ++count_[i];
  }
}

void FeatureBaker::AddRenderedView(const DescriptorImage& desc, const Camera& camera, const MatX3d& vertices_world,
                                   const MatX3i& faces) {
  const RasterResult raster = Rasterize(camera, vertices_world, faces);
  const Isometry3d cw = camera.camera_from_world();
  const MatX3d vcam = (vertices_world * cw.linear().transpose()).rowwise() + cw.translation().transpose();
  MatX2d uv(vcam.rows(), 2);
  for (int i = 0; i < vcam.rows(); ++i) uv.row(i) = camera.ProjectFromCamera(vcam.row(i).transpose()).transpose();
  std::vector<double> depth(raster.depth.total());
  for (size_t q = 0; q < depth.size(); ++q) depth[q] = raster.depth.ptr<float>()[q];
  AddView(desc, uv, vcam, depth);
}

FeatureBaker::Result FeatureBaker::Finish(int max_vertices) const {
  std::vector<int> seen;
  for (int i = 0; i < sum_.rows(); ++i)
    if (count_[i] > 0 && sum_.row(i).norm() > 1e-12) seen.push_back(i);
  Result r;
  const size_t n = max_vertices > 0 ? std::min<size_t>(seen.size(), static_cast<size_t>(max_vertices)) : seen.size();
  for (size_t k = 0; k < n; ++k) r.vertices.push_back(seen[k * seen.size() / n]);  // evenly strided, ascending
  r.features.resize(static_cast<Eigen::Index>(r.vertices.size()), sum_.cols());
  for (size_t k = 0; k < r.vertices.size(); ++k) r.features.row(k) = sum_.row(r.vertices[k]).normalized();
  return r;
}

void RscOptions::Check() const {
  RequireAtLeast("RscOptions.radius (pixels)", radius, 0);
  RequireInRange("RscOptions.eta (cosine similarity)", eta, -1.0, 1.0);
  RequirePositive("RscOptions.tau", tau);
  RequireAtLeast("RscOptions.max_spread (pixels)", max_spread, 0.0, "0 = no limit");
}

}  // namespace paw4d::recon
