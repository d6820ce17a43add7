#include "reconstruct/depth_points.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "geometry/closest_point.h"

namespace paw4d::recon {
namespace {

bool HasDepth(const Image& depth, const std::vector<uint8_t>& mask, size_t q) {
  return mask[q] != 0 && std::isfinite(depth[q]) && depth[q] > 0;
}

// Valid pixels on the stride grid.
int64_t CountOnGrid(const Image& depth, const std::vector<uint8_t>& mask, int width, int height, int stride) {
  int64_t n = 0;
  for (int v = 0; v < height; v += stride)
    for (int u = 0; u < width; u += stride) n += HasDepth(depth, mask, static_cast<size_t>(v) * width + u);
  return n;
}

}  // namespace

ObservedDepthPoints BackProjectObservedDepth(const Camera& camera, const Image& depth, const std::vector<uint8_t>& mask,
                                             int max_points) {
  ObservedDepthPoints out;
  if (depth.empty()) return out;
  const int w = camera.intrinsics.width, h = camera.intrinsics.height;
  const size_t npix = static_cast<size_t>(w) * h;
  PAW4D_CHECK(depth.size() == npix && mask.size() == npix, "depth {} / mask {} pixels for a {}x{} camera", depth.size(),
              mask.size(), w, h);
  PAW4D_CHECK(max_points > 0, "max_points {}", max_points);
  double sum = 0;
  int64_t n_all = 0;
  for (size_t q = 0; q < npix; ++q)
    if (HasDepth(depth, mask, q)) sum += depth[q], ++n_all;
  if (n_all == 0) return out;
  out.mean_depth = sum / n_all;
  int64_t n = n_all;
  while (n > max_points) n = CountOnGrid(depth, mask, w, h, ++out.stride);
  out.points.resize(n, 3);
  int64_t k = 0;
  for (int v = 0; v < h; v += out.stride)
    for (int u = 0; u < w; u += out.stride) {
      const size_t q = static_cast<size_t>(v) * w + u;
      if (HasDepth(depth, mask, q)) out.points.row(k++) = camera.Unproject(Vec2d(u, v), depth[q]).transpose();
    }
  return out;
}

void DepthPointsWorkspace::Prepare(const MatX3i& faces, int num_vertices) {
  if (num_vertices == num_vertices_ && faces.rows() == faces_.rows() &&
      std::equal(faces.data(), faces.data() + faces.size(), faces_.data()))
    return;
  faces_ = faces;
  num_vertices_ = num_vertices;
  start_.assign(num_vertices + 1, 0);
  for (int f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) ++start_[faces(f, c) + 1];
  for (int v = 0; v < num_vertices; ++v) start_[v + 1] += start_[v];
  ids_.resize(start_.back());
  std::vector<int32_t> fill(start_.begin(), start_.end() - 1);
  for (int f = 0; f < faces.rows(); ++f)
    for (int c = 0; c < 3; ++c) ids_[fill[faces(f, c)]++] = f;
}

double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       double scale, MatX3d* grad_vertices) {
  DepthPointsWorkspace workspace;
  return DepthPointsLoss(points, mean_depth, vertices, faces, beta, scale, grad_vertices, &workspace);
}

double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       double scale, MatX3d* grad_vertices, DepthPointsWorkspace* workspace) {
  return DepthPointsLoss(points, mean_depth, vertices, faces, beta, DepthPointsErrorModel(), scale, grad_vertices, nullptr,
                         workspace);
}

namespace {

// The closest point to `p` on the faces around its nearest vertex (first face wins ties).
DepthPointsWorkspace::Match ClosestOnModel(const Vec3d& p, const MatX3d& vertices, const MatX3i& faces,
                                           DepthPointsWorkspace* workspace) {
  DepthPointsWorkspace::Match m;
  m.point = p;
  double d2_vertex = 0;
  m.nearest = workspace->grid().Nearest(p.data(), &d2_vertex);
  const std::vector<int32_t>& around_start = workspace->start();
  const std::vector<int32_t>& around_ids = workspace->ids();
  double best_d2 = d2_vertex;
  m.bary = Vec3d(0, 0, 0);
  m.closest = vertices.row(m.nearest).transpose();
  for (int32_t k = around_start[m.nearest]; k < around_start[m.nearest + 1]; ++k) {
    const int f = around_ids[k];
    const Vec3d a = vertices.row(faces(f, 0)).transpose(), b = vertices.row(faces(f, 1)).transpose(),
                c = vertices.row(faces(f, 2)).transpose();
    const Vec3d bary = geometry::ClosestPointBarycentric(p, a, b, c);
    const Vec3d x = bary[0] * a + bary[1] * b + bary[2] * c;
    const double d2 = (p - x).squaredNorm();
    if (m.face < 0 || d2 < best_d2) best_d2 = d2, m.face = f, m.bary = bary, m.closest = x;
  }
  m.distance = std::sqrt(best_d2);
  return m;
}

// Cauchy robustifier of a Smooth-L1 value ρ with scale A: A log(1 + ρ/A) and its derivative in ρ
// (the point's weight).
struct Robustified {
  double value, d_rho;
};
Robustified Cauchy(double rho, double a) {
  const double x = rho / a;
  return {a * std::log1p(x), 1.0 / (1.0 + x)};
}

}  // namespace

double DepthPointsLoss(const MatX3d& points, double mean_depth, const MatX3d& vertices, const MatX3i& faces, double beta,
                       const DepthPointsErrorModel& error, double scale, MatX3d* grad_vertices, double* grad_log_scale,
                       DepthPointsWorkspace* workspace, double* median) {
  const int64_t n = points.rows();
  if (median) *median = 0;
  if (n == 0 || vertices.rows() == 0 || faces.rows() == 0) return 0.0;
  PAW4D_CHECK(mean_depth > 0 && beta > 0, "mean depth {} and beta {} must be > 0", mean_depth, beta);
  PAW4D_CHECK(error.robust_k >= 0 && std::isfinite(error.log_scale), "robust_k {} / log_scale {}", error.robust_k,
              error.log_scale);
  workspace->Prepare(faces, static_cast<int>(vertices.rows()));
  workspace->grid().Build(vertices);
  // 1. Every point (slid along its ray by e^a) and its closest point on the model.
  const double depth_factor = std::exp(error.log_scale);
  std::vector<DepthPointsWorkspace::Match>& matches = workspace->matches();
  matches.resize(n);
  for (int64_t i = 0; i < n; ++i) {
    const Vec3d observed = points.row(i).transpose();
    const Vec3d p = error.log_scale == 0 ? observed : Vec3d(error.camera_centre + depth_factor * (observed - error.camera_centre));
    matches[i] = ClosestOnModel(p, vertices, faces, workspace);
  }
  // 2. The frame's median residual m (lower median), and the robustifier's scale A from m or
  // from the given one.
  const bool robust = error.robust_k > 0;
  double error_median = 0;
  if (median || (robust && error.robust_median < 0)) {
    std::vector<double>& r = workspace->residuals();
    r.resize(n);
    for (int64_t i = 0; i < n; ++i) r[i] = matches[i].distance;
    auto mid = r.begin() + (n - 1) / 2;
    std::nth_element(r.begin(), mid, r.end());
    if (median) *median = *mid / mean_depth;
    if (robust && error.robust_median < 0) error_median = *mid / mean_depth;
  }
  double cauchy_scale = 0;
  if (robust) {
    const double m = error.robust_median >= 0 ? error.robust_median : error_median;
    cauchy_scale = SmoothL1(error.robust_k * std::max(m, kDepthPointsMedianFloor * beta), beta);
  }
  // 3. The loss, and each point's dL/dρ_i (its weight).
  double total = 0;
  const bool with_gradient = grad_vertices || grad_log_scale;
  std::vector<double>& d_loss_d_r = workspace->residuals();  // dℓ_i/dρ_i (the point's weight), robust only
  if (robust && with_gradient) d_loss_d_r.assign(n, 0.0);
  for (int64_t i = 0; i < n; ++i) {
    const double r = matches[i].distance / mean_depth;
    const double rho = SmoothL1(r, beta);
    if (!robust) {
      total += rho;
      continue;
    }
    const Robustified c = Cauchy(rho, cauchy_scale);
    total += c.value;
    if (with_gradient) d_loss_d_r[i] = c.d_rho;
  }
  if (!with_gradient) return total / n;
  // 4. Gradients: dr_i/dc_i = (c_i − p_i)/(d_i z̄) with c_i = Σ b_k x_k; dr_i/da = (p_i − c_i)·(p_i − C)/(d_i z̄).
  // In the quadratic zone ρ'(r)/d = 1/(β z̄), so the gradient is smooth through d = 0 (and 0 there).
  for (int64_t i = 0; i < n; ++i) {
    const DepthPointsWorkspace::Match& m = matches[i];
    const double d = m.distance;
    if (!(d > 0)) continue;
    const double r = d / mean_depth;
    // dL/dd_i × (1/d_i), × the point's weight with the robustifier.
    double factor = r < beta ? 1.0 / (beta * mean_depth * mean_depth) : SmoothL1Derivative(r, beta) / (d * mean_depth);
    if (robust) factor *= d_loss_d_r[i];
    const Vec3d g = (scale * factor / n) * (m.closest - m.point);  // dL/dc_i; dL/dp_i = −g
    if (grad_vertices) {
      if (m.face < 0) {
        grad_vertices->row(m.nearest) += g.transpose();
      } else {
        for (int c = 0; c < 3; ++c) grad_vertices->row(faces(m.face, c)) += m.bary[c] * g.transpose();
      }
    }
    if (grad_log_scale) *grad_log_scale -= g.dot(m.point - error.camera_centre);
  }
  return total / n;
}

}  // namespace paw4d::recon
