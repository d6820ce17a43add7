// ORMA instance-specific shape stage (see shape_stage.h).
#include "reconstruct/shape_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <set>

#include <Eigen/SVD>
#include <Eigen/SparseCholesky>
#include <fmt/format.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/npy.h"
#include "core/option_checks.h"
#include "core/version.h"
#include "geometry/icp.h"
#include "geometry/kdtree.h"

namespace paw4d::recon {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Area-weighted vertex normals (unnormalised directions are fine for a sign test).
MatX3d VertexNormals(const MatX3d& v, const MatX3i& f) {
  MatX3d n = MatX3d::Zero(v.rows(), 3);
  for (int i = 0; i < f.rows(); ++i) {
    const Vec3d a = v.row(f(i, 0)), b = v.row(f(i, 1)), c = v.row(f(i, 2));
    const Vec3d fn = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) n.row(f(i, k)) += fn.transpose();
  }
  return n;
}

// Vertices that take part in the model→target direction.
std::vector<int> ActiveVertices(const MatX3d& v, const MatX3i& f, bool use_view, const Vec3d& center) {
  std::vector<int> ids;
  ids.reserve(v.rows());
  if (!use_view || f.rows() == 0) {
    for (int i = 0; i < v.rows(); ++i) ids.push_back(i);
    return ids;
  }
  const MatX3d n = VertexNormals(v, f);
  for (int i = 0; i < v.rows(); ++i) {
    const Vec3d to_cam = center - v.row(i).transpose();
    if (n.row(i).dot(to_cam) > 0) ids.push_back(i);
  }
  if (ids.empty())
    for (int i = 0; i < v.rows(); ++i) ids.push_back(i);
  return ids;
}

// Threshold on squared distances keeping the `keep` fraction of smallest values.
double KeepThreshold(std::vector<double> d2, double keep) {
  if (d2.empty()) return 0;
  const size_t k = std::clamp<size_t>(static_cast<size_t>(std::ceil(keep * d2.size())), 1, d2.size());
  std::nth_element(d2.begin(), d2.begin() + (k - 1), d2.end());
  return d2[k - 1];
}

double TrimmedMean(std::vector<double> values, double keep) {
  if (values.empty()) return 0;
  std::sort(values.begin(), values.end());
  const size_t k = std::clamp<size_t>(static_cast<size_t>(std::ceil(keep * values.size())), 1, values.size());
  double sum = 0;
  for (size_t i = 0; i < k; ++i) sum += values[i];
  return sum / k;
}

}  // namespace

MatX3d BackProjectDepth(const cv::Mat& depth, const cv::Mat& mask, const Camera& camera, int stride) {
  if (depth.empty() || mask.empty())
    throw ValueError("reference frame", "empty depth or mask image", "check the dataset's depth/ and mask/ folders");
  if (depth.type() != CV_32F || mask.type() != CV_8U)
    throw ValueError("reference frame", fmt::format("depth must be CV_32F and mask CV_8U (got types {} and {})",
                                                    depth.type(), mask.type()),
                     "read depth with ReadExrChannel(path, \"Z\") and masks with ReadMask");
  if (depth.size() != mask.size())
    throw ValueError("reference frame",
                     fmt::format("depth {}x{} and mask {}x{} differ in size", depth.cols, depth.rows, mask.cols, mask.rows),
                     "use the depth and mask of the same frame and resolution");
  if (camera.intrinsics.width != depth.cols || camera.intrinsics.height != depth.rows)
    throw ValueError("reference frame",
                     fmt::format("camera is {}x{} but the images are {}x{}", camera.intrinsics.width,
                                 camera.intrinsics.height, depth.cols, depth.rows),
                     "resize the intrinsics with Intrinsics::Resized");
  stride = std::max(1, stride);
  std::vector<Vec3d> pts;
  for (int y = 0; y < depth.rows; y += stride)
    for (int x = 0; x < depth.cols; x += stride) {
      const float z = depth.at<float>(y, x);
      if (mask.at<uint8_t>(y, x) > 127 && std::isfinite(z) && z > 0) pts.push_back(camera.Unproject({x, y}, z));
    }
  MatX3d out(pts.size(), 3);
  for (size_t i = 0; i < pts.size(); ++i) out.row(i) = pts[i].transpose();
  return out;
}

int ChooseReferenceFrame(const std::vector<cv::Mat>& masks, int border_px, double min_area_fraction) {
  std::vector<int> area(masks.size(), 0);
  std::vector<bool> inside(masks.size(), false);
  int best = -1;
  for (size_t t = 0; t < masks.size(); ++t) {
    const cv::Mat& m = masks[t];
    if (m.empty()) continue;
    int x0 = m.cols, y0 = m.rows, x1 = -1, y1 = -1;
    for (int y = 0; y < m.rows; ++y)
      for (int x = 0; x < m.cols; ++x)
        if (m.at<uint8_t>(y, x) > 127) {
          ++area[t];
          x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
    inside[t] = area[t] > 0 && x0 >= border_px && y0 >= border_px && x1 < m.cols - border_px && y1 < m.rows - border_px;
    if (area[t] > 0 && (best < 0 || area[t] > area[best])) best = static_cast<int>(t);
  }
  if (best < 0)
    throw ValueError("reference frame", fmt::format("all {} masks are empty", masks.size()),
                     "the shape stage needs at least one frame with a visible animal");
  for (size_t t = 0; t < masks.size(); ++t)
    if (inside[t] && area[t] >= min_area_fraction * area[best]) return static_cast<int>(t);
  return best;
}

void CheckReferenceGeometry(const MatX3d& points, const std::string& context, int min_points, double min_radius) {
  if (points.rows() < min_points)
    throw ValueError(context, fmt::format("reference geometry has {} points, fewer than the {} needed", points.rows(), min_points),
                     "pick a reference frame with a larger mask and valid depth, or give a reference mesh");
  if (!points.allFinite())
    throw ValueError(context, "reference geometry has NaN or infinite coordinates",
                     "check the depth map (background must be 0) or the reference mesh");
  const Vec3d mean = points.colwise().mean().transpose();
  const double rms = std::sqrt((points.rowwise() - mean.transpose()).rowwise().squaredNorm().mean());
  if (!(rms >= min_radius))
    throw ValueError(context, fmt::format("reference geometry is far too small (RMS radius {:.3g} m < {:.3g} m)", rms, min_radius),
                     "check the depth units (metres) or the reference mesh scale");
}

MatX3d SubsamplePoints(const MatX3d& points, int max_points) {
  if (max_points <= 0 || points.rows() <= max_points) return points;
  MatX3d out(max_points, 3);
  for (int i = 0; i < max_points; ++i) out.row(i) = points.row(static_cast<Eigen::Index>((static_cast<double>(i) * points.rows()) / max_points));
  return out;
}

double TrimmedChamfer(const MatX3d& a, const MatX3d& b, double keep) {
  if (a.rows() == 0 || b.rows() == 0) return std::numeric_limits<double>::quiet_NaN();
  const geometry::KdTree3 ta(a), tb(b);
  std::vector<double> ab = geometry::NearestSquaredDistances(a, tb), ba = geometry::NearestSquaredDistances(b, ta);
  for (double& d : ab) d = std::sqrt(d);
  for (double& d : ba) d = std::sqrt(d);
  return 0.5 * (TrimmedMean(ab, keep) + TrimmedMean(ba, keep));
}

model::ModelParams ApplySimilarityToParams(const model::ArticulatedModel& model, const model::ModelParams& params,
                                           double s, const Mat3d& R, const Vec3d& t) {
  const model::ModelOutput f = model::Forward(model, params);
  model::ModelParams out = params;
  if (out.pose.rows() == 0) out.pose = MatX3d::Zero(model.num_joints(), 3);
  const Vec3d j0 = f.rest_joints.row(0).transpose();
  // The root bone is [R0 | J0] applied to (v − J0): u = R0 (v − J0) + J0 + (children).
  // R·u(R0) = u(R·R0) + (R J0 − J0), hence the translation below.
  out.pose.row(0) = model::MatrixToAxisAngle(R * model::AxisAngleToMatrix(out.pose.row(0).transpose())).transpose();
  out.scale = s * params.scale;
  out.translation = s * params.scale * (R * j0 - j0) + s * (R * params.translation) + t;
  return out;
}

RigidAlignment AlignMultiStart(const MatX3d& source, const MatX3d& target, bool with_scale, int coarse_points,
                               double keep) {
  CheckReferenceGeometry(source, "alignment source", 3, 0);
  CheckReferenceGeometry(target, "alignment target", 3, 0);
  geometry::IcpOptions opt;
  opt.coarse_points = coarse_points;
  opt.with_scale = with_scale;
  const geometry::IcpResult icp = geometry::AlignSimilarityIcp(source, target, opt);
  RigidAlignment r;
  r.scale = icp.transform.scale;
  r.rotation = icp.transform.rotation;
  r.translation = icp.transform.translation;
  r.best_start = icp.best_start;
  r.residual = icp.residual;
  r.trimmed_chamfer = TrimmedChamfer(icp.transform.Apply(source), target, keep);
  return r;
}

ChamferTarget::ChamferTarget(const MatX3d& points) : points_(points) {
  CheckReferenceGeometry(points_, "shape fit target", 3, 0);
  tree_ = std::make_unique<geometry::KdTree3>(points_);
}
ChamferTarget::~ChamferTarget() = default;
ChamferTarget::ChamferTarget(ChamferTarget&&) noexcept = default;
ChamferTarget& ChamferTarget::operator=(ChamferTarget&&) noexcept = default;

double ChamferTarget::LossAndGradient(const MatX3d& V, const MatX3i& faces, const ShapeFitOptions& o,
                                      MatX3d* dV) const {
  const MatX3d& target = points_;
  // model → target over the active vertices.
  const std::vector<int> active = ActiveVertices(V, faces, o.use_view, o.view_center);
  std::vector<double> d2(active.size());
  std::vector<int> nn(active.size());
  for (size_t a = 0; a < active.size(); ++a) {
    const Vec3d q = V.row(active[a]).transpose();
    nn[a] = tree_->Nearest(q.data(), &d2[a]);
  }
  double thr = KeepThreshold(d2, o.keep), loss = 0;
  int kept = 0;
  for (double d : d2) kept += d <= thr;
  for (size_t a = 0; a < active.size(); ++a)
    if (d2[a] <= thr) {
      loss += 0.5 * d2[a] / kept;
      dV->row(active[a]) += (V.row(active[a]) - target.row(nn[a])) / kept;
    }
  // target → model.
  const geometry::KdTree3 vtree(V);
  std::vector<double> e2(target.rows());
  std::vector<int> mm(target.rows());
  for (int i = 0; i < target.rows(); ++i) {
    const Vec3d q = target.row(i).transpose();
    mm[i] = vtree.Nearest(q.data(), &e2[i]);
  }
  thr = KeepThreshold(e2, o.keep);
  kept = 0;
  for (double d : e2) kept += d <= thr;
  for (int i = 0; i < target.rows(); ++i)
    if (e2[i] <= thr) {
      loss += 0.5 * e2[i] / kept;
      dV->row(mm[i]) += (V.row(mm[i]) - target.row(i)) / kept;
    }
  return loss;
}

ShapeFitResult FitModelToPoints(const model::ArticulatedModel& model, const model::ModelParams& init,
                                const MatX3d& target, const ShapeFitOptions& o) {
  o.Check();
  const ChamferTarget chamfer_target(target);
  const int B = model.num_betas(), J = model.num_joints(), P = model::NumParams(model);
  Eigen::VectorXd x = model::PackParams(model, init);
  const Eigen::VectorXd x0 = x;
  Eigen::VectorXd lr = Eigen::VectorXd::Zero(P);
  if (o.fit_betas) lr.head(B).setConstant(o.learning_rate);
  if (o.fit_global) lr.segment(B, 3).setConstant(o.learning_rate);
  if (o.fit_pose) lr.segment(B + 3, 3 * (J - 1)).setConstant(o.learning_rate);
  if (o.fit_global) lr.segment(B + 3 * J, 3).setConstant(o.translation_rate);
  if (o.fit_scale) lr(P - 1) = o.scale_rate;
  Eigen::VectorXd m = Eigen::VectorXd::Zero(P), v = Eigen::VectorXd::Zero(P);
  const double b1 = 0.9, b2 = 0.999, eps = 1e-12;

  auto loss_grad = [&](const Eigen::VectorXd& xx, Eigen::VectorXd* grad, MatX3d* verts) {
    const model::ModelParams p = model::UnpackParams(model, xx);
    const model::ModelOutput f = model::Forward(model, p);
    if (verts) *verts = f.vertices;
    MatX3d dV = MatX3d::Zero(f.vertices.rows(), 3);
    double loss = chamfer_target.LossAndGradient(f.vertices, model.faces, o, &dV);
    Eigen::VectorXd g = model::PackGradient(model, model::Backward(model, f, dV, MatX3d()));
    // Priors.
    loss += o.beta_prior * xx.head(B).squaredNorm();
    g.head(B) += 2 * o.beta_prior * xx.head(B);
    const Eigen::VectorXd dp = xx.segment(B + 3, 3 * (J - 1)) - x0.segment(B + 3, 3 * (J - 1));
    loss += o.pose_prior * dp.squaredNorm();
    g.segment(B + 3, 3 * (J - 1)) += 2 * o.pose_prior * dp;
    if (grad) *grad = g;
    return loss;
  };

  ShapeFitResult r;
  {
    const MatX3d V = model::Forward(model, init).vertices;
    r.chamfer_before = TrimmedChamfer(V, target, o.keep);
  }
  Eigen::VectorXd g;
  for (int it = 0; it < o.iterations; ++it) {
    loss_grad(x, &g, nullptr);
    if (!g.allFinite()) throw ValueError("shape fit", fmt::format("non-finite gradient at iteration {}", it),
                                         "check the reference geometry and the initial pose");
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g.cwiseProduct(g);
    const double c1 = 1 - std::pow(b1, it + 1), c2 = 1 - std::pow(b2, it + 1);
    x -= (lr.array() * (m.array() / c1) / ((v.array() / c2).sqrt() + eps)).matrix();
    x(P - 1) = std::max(x(P - 1), 1e-3);
    r.iterations = it + 1;
  }
  r.params = model::UnpackParams(model, x);
  r.chamfer_after = TrimmedChamfer(model::Forward(model, r.params).vertices, target, o.keep);
  return r;
}

namespace {

// Sorted mesh-edge neighbours of every vertex; ValueError for an index outside [0, n).
std::vector<std::vector<int>> EdgeNeighbours(const MatX3i& faces, int n) {
  for (int f = 0; f < faces.rows(); ++f)
    for (int k = 0; k < 3; ++k)
      if (faces(f, k) < 0 || faces(f, k) >= n)
        throw ValueError("ARAP refinement", fmt::format("face {} has an index outside [0, {})", f, n), "validate the mesh");
  std::vector<std::vector<int>> nbr(n);
  std::set<std::pair<int, int>> edges;
  for (int f = 0; f < faces.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = faces(f, k), b = faces(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      if (a != b) edges.insert({a, b});
    }
  for (auto [a, b] : edges) nbr[a].push_back(b), nbr[b].push_back(a);
  return nbr;
}

// Local step: the rotation R_i that best maps the rest one-ring edges p_i − p_j onto x_i − x_j.
void FitLocalRotations(const MatX3d& p, const MatX3d& x, const std::vector<std::vector<int>>& nbr, std::vector<Mat3d>* R) {
  for (size_t i = 0; i < nbr.size(); ++i) {
    Mat3d S = Mat3d::Zero();
    for (int j : nbr[i]) S += (p.row(i) - p.row(j)).transpose() * (x.row(i) - x.row(j));
    Eigen::JacobiSVD<Mat3d> svd(S, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Mat3d U = svd.matrixU();
    const Mat3d V = svd.matrixV();
    Mat3d Ri = V * U.transpose();
    if (Ri.determinant() < 0) {
      U.col(2) *= -1;
      Ri = V * U.transpose();
    }
    (*R)[i] = Ri;
  }
}

// Data targets c_i: the closest target point of each active vertex within max_distance, x_i
// itself otherwise (no pull).
MatX3d ClosestTargets(const MatX3d& x, const MatX3i& faces, const geometry::KdTree3& tree, const MatX3d& target,
                      const ArapOptions& o) {
  const double max_d2 = o.max_distance * o.max_distance;
  MatX3d c = x;
  for (int i : ActiveVertices(x, faces, o.use_view, o.view_center)) {
    const Vec3d q = x.row(i).transpose();
    double d2 = 0;
    const int k = tree.Nearest(q.data(), &d2);
    if (d2 <= max_d2) c.row(i) = target.row(k);
  }
  return c;
}

}  // namespace

int ArapDataLevel(int iteration, int iterations, int levels) {
  if (levels <= 1 || iterations <= 1) return std::max(levels - 1, 0);
  return std::min(levels - 1, iteration * 2 * (levels - 1) / iterations);
}

MatX3d ArapRefine(const MatX3d& p, const MatX3i& faces, const MatX3d& target, const ArapOptions& o) {
  const int n = static_cast<int>(p.rows());
  o.Check();
  if (n == 0 || faces.rows() == 0) throw ValueError("ARAP refinement", "empty mesh", "give a mesh with faces");
  CheckReferenceGeometry(target, "ARAP target", 1, 0);
  const std::vector<std::vector<int>> nbr = EdgeNeighbours(faces, n);
  double mean_deg = 0;
  for (auto& l : nbr) mean_deg += l.size();
  mean_deg /= n;
  // L + λI with λ set per level; the sparsity pattern is analysed once.
  std::vector<Eigen::Triplet<double>> trip;
  for (int i = 0; i < n; ++i) {
    trip.emplace_back(i, i, static_cast<double>(nbr[i].size()));
    for (int j : nbr[i]) trip.emplace_back(i, j, -1.0);
  }
  Eigen::SparseMatrix<double> laplacian(n, n);
  laplacian.setFromTriplets(trip.begin(), trip.end());
  Eigen::SparseMatrix<double> identity(n, n);
  identity.setIdentity();
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt;
  ldlt.analyzePattern(laplacian + identity);
  int factored_level = -1;
  double lambda = 0;

  const geometry::KdTree3 tree(target);
  MatX3d x = p;
  std::vector<Mat3d> R(n);
  for (int it = 0; it < o.iterations; ++it) {
    const int level = ArapDataLevel(it, o.iterations, o.data_weight_levels);
    if (level != factored_level) {
      lambda = o.data_weight * mean_deg / static_cast<double>(1 << (o.data_weight_levels - 1 - level));
      ldlt.factorize(laplacian + lambda * identity);
      if (ldlt.info() != Eigen::Success) throw InternalError("", "ARAP: factorisation of (L + λI) failed");
      factored_level = level;
    }
    FitLocalRotations(p, x, nbr, &R);
    MatX3d b = lambda * ClosestTargets(x, faces, tree, target, o);
    for (int i = 0; i < n; ++i)
      for (int j : nbr[i]) b.row(i) += (0.5 * (R[i] + R[j]) * (p.row(i) - p.row(j)).transpose()).transpose();
    for (int k = 0; k < 3; ++k) x.col(k) = ldlt.solve(b.col(k));
  }
  return x;
}

Mat3d VertexLinearPart(const model::ArticulatedModel& model, const model::ModelOutput& f, int i) {
  Mat3d A = Mat3d::Zero();
  for (model::SparseRowMat::InnerIterator it(model.weights, i); it; ++it) A += it.value() * f.global_rotations[it.col()];
  return f.scale * A;
}

MatX3d RestOffsetsFromPosed(const model::ArticulatedModel& model, const model::ModelOutput& f, const MatX3d& refined) {
  PAW4D_CHECK(refined.rows() == f.vertices.rows(), "refined has {} rows, model {}", refined.rows(), f.vertices.rows());
  MatX3d off(refined.rows(), 3);
  for (int i = 0; i < refined.rows(); ++i) {
    const Mat3d A = VertexLinearPart(model, f, i);
    off.row(i) = A.fullPivLu().solve((refined.row(i) - f.vertices.row(i)).transpose()).transpose();
  }
  return off;
}

MatX3d PosedWithOffsets(const model::ArticulatedModel& model, const model::ModelParams& params, const MatX3d& offsets) {
  model::ModelParams p = params;
  p.offsets = offsets;
  return model::Forward(model, p).vertices;
}

ShapeResult RunShapeStage(const model::ArticulatedModel& model, const model::ModelParams& init, const MatX3d& reference,
                          const ShapeStageOptions& o) {
  o.Check();
  CheckReferenceGeometry(reference, "shape stage reference geometry");
  const auto t0 = std::chrono::steady_clock::now();
  const MatX3d target = SubsamplePoints(reference, o.max_points);
  const double keep = o.fit.keep;
  ShapeResult res;
  Json& rep = res.report;
  rep["reference_points"] = reference.rows();
  rep["used_points"] = target.rows();
  const MatX3d v_init = model::Forward(model, init).vertices;
  rep["chamfer_initial_m"] = TrimmedChamfer(v_init, target, keep);

  auto t = std::chrono::steady_clock::now();
  const RigidAlignment icp = AlignMultiStart(v_init, target, o.align_scale, o.icp_points, keep);
  const model::ModelParams aligned = ApplySimilarityToParams(model, init, icp.scale, icp.rotation, icp.translation);
  const std::vector<Mat3d> starts = geometry::CubeRotations();
  rep["alignment"] = {{"chosen_start", icp.best_start},
                      {"num_starts", starts.size()},
                      {"scale", icp.scale},
                      {"icp_residual_m", icp.residual},
                      {"chamfer_after_m", TrimmedChamfer(model::Forward(model, aligned).vertices, target, keep)},
                      {"seconds", Seconds(t)}};

  t = std::chrono::steady_clock::now();
  const ShapeFitResult fit = FitModelToPoints(model, aligned, target, o.fit);
  res.params = fit.params;
  res.betas = model::Forward(model, fit.params).betas;
  rep["model_fit"] = {{"chamfer_before_m", fit.chamfer_before}, {"chamfer_after_m", fit.chamfer_after},
                      {"iterations", fit.iterations}, {"scale", fit.params.scale}, {"seconds", Seconds(t)}};

  const model::ModelOutput f = model::Forward(model, fit.params);
  t = std::chrono::steady_clock::now();
  if (o.refine) {
    res.refined_vertices = ArapRefine(f.vertices, model.faces, target, o.arap);
    res.offsets = RestOffsetsFromPosed(model, f, res.refined_vertices);
  } else {
    res.refined_vertices = f.vertices;
    res.offsets = MatX3d::Zero(f.vertices.rows(), 3);
  }
  rep["arap"] = {{"enabled", o.refine},
                 {"chamfer_before_m", fit.chamfer_after},
                 {"chamfer_after_m", TrimmedChamfer(res.refined_vertices, target, keep)},
                 {"iterations", o.refine ? o.arap.iterations : 0},
                 {"max_offset_m", res.offsets.rows() ? res.offsets.rowwise().norm().maxCoeff() : 0.0},
                 {"seconds", Seconds(t)}};
  rep["trim_keep"] = keep;
  rep["seconds"] = Seconds(t0);
  LogInfo("shape stage: chamfer {:.4f} → aligned {:.4f} → fit {:.4f} → ARAP {:.4f} m (start {})",
          rep["chamfer_initial_m"].get<double>(), rep["alignment"]["chamfer_after_m"].get<double>(), fit.chamfer_after,
          rep["arap"]["chamfer_after_m"].get<double>(), icp.best_start);
  return res;
}

ShapeResult RunShapeStageOnDepth(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const cv::Mat& depth,
                                 const cv::Mat& mask, const Camera& camera, int stride, ShapeStageOptions options,
                                 const std::string& context) {
  options.Check();
  const MatX3d reference = BackProjectDepth(depth, mask, camera, stride);
  CheckReferenceGeometry(reference, context);
  options.align_scale = false;
  // A metric model on metric depth needs no free scale (its betas carry the size): with one
  // partial view a free scale drifts (the demo fox shrank to 0.77). Other units keep it free.
  if (model.units == "metres") options.fit.fit_scale = false;
  options.fit.use_view = options.arap.use_view = true;
  options.fit.view_center = options.arap.view_center = camera.center_in_world();
  model::ModelParams init = model::ModelParams::Zero(model);
  init.betas = betas;
  const MatX3d v0 = model::Forward(model, init).vertices;
  init.translation = (reference.colwise().mean() - v0.colwise().mean()).transpose();
  return RunShapeStage(model, init, reference, options);
}

void WriteShapeResult(const fs::path& dir, const ShapeResult& r) {
  fs::create_directories(dir);
  NpzArchive npz;
  npz["betas"] = NpyArray::FromDoubles(std::vector<double>(r.betas.data(), r.betas.data() + r.betas.size()),
                                       {static_cast<int64_t>(r.betas.size())});
  npz["offsets"] = NpyArray::FromMatrix(r.offsets);
  npz["scale"] = NpyArray::FromDoubles({r.params.scale}, {1});
  npz["pose"] = NpyArray::FromMatrix(r.params.pose);
  npz["translation"] = NpyArray::FromDoubles({r.params.translation.x(), r.params.translation.y(), r.params.translation.z()}, {3});
  WriteNpz(dir / "shape.npz", npz);
  Json rep = r.report;
  rep["format"] = kShapeReportFormat;
  rep["format_version"] = kShapeReportFormatVersion;
  WriteJson(dir / "shape_report.json", rep);
}

ShapeFile ReadShapeFile(const fs::path& path, const model::ArticulatedModel& model) {
  const fs::path file = fs::is_directory(path) ? path / "shape.npz" : path;
  const NpzArchive a = ReadNpz(file);
  auto get = [&](const char* key) -> const NpyArray& {
    auto it = a.find(key);
    if (it == a.end())
      throw FormatError(file.string(), fmt::format("missing array '{}'", key), "write it with `paw4d-recon shape`");
    return it->second;
  };
  ShapeFile out;
  const std::vector<double> b = get("betas").ToDoubles();
  if (static_cast<int>(b.size()) != model.num_betas())
    throw FormatError(file.string(), fmt::format("betas has {} values but the model has {} shape directions", b.size(), model.num_betas()),
                      "use the model the shape was fitted with (--model)");
  out.betas = Eigen::Map<const Eigen::VectorXd>(b.data(), b.size());
  const MatXd off = get("offsets").ToMatrix(file.string());
  if (off.rows() != model.num_vertices() || off.cols() != 3)
    throw FormatError(file.string(), fmt::format("offsets is {}x{} but the model has {} vertices", off.rows(), off.cols(), model.num_vertices()),
                      "use the model the shape was fitted with (--model)");
  out.offsets = off;
  const std::vector<double> scale = get("scale").ToDoubles();
  if (scale.size() != 1 || !(scale[0] > 0))
    throw FormatError(file.string(), "scale must hold one positive value", "re-run `paw4d-recon shape`");
  out.scale = scale[0];
  if (!out.betas.allFinite() || !out.offsets.allFinite() || !std::isfinite(out.scale))
    throw FormatError(file.string(), "non-finite betas or offsets", "re-run `paw4d-recon shape`");
  return out;
}

// ---- Option checks (ValueError naming the field) --------------------------------------------
void ShapeFitOptions::Check() const {
  RequireAtLeast("ShapeFitOptions.iterations", iterations, 0);
  RequireAtLeast("ShapeFitOptions.learning_rate", learning_rate, 0.0);
  RequireAtLeast("ShapeFitOptions.translation_rate", translation_rate, 0.0);
  RequireAtLeast("ShapeFitOptions.scale_rate", scale_rate, 0.0);
  Require(keep > 0 && keep <= 1, fmt::format("ShapeFitOptions.keep must be in (0, 1] (got {})", keep),
          "the kept fraction of the trimmed Chamfer");
  RequireAtLeast("ShapeFitOptions.beta_prior", beta_prior, 0.0);
  RequireAtLeast("ShapeFitOptions.pose_prior", pose_prior, 0.0);
  if (use_view) Require(view_center.allFinite(), "ShapeFitOptions.view_center must be finite with use_view");
}

void ArapOptions::Check() const {
  RequireAtLeast("ArapOptions.iterations", iterations, 0);
  RequirePositive("ArapOptions.data_weight", data_weight);
  // λ of the first level is data_weight / 2^(levels − 1): beyond 30 levels the integer shift overflows.
  RequireInRange("ArapOptions.data_weight_levels", data_weight_levels, 1, 30, "1 = constant λ");
  RequirePositive("ArapOptions.max_distance (metres)", max_distance);
  if (use_view) Require(view_center.allFinite(), "ArapOptions.view_center must be finite with use_view");
}

void ShapeStageOptions::Check() const {
  RequireAtLeast("ShapeStageOptions.max_points", max_points, 3);
  RequireAtLeast("ShapeStageOptions.icp_points", icp_points, 3);
  fit.Check();
  if (refine) arap.Check();
}

}  // namespace paw4d::recon
