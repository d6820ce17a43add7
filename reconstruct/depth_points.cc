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
  const int64_t n = points.rows();
  if (n == 0 || vertices.rows() == 0 || faces.rows() == 0) return 0.0;
  PAW4D_CHECK(mean_depth > 0 && beta > 0, "mean depth {} and beta {} must be > 0", mean_depth, beta);
  workspace->Prepare(faces, static_cast<int>(vertices.rows()));
  geometry::PointGrid3& tree = workspace->grid();
  tree.Build(vertices);
  const std::vector<int32_t>& around_start = workspace->start();
  const std::vector<int32_t>& around_ids = workspace->ids();
  double total = 0;
  for (int64_t i = 0; i < n; ++i) {
    const Vec3d p = points.row(i).transpose();
    double d2_vertex = 0;
    const int nearest = tree.Nearest(p.data(), &d2_vertex);
    // The closest point on the faces around the nearest vertex (first face wins ties).
    double best_d2 = d2_vertex;
    int best_face = -1;
    Vec3d best_b(0, 0, 0), best_c = vertices.row(nearest).transpose();
    for (int32_t k = around_start[nearest]; k < around_start[nearest + 1]; ++k) {
      const int f = around_ids[k];
      const Vec3d a = vertices.row(faces(f, 0)).transpose(), b = vertices.row(faces(f, 1)).transpose(),
                  c = vertices.row(faces(f, 2)).transpose();
      const Vec3d bary = geometry::ClosestPointBarycentric(p, a, b, c);
      const Vec3d x = bary[0] * a + bary[1] * b + bary[2] * c;
      const double d2 = (p - x).squaredNorm();
      if (best_face < 0 || d2 < best_d2) best_d2 = d2, best_face = f, best_b = bary, best_c = x;
    }
    const double d = std::sqrt(best_d2);
    const double r = d / mean_depth;
    total += SmoothL1(r, beta);
    // dρ/dc = ρ'(r) (c − p) / (d z̄); in the quadratic zone ρ'(r)/d = 1/(β z̄), so the gradient is
    // smooth through d = 0 (and 0 there).
    if (grad_vertices && d > 0) {
      const double factor = r < beta ? 1.0 / (beta * mean_depth * mean_depth) : SmoothL1Derivative(r, beta) / (d * mean_depth);
      const Eigen::RowVector3d g = (scale * factor / n) * (best_c - p).transpose();
      if (best_face < 0) {
        grad_vertices->row(nearest) += g;
      } else {
        for (int c = 0; c < 3; ++c) grad_vertices->row(faces(best_face, c)) += best_b[c] * g;
      }
    }
  }
  return total / n;
}

}  // namespace paw4d::recon
