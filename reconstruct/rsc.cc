// Robust semantic correspondences (see rsc.h).
#include "reconstruct/rsc.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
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

std::vector<RscMatch> FindMatches(const DescriptorImage& desc, const cv::Mat& mask, const MatXd& uv, const MatXd& features,
                                  const std::vector<bool>& visible, const RscOptions& o) {
  if (mask.empty() || mask.type() != CV_8U || mask.cols != desc.width || mask.rows != desc.height)
    throw ValueError("RSC matching", "the mask must be 8-bit and the size of the descriptor image", "resize the mask");
  if (features.rows() != uv.rows() || features.cols() != desc.channels || static_cast<Eigen::Index>(visible.size()) != uv.rows())
    throw ValueError("RSC matching", fmt::format("uv ({}), features ({}x{}) and visible ({}) disagree", uv.rows(), features.rows(),
                                                 features.cols(), visible.size()),
                     "bake features with SampleDescriptor on the same vertices");
  std::vector<RscMatch> out;
  struct Candidate {
    int x, y;
    double s;
  };
  std::vector<Candidate> valid;
  for (int i = 0; i < uv.rows(); ++i) {
    if (!visible[i] || !std::isfinite(uv(i, 0)) || !std::isfinite(uv(i, 1))) continue;
    const double fn = features.row(i).norm();
    if (fn < 1e-12) continue;
    const long cx = std::lround(uv(i, 0)), cy = std::lround(uv(i, 1));
    valid.clear();
    double best = -2;
    for (long y = std::max(0L, cy - o.radius); y <= std::min<long>(desc.height - 1, cy + o.radius); ++y)
      for (long x = std::max(0L, cx - o.radius); x <= std::min<long>(desc.width - 1, cx + o.radius); ++x) {
        if (mask.at<uint8_t>(y, x) <= 127) continue;
        const float* v = desc.At(static_cast<int>(x), static_cast<int>(y));
        double dot = 0, vn = 0;
        for (int c = 0; c < desc.channels; ++c) dot += features(i, c) * v[c], vn += double(v[c]) * v[c];
        if (vn < 1e-24) continue;
        const double s = dot / (fn * std::sqrt(vn));
        if (s > o.eta) valid.push_back({static_cast<int>(x), static_cast<int>(y), s});
        best = std::max(best, s);
      }
    if (valid.empty()) continue;
    // α ∝ exp(s/τ), shifted by the best similarity for numerical safety.
    double wsum = 0;
    Vec2d target = Vec2d::Zero();
    for (const Candidate& c : valid) {
      const double a = std::exp((c.s - best) / o.tau);
      wsum += a;
      target += a * Vec2d(c.x, c.y);
    }
    target /= wsum;
    double spread2 = 0;
    for (const Candidate& c : valid) spread2 += std::exp((c.s - best) / o.tau) / wsum * (Vec2d(c.x, c.y) - target).squaredNorm();
    const double spread = std::sqrt(spread2);
    if (o.max_spread > 0 && spread > o.max_spread) continue;
    out.push_back({i, target, best, static_cast<int>(valid.size()), spread});
  }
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

}  // namespace paw4d::recon
