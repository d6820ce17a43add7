// Heading of a Hunyuan3D mesh in view axes (hunyuan.h).
#include "baselines_io/hunyuan.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Eigenvalues>

#include "core/errors.h"

namespace paw4d::io {

Mat3d ZUpFromViewAxes() {
  Mat3d R;
  R << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  return R;
}

namespace {

struct SurfaceSample {
  Vec3d centroid;
  double area;
};

// Triangle centroids weighted by area: vertex counts are uneven on Hunyuan3D meshes (UV seams
// duplicate vertices, marching cubes refines curved parts), areas are not.
std::vector<SurfaceSample> SurfaceSamples(const Mesh& mesh) {
  std::vector<SurfaceSample> out;
  out.reserve(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Vec3d a = mesh.vertices.row(mesh.faces(f, 0)).transpose();
    const Vec3d b = mesh.vertices.row(mesh.faces(f, 1)).transpose();
    const Vec3d c = mesh.vertices.row(mesh.faces(f, 2)).transpose();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    if (area > 0 && std::isfinite(area)) out.push_back({(a + b + c) / 3.0, area});
  }
  return out;
}

// Highest face centroid among the faces whose centroid projects beyond `threshold` along `axis`.
double TopOfEnd(const std::vector<SurfaceSample>& samples, const Eigen::Vector2d& centre, const Eigen::Vector2d& axis,
                double threshold) {
  double top = -std::numeric_limits<double>::infinity();
  for (const SurfaceSample& s : samples)
    if ((s.centroid.head<2>() - centre).dot(axis) >= threshold) top = std::max(top, s.centroid.z());
  return top;
}

}  // namespace

HeadingEstimate EstimateHeading(const Mesh& mesh) {
  const std::vector<SurfaceSample> samples = SurfaceSamples(mesh);
  double total = 0;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  for (const SurfaceSample& s : samples) {
    total += s.area;
    centre += s.area * s.centroid.head<2>();
  }
  if (samples.empty() || !(total > 0)) throw ValueError("", "the mesh has no surface area: no heading can be found");
  centre /= total;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
  for (const SurfaceSample& s : samples) {
    const Eigen::Vector2d d = s.centroid.head<2>() - centre;
    cov += s.area * d * d.transpose();
    zmin = std::min(zmin, s.centroid.z());
    zmax = std::max(zmax, s.centroid.z());
  }
  cov /= total;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);  // ascending eigenvalues
  Eigen::Vector2d axis = eig.eigenvectors().col(1);
  HeadingEstimate h;
  h.elongation = std::sqrt(eig.eigenvalues()(1) / std::max(eig.eigenvalues()(0), 1e-300));
  h.axis_ambiguous = h.elongation < HeadingEstimate::kMinElongation;

  // The two ends: the outer 30 % of the body length on each side of the centre.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const SurfaceSample& s : samples) {
    const double t = (s.centroid.head<2>() - centre).dot(axis);
    lo = std::min(lo, t);
    hi = std::max(hi, t);
  }
  const double length = hi - lo;
  const double top_plus = TopOfEnd(samples, centre, axis, hi - 0.3 * length);
  const double top_minus = TopOfEnd(samples, centre, -axis, -(lo + 0.3 * length));
  if (top_minus > top_plus) axis = -axis;
  const double height = std::max(zmax - zmin, 1e-300);
  h.head_end_margin = std::abs(top_plus - top_minus) / height;
  h.head_end_uncertain = h.head_end_margin < HeadingEstimate::kMinHeadMargin;
  h.yaw = std::atan2(axis.y(), axis.x());
  h.rotation = Eigen::AngleAxisd(-h.yaw, Vec3d::UnitZ()).toRotationMatrix();
  return h;
}

}  // namespace paw4d::io
