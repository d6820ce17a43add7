#include "reconstruct/fitter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <optional>
#include <unordered_map>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/option_checks.h"
#include "reconstruct/depth_points.h"

namespace paw4d::recon {
namespace {


using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

// ---- Built-in frame terms ---------------------------------------------------------------
class DiceTerm : public FrameTerm {
 public:
  std::string name() const override { return "dice"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    return DiceLoss(c.render->silhouette, c.obs->mask, 1.0, w, g ? &g->silhouette : nullptr, &c.image_roi);
  }
};
class BoundaryRatioTerm : public FrameTerm {
 public:
  std::string name() const override { return "boundary_ratio"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.pred_edges)
      return BoundaryRatioLoss(*c.pred_edges, c.obs->mask_edges, c.config->boundary_beta, w, g ? &g->silhouette : nullptr);
    return BoundaryRatioLoss(c.render->silhouette, c.obs->mask_edges, c.render->width, c.render->height,
                             c.config->edge_eps, c.config->boundary_beta, w, g ? &g->silhouette : nullptr, &c.edge_roi);
  }
};
class BoundaryAlignTerm : public FrameTerm {
 public:
  std::string name() const override { return "boundary"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.pred_edges)
      return BoundaryAlignLoss(*c.pred_edges, c.obs->mask_edges, c.config->boundary_beta, w, g ? &g->silhouette : nullptr);
    return BoundaryAlignLoss(c.render->silhouette, c.obs->mask_edges, c.render->width, c.render->height,
                             c.config->edge_eps, c.config->boundary_beta, w, g ? &g->silhouette : nullptr, &c.edge_roi);
  }
};
class SurfaceDepthTerm : public FrameTerm {
 public:
  std::string name() const override { return "surface_depth"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.obs->depth.empty()) return 0.0;
    return SurfaceDepthLoss(c.render->depth, c.obs->depth, c.obs->mask_binary, c.config->depth_beta, w,
                            g ? &g->depth : nullptr, nullptr, &c.image_roi);
  }
};
class RootDepthTerm : public FrameTerm {
 public:
  std::string name() const override { return "root_depth"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.obs->depth.empty()) return 0.0;
    return RootDepthLoss(c.render->depth, c.obs->depth, c.obs->mask_binary, c.config->depth_beta, w,
                         g ? &g->depth : nullptr, &c.image_roi);
  }
};
// L_pts: every observed depth point of the frame (inside the mask, back-projected with the
// frame's camera) pulled towards the closest point of the posed model (depth_points.h).
// The observed points depend only on the frame's observation, so they are back-projected once
// per frame, at the frame's first evaluation, and kept with the frame's DepthPointsWorkspace.
class DepthPointsTerm : public FrameTerm {
 public:
  std::string name() const override { return "depth_points"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.input == nullptr || c.input->model == nullptr) return 0.0;
    FrameCache& frame = Frame(c);
    const ObservedDepthPoints& obs = frame.observed;
    if (obs.points.rows() == 0) return 0.0;
    DepthPointsErrorModel error;
    if (c.config->depth_points_frame_scale) error.log_scale = c.params->depth_log_scale;
    error.camera_centre = c.obs->camera.center_in_world();
    error.robust_k = c.config->depth_points_robust_k;
    // The robustifier's median residual: re-estimated by every evaluation with gradient (once
    // per epoch in the fit, as IRLS re-estimates its scale) and held by those without (the
    // finite-difference probes, the fit's last evaluation), so that the gradient is the exact
    // one of the loss that the probes evaluate.
    const bool new_median = g != nullptr || frame.robust_median < 0;
    if (error.robust_k > 0 && !new_median) error.robust_median = frame.robust_median;
    double median = 0;
    const double value = DepthPointsLoss(obs.points, obs.mean_depth, c.body->vertices, c.input->model->faces,
                                         c.config->depth_beta, error, w, g ? &g->vertices_world : nullptr,
                                         g ? &g->depth_log_scale : nullptr, &frame.workspace,
                                         error.robust_k > 0 && new_median ? &median : nullptr);
    if (error.robust_k > 0 && new_median) frame.robust_median = median;
    return value;
  }

 private:
  struct FrameCache {
    const FrameObservation* obs = nullptr;  // the observation `observed` comes from
    ObservedDepthPoints observed;
    DepthPointsWorkspace workspace;
    double robust_median = -1;  // m of the last evaluation with gradient (depth_points_robust_k > 0); -1 = none yet
  };
  // Frame c.frame's cache, made (or remade, for another observation) on first use. The lock
  // guards only the map: a frame's entry is used by the one thread that evaluates that frame
  // (SequenceObjective::Evaluate evaluates each frame once per call, the calls one at a time).
  FrameCache& Frame(const FrameContext& c) const {
    FrameCache* entry = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      std::unique_ptr<FrameCache>& slot = frames_[c.frame];
      if (!slot) slot = std::make_unique<FrameCache>();
      entry = slot.get();
    }
    if (entry->obs != c.obs) {
      entry->observed = BackProjectObservedDepth(c.obs->camera, c.obs->depth,
                                                 ErodedMask(c.obs->mask_binary, c.obs->camera.intrinsics,
                                                            c.config->depth_points_margin_px));
      entry->obs = c.obs;
      entry->robust_median = -1;
    }
    return *entry;
  }
  mutable std::mutex mutex_;
  mutable std::unordered_map<int, std::unique_ptr<FrameCache>> frames_;
};
class PosePriorTerm : public FrameTerm {
 public:
  std::string name() const override { return "pose_prior"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    return PoseMseLoss(c.params->pose, c.init->pose, w, g ? &g->pose : nullptr);
  }
};

// L_RSC: the sparse baked vertices visible in this frame are matched in a local foreground
// window (rsc.h FindMatches) and attracted to their soft targets; the value is in units of the
// window radius squared, so that it does not depend on the fitting resolution.
class RscTerm : public FrameTerm {
 public:
  std::string name() const override { return "rsc"; }
  double Evaluate(const FrameContext& c, double w, FrameGradient* g) const override {
    if (c.input == nullptr || !c.input->rsc) return 0.0;
    const RscInput& rsc = *c.input->rsc;
    const RenderBuffers& rb = *c.render;
    const MatX3d& vc = *c.vertices_in_camera;
    const int n = static_cast<int>(rsc.vertices.size());
    MatXd uv(n, 2);
    std::vector<bool> visible(n);
    for (int k = 0; k < n; ++k) {
      const int id = rsc.vertices[k];
      uv.row(k) = rb.projected.row(id);
      visible[k] = VertexVisible(uv.row(k).transpose(), vc(id, 2), rb.depth, rb.width, rb.height);
    }
    const auto matches = c.rsc_pixels
                             ? FindMatches(*c.rsc_pixels, uv, rsc.features, visible, rsc.options)
                             : FindMatches(rsc.frames[c.frame], rsc.masks[c.frame], uv, rsc.features, visible, rsc.options);
    const double inv_r2 = 1.0 / std::max(1.0, static_cast<double>(rsc.options.radius * rsc.options.radius));
    MatXd g_uv;
    const double loss = RscLoss(uv, matches, g ? &g_uv : nullptr) * inv_r2;
    if (g == nullptr) return loss;
    // Pinhole projection u = fx·x/z + cx, v = fy·y/z + cy; camera-frame gradient → world rows.
    const Intrinsics& K = c.obs->camera.intrinsics;
    const Mat3d r_cw = c.obs->camera.camera_from_world().linear();
    for (const RscMatch& m : matches) {
      const int id = rsc.vertices[m.vertex];
      const double x = vc(id, 0), y = vc(id, 1), z = vc(id, 2);
      const double gu = w * inv_r2 * g_uv(m.vertex, 0), gv = w * inv_r2 * g_uv(m.vertex, 1);
      const Vec3d d_cam(K.fx / z * gu, K.fy / z * gv, -(K.fx * x * gu + K.fy * y * gv) / (z * z));
      g->vertices_world.row(id) += (r_cw.transpose() * d_cam).transpose();
    }
    return loss;
  }
};

// ---- Built-in sequence terms ------------------------------------------------------------
class TemporalTranslationTerm : public SequenceTerm {
 public:
  std::string name() const override { return "temporal_translation"; }
  double Evaluate(const SequenceContext& c, double w, std::vector<FrameGradient>* g) const override {
    const auto& p = *c.params;
    MatXd x(p.size(), 3), grad = MatXd::Zero(p.size(), 3);
    for (size_t t = 0; t < p.size(); ++t) x.row(t) = p[t].translation.transpose();
    const double loss = SecondDifferenceLoss(x, w, g ? &grad : nullptr);
    if (g)
      for (size_t t = 0; t < p.size(); ++t) (*g)[t].translation += grad.row(t).transpose();
    return loss;
  }
};
class TemporalRotationTerm : public SequenceTerm {
 public:
  std::string name() const override { return "temporal_rotation"; }
  double Evaluate(const SequenceContext& c, double w, std::vector<FrameGradient>* g) const override {
    const auto& p = *c.params;
    MatX3d aa(p.size(), 3), grad = MatX3d::Zero(p.size(), 3);
    for (size_t t = 0; t < p.size(); ++t) aa.row(t) = p[t].pose.row(0);
    const double loss = RotationSecondDifferenceLoss(aa, w, g ? &grad : nullptr);
    if (g)
      for (size_t t = 0; t < p.size(); ++t) (*g)[t].pose.row(0) += grad.row(t);
    return loss;
  }
};
// Root-relative joints in the root's frame, Q_k = R_0ᵀ (J_k − J_0), R_0 = global orientation.
class TemporalJointsTerm : public SequenceTerm {
 public:
  std::string name() const override { return "temporal_joints"; }
  double Evaluate(const SequenceContext& c, double w, std::vector<FrameGradient>* g) const override {
    const auto& bodies = *c.bodies;
    const auto& p = *c.params;
    const int t_count = static_cast<int>(bodies.size());
    if (t_count < 3) return 0.0;
    const int nj = static_cast<int>(bodies[0].joints.rows());
    std::vector<Mat3d> r(t_count), dr(3 * t_count);
    MatXd q(t_count, 3 * nj);
    for (int t = 0; t < t_count; ++t) {
      model::AxisAngleToMatrixJacobian(p[t].pose.row(0).transpose(), &r[t], &dr[3 * t]);
      for (int k = 0; k < nj; ++k) {
        const Vec3d d = (bodies[t].joints.row(k) - bodies[t].joints.row(0)).transpose();
        q.block(t, 3 * k, 1, 3) = (r[t].transpose() * d).transpose();
      }
    }
    MatXd gq = MatXd::Zero(t_count, 3 * nj);
    const double loss = SecondDifferenceLoss(q, w / nj, g ? &gq : nullptr);
    if (g) {
      for (int t = 0; t < t_count; ++t) {
        Mat3d g_r = Mat3d::Zero();
        for (int k = 1; k < nj; ++k) {
          const Vec3d gk = gq.block(t, 3 * k, 1, 3).transpose();
          const Vec3d d = (bodies[t].joints.row(k) - bodies[t].joints.row(0)).transpose();
          const Vec3d gj = r[t] * gk;  // dL/dJ_k
          (*g)[t].joints_world.row(k) += gj.transpose();
          (*g)[t].joints_world.row(0) -= gj.transpose();
          g_r += d * gk.transpose();   // Q = Rᵀd: dL/dR_ji = d_j g_i
        }
        for (int cc = 0; cc < 3; ++cc) (*g)[t].pose(0, cc) += g_r.cwiseProduct(dr[3 * t + cc]).sum();
      }
    }
    return loss / nj;
  }
};

}  // namespace

// ---- Observations ----------------------------------------------------------------------
std::vector<uint8_t> ErodedMask(const std::vector<uint8_t>& mask, const Intrinsics& k, int margin) {
  if (margin <= 0) return mask;
  const cv::Mat in(k.height, k.width, CV_8U, const_cast<uint8_t*>(mask.data()));
  cv::Mat out;
  cv::erode(in, out, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin + 1, 2 * margin + 1)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  return std::vector<uint8_t>(out.data, out.data + mask.size());
}

void PrepareObservation(FrameObservation* obs, double edge_eps, const std::string& context) {
  const int w = obs->camera.intrinsics.width, h = obs->camera.intrinsics.height;
  const size_t npix = static_cast<size_t>(w) * h;
  if (obs->mask.size() != npix)
    throw ValueError(context, fmt::format("mask has {} pixels but the camera is {}x{}", obs->mask.size(), w, h),
                     "masks and cameras must describe the same images");
  if (!obs->depth.empty() && obs->depth.size() != npix)
    throw ValueError(context, fmt::format("depth has {} pixels but the camera is {}x{}", obs->depth.size(), w, h),
                     "depth maps and cameras must describe the same images");
  obs->mask_binary.assign(npix, 0);
  int64_t n = 0;
  for (size_t q = 0; q < npix; ++q)
    if (obs->mask[q] > 0.5) obs->mask_binary[q] = 1, ++n;
  if (n == 0) throw ValueError(context, "the foreground mask is empty", "check the masks (0 = background, 255 = animal)");
  obs->mask_edges = SobelMagnitude(obs->mask, w, h, edge_eps);
  PixelRect r;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      if (obs->mask_edges[static_cast<size_t>(v) * w + u] > 0) r = r.Union(PixelRect{u, v, u, v});
  obs->mask_edge_rect = r.Grown(1, w, h);
  PixelRect m;
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      const size_t q = static_cast<size_t>(v) * w + u;
      // Mask or depth not exactly 0, NaN included: a corrupt observation must still reach the
      // terms, so that the fit reports the divergence.
      if (!(obs->mask[q] == 0) || (!obs->depth.empty() && !(obs->depth[q] == 0))) m = m.Union(PixelRect{u, v, u, v});
    }
  obs->mask_rect = m;
}

const std::vector<TermInfo>& BuiltinTerms() {
  static const std::vector<TermInfo> terms = {
      {"dice", "app", 1.0, "L_dice = 1 - 2<A,M>/(|A|+|M|+1): soft silhouette overlap"},
      {"boundary_ratio", "app", 0.1, "L_per = rho(|E(A)|/|E(M)| - 1): total Sobel edge magnitude ratio"},
      {"boundary", "app", 0.2, "L_bound = sum rho(E(A)-E(M)) / |E(M)|: local Sobel edge alignment"},
      {"surface_depth", "depth", 20.0, "L_surf: rho of relative rendered-vs-observed depth on the foreground"},
      {"root_depth", "depth", 5.0, "L_root: rho of relative mean rendered vs mean observed foreground depth"},
      {"depth_points", "depth", 120.0, "L_pts: rho of each observed depth point's distance to the posed model's faces / mean depth"},
      {"rsc", "rsc", 0.0, "L_RSC: visible baked vertices attracted to their soft semantic matches (px^2 / radius^2)"},
      {"pose_prior", "pose", 0.05, "L_pose = MSE(theta, theta_init) over joints 1..J-1 (rad^2)"},
      {"temporal_translation", "temp", 200.0, "second differences of world translation (m^2 per frame)"},
      {"temporal_rotation", "temp", 20.0, "second differences of the global rotation matrices"},
      {"temporal_joints", "temp", 20.0, "second differences of root-relative joints in the root frame"},
      {"shape_prior", "shape", 0.01, "|beta - beta_init|^2 / B, only with fit_shape"},
      {"offsets_lap", "shape", 100.0, "sum |L D|^2: uniform-Laplacian smoothness of the fitted rest-frame offsets' change D (model units^2), only with fit_offsets"},
      {"offsets_l2", "shape", 1.0, "sum |D|^2: magnitude of the fitted rest-frame offsets' change D (model units^2), only with fit_offsets"},
      {"depth_scale_spread", "depth_model", 10.0, "(1/T) sum (a_t - mean a)^2: L_pts's per-frame log depth scales towards their shared value, only with depth_points_frame_scale"},
      {"depth_scale_mean", "depth_model", 1000.0, "(mean a)^2: the shared log depth scale towards the calibrated scale 1, only with depth_points_frame_scale"},
  };
  return terms;
}

std::vector<std::string> LogTermNames(const FitConfig& config) {
  std::vector<std::string> names = MakeTerms(config).Names();
  if (config.fit_shape && config.Weight("shape_prior") > 0) names.push_back("shape_prior");
  if (config.fit_offsets)
    for (const char* term : {"offsets_lap", "offsets_l2"})
      if (config.Weight(term) > 0) names.push_back(term);
  if (config.depth_points_frame_scale)
    for (const char* term : {"depth_scale_spread", "depth_scale_mean"})
      if (config.Weight(term) > 0) names.push_back(term);
  return names;
}

namespace {
const char* SoftUnionName(SoftRasterOptions::Union u) {
  return u == SoftRasterOptions::Union::kNearest ? "nearest" : "product";
}
SoftRasterOptions::Union ParseSoftUnion(const std::string& name, const std::string& file) {
  if (name == "nearest") return SoftRasterOptions::Union::kNearest;
  if (name == "product") return SoftRasterOptions::Union::kProduct;
  throw FormatError(file, fmt::format("soft_union must be \"nearest\" or \"product\" (got \"{}\")", name),
                    "see docs/reconstruction.md, \"Soft union\"");
}
}  // namespace

FitConfig FitConfig::Default() {
  FitConfig c;
  for (const auto& t : BuiltinTerms()) c.weights[t.name] = t.default_weight;
  return c;
}

double FitConfig::Weight(const std::string& term) const {
  auto it = weights.find(term);
  return it == weights.end() ? 0.0 : it->second;
}

Json FitConfig::ToJson() const {
  Json j;
  Json w = Json::object();
  for (const auto& t : BuiltinTerms()) w[t.name] = Weight(t.name);
  for (const auto& [k, v] : weights)
    if (!w.contains(k)) w[k] = v;
  j["weights"] = w;
  j["iterations"] = iterations;
  j["rigid_iterations"] = rigid_iterations;
  j["lr_translation"] = lr_translation;
  j["lr_rotation"] = lr_rotation;
  j["lr_pose"] = lr_pose;
  j["lr_betas"] = lr_betas;
  j["adam_beta1"] = adam_beta1;
  j["adam_beta2"] = adam_beta2;
  j["lr_final_fraction"] = lr_final_fraction;
  j["sigma_start_px2"] = sigma_start_px2;
  j["sigma_end_px2"] = sigma_end_px2;
  j["sigma_iterations"] = sigma_iterations;
  j["patience"] = patience;
  j["rel_tol"] = rel_tol;
  j["edge_eps"] = edge_eps;
  j["boundary_beta"] = boundary_beta;
  j["depth_beta"] = depth_beta;
  j["depth_points_margin_px"] = depth_points_margin_px;
  j["depth_points_frame_scale"] = depth_points_frame_scale;
  j["depth_points_robust_k"] = depth_points_robust_k;
  j["lr_depth_scale"] = lr_depth_scale;
  j["temporal_ramp_iterations"] = temporal_ramp_iterations;
  j["fit_shape"] = fit_shape;
  j["fit_offsets"] = fit_offsets;
  j["offsets_start_iteration"] = offsets_start_iteration;
  j["lr_offsets"] = lr_offsets;
  j["cull_backfaces"] = cull_backfaces;
  j["soft_union"] = SoftUnionName(soft_union);
  j["log_every"] = log_every;
  return j;
}

void FitConfig::MergeJson(const Json& j, const std::string& file) {
  if (!j.is_object()) throw FormatError(file, "the fit configuration must be a JSON object", "see docs/reconstruction.md");
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& key = it.key();
    try {
      if (key == "weights") {
        if (!it->is_object()) throw FormatError(file, "\"weights\" must be an object of term: weight", "");
        for (auto w = it->begin(); w != it->end(); ++w) {
          const bool known = std::any_of(BuiltinTerms().begin(), BuiltinTerms().end(),
                                         [&](const TermInfo& t) { return t.name == w.key(); });
          if (!known) {
            std::string names;
            for (const auto& t : BuiltinTerms()) names += (names.empty() ? "" : ", ") + t.name;
            throw FormatError(file, fmt::format("unknown loss term \"{}\"", w.key()), "known terms: " + names);
          }
          const double value = w->get<double>();
          if (!std::isfinite(value) || value < 0)
            throw FormatError(file, fmt::format("weight of \"{}\" must be finite and >= 0, got {}", w.key(), value), "");
          weights[w.key()] = value;
        }
      } else if (key == "iterations") iterations = it->get<int>();
      else if (key == "rigid_iterations") rigid_iterations = it->get<int>();
      else if (key == "lr_translation") lr_translation = it->get<double>();
      else if (key == "lr_rotation") lr_rotation = it->get<double>();
      else if (key == "lr_pose") lr_pose = it->get<double>();
      else if (key == "lr_betas") lr_betas = it->get<double>();
      else if (key == "adam_beta1") adam_beta1 = it->get<double>();
      else if (key == "adam_beta2") adam_beta2 = it->get<double>();
      else if (key == "lr_final_fraction") lr_final_fraction = it->get<double>();
      else if (key == "sigma_start_px2") sigma_start_px2 = it->get<double>();
      else if (key == "sigma_end_px2") sigma_end_px2 = it->get<double>();
      else if (key == "sigma_iterations") sigma_iterations = it->get<int>();
      else if (key == "patience") patience = it->get<int>();
      else if (key == "rel_tol") rel_tol = it->get<double>();
      else if (key == "edge_eps") edge_eps = it->get<double>();
      else if (key == "boundary_beta") boundary_beta = it->get<double>();
      else if (key == "depth_beta") depth_beta = it->get<double>();
      else if (key == "depth_points_margin_px") depth_points_margin_px = it->get<int>();
      else if (key == "depth_points_frame_scale") depth_points_frame_scale = it->get<bool>();
      else if (key == "depth_points_robust_k") depth_points_robust_k = it->get<double>();
      else if (key == "lr_depth_scale") lr_depth_scale = it->get<double>();
      else if (key == "fit_shape") fit_shape = it->get<bool>();
      else if (key == "fit_offsets") fit_offsets = it->get<bool>();
      else if (key == "offsets_start_iteration") offsets_start_iteration = it->get<int>();
      else if (key == "lr_offsets") lr_offsets = it->get<double>();
      else if (key == "temporal_ramp_iterations") temporal_ramp_iterations = it->get<int>();
      else if (key == "cull_backfaces") cull_backfaces = it->get<bool>();
      else if (key == "soft_union") soft_union = ParseSoftUnion(it->get<std::string>(), file);
      else if (key == "log_every") log_every = it->get<int>();
      else
        throw FormatError(file, fmt::format("unknown fit configuration key \"{}\"", key),
                          "see docs/reconstruction.md for the keys");
    } catch (const nlohmann::json::exception& e) {
      throw FormatError(file, fmt::format("wrong type for \"{}\": {}", key, e.what()), "");
    }
  }
  try {
    Check();
  } catch (const ValueError& e) {
    throw FormatError(file, e.problem(), e.hint().empty() ? "see docs/reconstruction.md for the keys" : e.hint());
  }
}

void FrameGradient::Reset(int num_pixels, int num_vertices, int num_joints) {
  auto clear = [&](Image* image) {
    if (image->size() != static_cast<size_t>(num_pixels) || width <= 0) {
      image->assign(num_pixels, 0.0);
      return;
    }
    for (int v = written.v0; v <= written.v1; ++v) {
      auto row = image->begin() + static_cast<ptrdiff_t>(v) * width;
      std::fill(row + written.u0, row + written.u1 + 1, 0.0);
    }
  };
  clear(&silhouette);
  clear(&depth);
  written = PixelRect();
  vertices_world.setZero(num_vertices, 3);
  joints_world.setZero(num_joints, 3);
  pose.setZero(num_joints, 3);
  translation.setZero();
  depth_log_scale = 0;
}

std::vector<std::string> TermSet::Names() const {
  std::vector<std::string> names;
  for (const auto& [t, w] : frame_terms) names.push_back(t->name());
  for (const auto& [t, w] : sequence_terms) names.push_back(t->name());
  return names;
}

TermSet MakeTerms(const FitConfig& config) {
  TermSet set;
  auto add_frame = [&](std::unique_ptr<FrameTerm> term) {
    const double w = config.Weight(term->name());
    if (w > 0) set.frame_terms.emplace_back(std::move(term), w);
  };
  auto add_seq = [&](std::unique_ptr<SequenceTerm> term) {
    const double w = config.Weight(term->name());
    if (w > 0) set.sequence_terms.emplace_back(std::move(term), w);
  };
  add_frame(std::make_unique<DiceTerm>());
  add_frame(std::make_unique<BoundaryRatioTerm>());
  add_frame(std::make_unique<BoundaryAlignTerm>());
  add_frame(std::make_unique<SurfaceDepthTerm>());
  add_frame(std::make_unique<RootDepthTerm>());
  add_frame(std::make_unique<DepthPointsTerm>());
  add_frame(std::make_unique<RscTerm>());
  add_frame(std::make_unique<PosePriorTerm>());
  add_seq(std::make_unique<TemporalTranslationTerm>());
  add_seq(std::make_unique<TemporalRotationTerm>());
  add_seq(std::make_unique<TemporalJointsTerm>());
  return set;
}

model::ModelOutput PoseModel(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, double scale,
                             const FrameParams& params, const MatX3d& offsets) {
  model::ModelParams mp;
  mp.offsets = offsets;
  mp.betas = betas;
  mp.pose = params.pose;
  mp.translation = params.translation;
  mp.scale = scale;
  return model::Forward(model, mp);
}

double MaskIoU(const std::vector<uint8_t>& pred, const std::vector<uint8_t>& obs, const ImageRoi* roi) {
  int64_t inter = 0, uni = 0;
  auto count = [&](size_t q) {
    const bool a = pred[q] != 0, b = obs[q] != 0;
    inter += a && b;
    uni += a || b;
  };
  if (roi == nullptr) {
    for (size_t q = 0; q < pred.size(); ++q) count(q);
  } else {
    for (int v = roi->rect.v0; v <= roi->rect.v1; ++v)
      for (int u = roi->rect.u0; u <= roi->rect.u1; ++u) count(static_cast<size_t>(v) * roi->width + u);
  }
  return uni == 0 ? 1.0 : static_cast<double>(inter) / uni;
}

// ---- Objective ---------------------------------------------------------------------------
namespace {
void CheckRscInput(const RscInput& rsc, const SequenceFitInput& input) {
  rsc.options.Check();
  const size_t t_count = input.frames.size();
  if (rsc.frames.size() != t_count || rsc.masks.size() != t_count)
    throw ValueError("RSC input", fmt::format("{} descriptor images and {} masks for {} frames", rsc.frames.size(), rsc.masks.size(), t_count),
                     "compute one descriptor per frame");
  if (rsc.features.rows() != static_cast<Eigen::Index>(rsc.vertices.size()))
    throw ValueError("RSC input", fmt::format("{} features for {} vertices", rsc.features.rows(), rsc.vertices.size()), "");
  for (int id : rsc.vertices)
    if (id < 0 || id >= input.model->num_vertices())
      throw ValueError("RSC input", fmt::format("vertex {} outside the model's {}", id, input.model->num_vertices()), "");
  for (size_t t = 0; t < t_count; ++t) {
    const Intrinsics& k = input.frames[t].camera.intrinsics;
    if (rsc.frames[t].channels != rsc.features.cols() || rsc.frames[t].width != k.width || rsc.frames[t].height != k.height ||
        rsc.masks[t].cols != k.width || rsc.masks[t].rows != k.height)
      throw ValueError("RSC input", fmt::format("frame {}: descriptor {}x{}x{} / mask {}x{} do not match the {}x{} fit and {} feature channels", t,
                                                rsc.frames[t].width, rsc.frames[t].height, rsc.frames[t].channels, rsc.masks[t].cols,
                                                rsc.masks[t].rows, k.width, k.height, rsc.features.cols()),
                       "compute the descriptors at the fitting resolution");
  }
}
}  // namespace

SequenceObjective::SequenceObjective(const SequenceFitInput& input, const FitConfig& config)
    : input_(input), config_(config), terms_(MakeTerms(config)) {
  PAW4D_CHECK(input.model != nullptr, "no model");
  if (input.frames.empty()) throw ValueError("", "the sequence has no frames", "");
  if (input.init.size() != input.frames.size())
    throw ValueError("", fmt::format("{} initial poses for {} frames", input.init.size(), input.frames.size()), "");
  if (input.rsc) CheckRscInput(*input.rsc, input);
  term_names_ = LogTermNames(config);
  fit_offsets_ = config.fit_offsets;
  fit_depth_scale_ = config.depth_points_frame_scale;
  if (fit_offsets_) {
    const int nv = input.model->num_vertices();
    if (input.offsets.size() > 0 && input.offsets.rows() != nv)
      throw ValueError("", fmt::format("offsets have {} rows but the model has {} vertices", input.offsets.rows(), nv),
                       "use offsets fitted for this model");
    laplacian_ = UniformLaplacian(nv, input.model->faces);
    offsets_grads_.resize(input.frames.size());
  }
  SoftRasterOptions ro;
  ro.sigma_px2 = config.sigma_end_px2;
  ro.cull_backfaces = config.cull_backfaces;
  ro.soft_union = config.soft_union;
  for (const auto& f : input.frames) renderers_.push_back(std::make_unique<SoftRenderer>(f.camera.intrinsics, input.model->faces, ro));
  renders_.resize(input.frames.size());
  if (input.rsc && config.Weight("rsc") > 0)
    for (size_t t = 0; t < input.rsc->frames.size(); ++t)
      rsc_pixels_.push_back(MakeMatchablePixels(input.rsc->frames[t], input.rsc->masks[t]));
  for (const auto& [term, weight] : terms_.frame_terms)
    if (term->name() == "boundary" || term->name() == "boundary_ratio") uses_edges_ = true;
  bodies_.resize(input.frames.size());
  vertices_in_camera_.resize(input.frames.size());
  grads_.resize(input.frames.size());
  if (uses_edges_) pred_edges_.resize(input.frames.size());
}

SequenceObjective::~SequenceObjective() = default;

void SequenceObjective::set_sigma_px2(double sigma) {
  for (auto& r : renderers_) r->set_sigma_px2(sigma);
}

Evaluation SequenceObjective::Evaluate(const std::vector<FrameParams>& params, const Eigen::VectorXd& betas,
                                       bool with_gradient, StageTimes* times, const MatX3d* offsets) {
  const model::ArticulatedModel& model = *input_.model;
  const int t_count = static_cast<int>(params.size());
  const int nv = model.num_vertices(), nj = model.num_joints();
  PAW4D_CHECK(t_count == static_cast<int>(renders_.size()), "{} frame parameters for {} frames", t_count, renders_.size());
  std::vector<model::ModelOutput>& bodies = bodies_;
  std::vector<MatX3d>& vcam = vertices_in_camera_;
  std::vector<FrameGradient>& grads = grads_;
  const size_t nft = terms_.frame_terms.size(), nst = terms_.sequence_terms.size();
  std::vector<std::vector<double>> frame_values(t_count, std::vector<double>(nft, 0.0));
  std::vector<double> ious(t_count, 0.0);
  std::vector<StageTimes> ftimes(t_count);
  const double inv_t = 1.0 / t_count;

  tbb::parallel_for(tbb::blocked_range<int>(0, t_count, 1), [&](const tbb::blocked_range<int>& range) {
    for (int t = range.begin(); t < range.end(); ++t) {
      const FrameObservation& obs = input_.frames[t];
      auto t0 = Clock::now();
      bodies[t] = PoseModel(model, betas, input_.scale, params[t], offsets ? *offsets : input_.offsets);
      const Isometry3d cw = obs.camera.camera_from_world();
      vcam[t] = (bodies[t].vertices * cw.linear().transpose()).rowwise() + cw.translation().transpose();
      auto t1 = Clock::now();
      renderers_[t]->Render(vcam[t], &renders_[t]);
      auto t2 = Clock::now();
      const int npix = renders_[t].width * renders_[t].height;
      FrameGradient& g = grads[t];
      g.Reset(with_gradient ? npix : 0, nv, nj);
      FrameContext ctx;
      ctx.frame = t;
      ctx.obs = &obs;
      ctx.render = &renders_[t];
      ctx.body = &bodies[t];
      ctx.vertices_in_camera = &vcam[t];
      ctx.params = &params[t];
      ctx.init = &input_.init[t];
      ctx.config = &config_;
      ctx.input = &input_;
      const RenderBuffers& rb = renders_[t];
      ctx.edge_roi = rb.band_rect.Grown(1, rb.width, rb.height).Union(obs.mask_edge_rect);
      ctx.image_roi = ImageRoi{rb.width, rb.cover_rect.Union(rb.band_rect).Union(obs.mask_rect)};
      if (with_gradient) {
        g.width = rb.width;
        g.written = ctx.image_roi.rect.Union(ctx.edge_roi.Grown(1, rb.width, rb.height));
      }
      if (!rsc_pixels_.empty()) ctx.rsc_pixels = &rsc_pixels_[t];
      if (uses_edges_) {
        // E(A) on the spans near the soft band and the observed edges (A is 0/1 elsewhere).
        pred_edges_[t].Compute(rb.silhouette, rb.width, rb.height, ctx.edge_roi, config_.edge_eps, &rb.band,
                               &obs.mask_edges);
        ctx.pred_edges = &pred_edges_[t];
      }
      for (size_t k = 0; k < nft; ++k)
        frame_values[t][k] =
            terms_.frame_terms[k].first->Evaluate(ctx, terms_.frame_terms[k].second * inv_t, with_gradient ? &g : nullptr);
      ious[t] = MaskIoU(rb.coverage, obs.mask_binary, &ctx.image_roi);
      auto t3 = Clock::now();
      if (with_gradient) {
        MatX3d gcam;
        renderers_[t]->Backward(vcam[t], renders_[t], g.silhouette, g.depth, &gcam);
        g.vertices_world += gcam * cw.linear();
      }
      auto t4 = Clock::now();
      ftimes[t].lbs_forward = Seconds(t0, t1);
      ftimes[t].render_forward = Seconds(t1, t2);
      ftimes[t].losses = Seconds(t2, t3);
      ftimes[t].render_backward = Seconds(t3, t4);
    }
  });

  Evaluation ev;
  ev.terms.assign(term_names_.size(), 0.0);
  for (int t = 0; t < t_count; ++t)
    for (size_t k = 0; k < nft; ++k) ev.terms[k] += frame_values[t][k] * inv_t;
  SequenceContext sctx{&bodies, &params, &config_};
  for (size_t k = 0; k < nst; ++k)
    ev.terms[nft + k] = terms_.sequence_terms[k].first->Evaluate(sctx, sequence_factor_ * terms_.sequence_terms[k].second,
                                                                 with_gradient ? &grads : nullptr);
  for (size_t k = 0; k < nft; ++k) ev.total += terms_.frame_terms[k].second * ev.terms[k];
  for (size_t k = 0; k < nst; ++k) ev.total += sequence_factor_ * terms_.sequence_terms[k].second * ev.terms[nft + k];
  const bool shape_term = config_.fit_shape && config_.Weight("shape_prior") > 0;
  Eigen::VectorXd betas_init = input_.betas;
  if (betas_init.size() < betas.size()) betas_init.conservativeResizeLike(Eigen::VectorXd::Zero(betas.size()));
  size_t shape_column = nft + nst;  // the shape terms' log columns follow the frame and sequence terms
  if (shape_term) {
    const double b = std::max<Eigen::Index>(1, betas.size());
    const double v = (betas - betas_init).squaredNorm() / b;
    ev.terms[shape_column++] = v;
    ev.total += config_.Weight("shape_prior") * v;
  }
  // Offsets' regularisers on their change from the input's (zero for none).
  MatX3d offsets_change;
  if (fit_offsets_) {
    if (with_gradient) ev.grad_offsets = MatX3d::Zero(nv, 3);
    offsets_change = offsets ? *offsets : MatX3d::Zero(nv, 3);
    if (input_.offsets.size() > 0) offsets_change -= input_.offsets;
    const double w_lap = config_.Weight("offsets_lap"), w_l2 = config_.Weight("offsets_l2");
    MatX3d* g_off = with_gradient ? &ev.grad_offsets : nullptr;
    if (w_lap > 0) {
      ev.terms[shape_column] = OffsetsLaplacianLoss(laplacian_, offsets_change, w_lap, g_off);
      ev.total += w_lap * ev.terms[shape_column++];
    }
    if (w_l2 > 0) {
      ev.terms[shape_column] = OffsetsMagnitudeLoss(offsets_change, w_l2, g_off);
      ev.total += w_l2 * ev.terms[shape_column++];
    }
  }
  // The per-frame log depth scales a_t: depth_scale_spread = (1/T) Σ_t (a_t − ā)² pulls them
  // towards their shared value ā, depth_scale_mean = ā² pulls ā towards the calibrated 0.
  const double w_spread = fit_depth_scale_ ? config_.Weight("depth_scale_spread") : 0.0;
  const double w_mean = fit_depth_scale_ ? config_.Weight("depth_scale_mean") : 0.0;
  double shared_log_scale = 0;  // ā
  for (const FrameParams& p : params) shared_log_scale += p.depth_log_scale * inv_t;
  if (w_spread > 0) {
    double v = 0;
    for (const FrameParams& p : params) v += (p.depth_log_scale - shared_log_scale) * (p.depth_log_scale - shared_log_scale) * inv_t;
    ev.terms[shape_column++] = v;
    ev.total += w_spread * v;
  }
  if (w_mean > 0) {
    ev.terms[shape_column++] = shared_log_scale * shared_log_scale;
    ev.total += w_mean * shared_log_scale * shared_log_scale;
  }
  for (double iou : ious) ev.mean_iou += iou * inv_t;

  if (with_gradient) {
    ev.grad.resize(t_count);
    std::vector<Eigen::VectorXd> gb(t_count);
    tbb::parallel_for(tbb::blocked_range<int>(0, t_count, 1), [&](const tbb::blocked_range<int>& range) {
      for (int t = range.begin(); t < range.end(); ++t) {
        auto t0 = Clock::now();
        const model::ModelGradient mg = model::Backward(model, bodies[t], grads[t].vertices_world, grads[t].joints_world);
        ev.grad[t].pose = mg.pose + grads[t].pose;
        ev.grad[t].translation = mg.translation + grads[t].translation;
        // d/da_t of the spread: (2/T)(a_t − ā) (the deviations sum to 0); of the mean: (2/T) ā.
        ev.grad[t].depth_log_scale =
            fit_depth_scale_ ? grads[t].depth_log_scale + 2.0 * inv_t * (w_spread * (params[t].depth_log_scale - shared_log_scale) +
                                                                         w_mean * shared_log_scale)
                             : 0.0;
        gb[t] = mg.betas;
        if (fit_offsets_) {
          offsets_grads_[t].setZero(nv, 3);
          AccumulateOffsetsGradient(model, bodies[t], grads[t].vertices_world, &offsets_grads_[t]);
        }
        ftimes[t].lbs_backward = Seconds(t0, Clock::now());
      }
    });
    ev.grad_betas = Eigen::VectorXd::Zero(betas.size());
    for (int t = 0; t < t_count; ++t) ev.grad_betas += gb[t].head(betas.size());
    if (shape_term) ev.grad_betas += config_.Weight("shape_prior") * 2.0 * (betas - betas_init) / std::max<Eigen::Index>(1, betas.size());
    if (fit_offsets_)
      for (int t = 0; t < t_count; ++t) ev.grad_offsets += offsets_grads_[t];  // frame order: the same sum for any thread count
  }
  if (times)
    for (const auto& ft : ftimes) {
      times->lbs_forward += ft.lbs_forward;
      times->render_forward += ft.render_forward;
      times->losses += ft.losses;
      times->render_backward += ft.render_backward;
      times->lbs_backward += ft.lbs_backward;
    }
  return ev;
}

// ---- Log --------------------------------------------------------------------------------
std::string FormatLogHeader(const std::vector<std::string>& names) {
  std::string s = fmt::format("{:>5} {:>12}", "iter", "total");
  for (const auto& n : names) s += fmt::format(" {:>12}", n.substr(0, 12));
  s += fmt::format(" {:>7} {:>7} {:>8}", "iou", "sigma", "time_s");
  return s;
}

std::string FormatLogRow(const IterationLog& r) {
  std::string s = fmt::format("{:>5} {:>12.5e}", r.iteration, r.total);
  for (double v : r.terms) s += fmt::format(" {:>12.4e}", v);
  s += fmt::format(" {:>7.4f} {:>7.3f} {:>8.3f}", r.mean_iou, r.sigma_px2, r.seconds);
  return s;
}

// ---- Fit --------------------------------------------------------------------------------
SequenceFitResult FitSequence(const SequenceFitInput& input, const FitConfig& config,
                              const std::function<void(const std::string&)>& log_row) {
  config.Check();
  const auto start = Clock::now();
  SequenceObjective objective(input, config);
  const model::ArticulatedModel& model = *input.model;
  const int t_count = static_cast<int>(input.frames.size());
  const int nj = model.num_joints();
  SequenceFitResult result;
  result.term_names = objective.term_names();
  result.params = input.init;
  for (auto& p : result.params)
    if (p.pose.rows() == 0) p.pose = MatX3d::Zero(nj, 3);
  for (const auto& p : result.params)
    if (p.pose.rows() != nj)
      throw ValueError("", fmt::format("initial pose has {} joints, the model {}", p.pose.rows(), nj), "");
  Eigen::VectorXd betas = Eigen::VectorXd::Zero(model.num_betas());
  betas.head(std::min<Eigen::Index>(input.betas.size(), betas.size())) =
      input.betas.head(std::min<Eigen::Index>(input.betas.size(), betas.size()));

  // fit_offsets: the shared rest-frame offsets, from the input's (or zero).
  const int nv = model.num_vertices();
  MatX3d offsets = input.offsets;
  if (config.fit_offsets && offsets.size() == 0) offsets = MatX3d::Zero(nv, 3);
  const MatX3d* fitted_offsets = config.fit_offsets ? &offsets : nullptr;

  // Flat parameter layout per frame: pose (3J), translation (3); then betas; then the offsets (3V);
  // then the per-frame log depth scales (T).
  const int per_frame = 3 * nj + 3;
  const int offsets_base = per_frame * t_count + static_cast<int>(betas.size());
  const int depth_scale_base = offsets_base + (config.fit_offsets ? 3 * nv : 0);
  const bool fit_depth_scale = config.depth_points_frame_scale;
  const int nparams = depth_scale_base + (fit_depth_scale ? t_count : 0);
  Eigen::VectorXd m = Eigen::VectorXd::Zero(nparams), v = Eigen::VectorXd::Zero(nparams);
  std::vector<int> step_count(nparams, 0);

  auto sigma_at = [&](int it) {
    if (config.sigma_iterations <= 0) return config.sigma_end_px2;
    const double a = std::min(1.0, static_cast<double>(it) / config.sigma_iterations);
    return config.sigma_start_px2 * std::pow(config.sigma_end_px2 / config.sigma_start_px2, a);
  };
  auto lr_factor = [&](int it) {
    if (config.iterations <= 1) return 1.0;
    const double a = static_cast<double>(it) / (config.iterations - 1);
    return config.lr_final_fraction + (1 - config.lr_final_fraction) * 0.5 * (1 + std::cos(std::numbers::pi * a));
  };
  auto finite_params = [&](const std::vector<FrameParams>& ps) {
    for (const auto& p : ps)
      if (!p.pose.allFinite() || !p.translation.allFinite() || !std::isfinite(p.depth_log_scale)) return false;
    return offsets.allFinite();
  };

  auto temporal_factor = [&](int it) {
    if (config.temporal_ramp_iterations <= 0) return 1.0;
    return std::clamp(static_cast<double>(it - config.rigid_iterations) / config.temporal_ramp_iterations, 0.0, 1.0);
  };
  // The early stop compares losses only once nothing more is switched on: σ final, the temporal
  // ramp done, and (fit_offsets) the offsets `patience` epochs into their fit. Adam's first steps
  // move every offset with a gradient by about its step size, which raises the smoothness term
  // before the data terms gain: compared with the loss at their start (zero change), a fit with
  // offsets_lap 1000 stopped 30 epochs later and returned the offsets unmoved.
  const int settle = std::max({config.sigma_iterations, config.rigid_iterations,
                               config.rigid_iterations + std::max(0, config.temporal_ramp_iterations),
                               config.fit_offsets ? config.offsets_start_iteration + config.patience : 0});
  double best = std::numeric_limits<double>::infinity();
  int best_it = -1;
  std::vector<FrameParams> best_params;
  Eigen::VectorXd best_betas;
  MatX3d best_offsets;
  result.stop_reason = "max_iterations";
  int it = 0;
  Evaluation ev;
  for (; it <= config.iterations; ++it) {
    const auto it_start = Clock::now();
    const double sigma = sigma_at(it);
    objective.set_sigma_px2(sigma);
    objective.set_sequence_weight_factor(temporal_factor(it));
    if (!finite_params(result.params)) {
      result.diverged = true;
      result.stop_reason = fmt::format("diverged: non-finite parameters at iteration {}", it);
      break;
    }
    const bool last = it == config.iterations;
    ev = objective.Evaluate(result.params, betas, !last, &result.times, fitted_offsets);
    IterationLog row;
    row.iteration = it;
    row.total = ev.total;
    row.terms = ev.terms;
    row.sigma_px2 = sigma;
    row.mean_iou = ev.mean_iou;
    if (it == 0) result.initial = row;
    if (!std::isfinite(ev.total) || !finite_params(result.params)) {
      result.diverged = true;
      result.stop_reason = fmt::format("diverged: non-finite loss or parameters at iteration {}", it);
      result.final = row;
      break;
    }
    // Early stopping on the loss at the final σ, after the rigid stage.
    if (it >= settle) {
      if (ev.total < best - config.rel_tol * std::abs(best) || best_it < 0) {
        best = ev.total;
        best_it = it;
        best_params = result.params;
        best_betas = betas;
        best_offsets = offsets;
      } else if (it - best_it >= config.patience) {
        result.stop_reason = fmt::format("converged: no relative gain > {:g} in {} iterations", config.rel_tol,
                                         config.patience);
        row.seconds = Seconds(it_start, Clock::now());
        result.final = row;
        result.log.push_back(row);
        if (log_row) log_row(FormatLogRow(row));
        break;
      }
    }
    if (last) {
      row.seconds = Seconds(it_start, Clock::now());
      result.final = row;
      if (config.log_every > 0 || it == 0) {
        result.log.push_back(row);
        if (log_row) log_row(FormatLogRow(row));
      }
      break;
    }
    // Adam step.
    const bool rigid = it < config.rigid_iterations;
    const double lf = lr_factor(it);
    auto adam = [&](int idx, double grad, double lr) -> double {
      m[idx] = config.adam_beta1 * m[idx] + (1 - config.adam_beta1) * grad;
      v[idx] = config.adam_beta2 * v[idx] + (1 - config.adam_beta2) * grad * grad;
      const int n = ++step_count[idx];
      const double mh = m[idx] / (1 - std::pow(config.adam_beta1, n));
      const double vh = v[idx] / (1 - std::pow(config.adam_beta2, n));
      return -lr * mh / (std::sqrt(vh) + config.adam_eps);
    };
    for (int t = 0; t < t_count; ++t) {
      FrameParams& p = result.params[t];
      const FrameParams& g = ev.grad[t];
      const int base = t * per_frame;
      for (int k = 0; k < nj; ++k) {
        if (rigid && k > 0) continue;
        const double lr = (k == 0 ? config.lr_rotation : config.lr_pose) * lf;
        for (int c = 0; c < 3; ++c) p.pose(k, c) += adam(base + 3 * k + c, g.pose(k, c), lr);
      }
      for (int c = 0; c < 3; ++c) p.translation[c] += adam(base + 3 * nj + c, g.translation[c], config.lr_translation * lf);
    }
    // The rigid stage moves only the root (R_g, t), the shape waits like the articulated pose: a
    // β step against a placement that is still off (heading, distance) resizes the animal to fit
    // the wrong place.
    if (config.fit_shape && !rigid)
      for (int b = 0; b < betas.size(); ++b) betas[b] += adam(per_frame * t_count + b, ev.grad_betas[b], config.lr_betas * lf);
    // The offsets wait until the silhouette is sharp (σ small) and the pose settled: earlier,
    // they would absorb what the pose and β still have to move.
    if (config.fit_offsets && !rigid && it >= config.offsets_start_iteration)
      for (int i = 0; i < nv; ++i)
        for (int c = 0; c < 3; ++c)
          offsets(i, c) += adam(offsets_base + 3 * i + c, ev.grad_offsets(i, c), config.lr_offsets * lf);
    // The depth scales wait for the rigid stage like the shape: until the root is placed, the
    // points' distances say more about the placement than about the depth's error.
    if (fit_depth_scale && !rigid)
      for (int t = 0; t < t_count; ++t)
        result.params[t].depth_log_scale +=
            adam(depth_scale_base + t, ev.grad[t].depth_log_scale, config.lr_depth_scale * lf);
    row.seconds = Seconds(it_start, Clock::now());
    if (it == 0 || (config.log_every > 0 && it % config.log_every == 0)) {
      result.log.push_back(row);
      if (log_row) log_row(FormatLogRow(row));
    }
  }
  result.iterations = it;
  if (!result.diverged && best_it >= 0 && best < result.final.total) {
    result.params = best_params;
    betas = best_betas;
    offsets = best_offsets;
    // Re-evaluate the kept parameters so that `final` describes what is returned.
    objective.set_sigma_px2(config.sigma_end_px2);
    objective.set_sequence_weight_factor(1.0);
    const Evaluation e = objective.Evaluate(result.params, betas, false, nullptr, fitted_offsets);
    result.final.total = e.total;
    result.final.terms = e.terms;
    result.final.mean_iou = e.mean_iou;
    result.final.iteration = best_it;
  }
  result.betas = betas;
  result.offsets = offsets;
  result.seconds = Seconds(start, Clock::now());
  return result;
}

// ---- Configuration check (ValueError naming the key of docs/reconstruction.md) --------------
void FitConfig::Check() const {
  for (const auto& [term, weight] : weights) RequireAtLeast("weights." + term, weight, 0.0, "0 = the term is off");
  RequireAtLeast("iterations", iterations, 0);
  RequireAtLeast("rigid_iterations", rigid_iterations, 0);
  RequireAtLeast("lr_translation", lr_translation, 0.0);
  RequireAtLeast("lr_rotation", lr_rotation, 0.0);
  RequireAtLeast("lr_pose", lr_pose, 0.0);
  RequireAtLeast("lr_betas", lr_betas, 0.0);
  RequireAtLeast("lr_offsets", lr_offsets, 0.0);
  RequireAtLeast("offsets_start_iteration", offsets_start_iteration, 0);
  Require(adam_beta1 >= 0 && adam_beta1 < 1, fmt::format("adam_beta1 must be in [0, 1) (got {})", adam_beta1));
  Require(adam_beta2 >= 0 && adam_beta2 < 1, fmt::format("adam_beta2 must be in [0, 1) (got {})", adam_beta2));
  RequirePositive("adam_eps", adam_eps);
  RequireInRange("lr_final_fraction", lr_final_fraction, 0.0, 1.0);
  RequirePositive("sigma_start_px2", sigma_start_px2);
  RequirePositive("sigma_end_px2", sigma_end_px2);
  RequireAtLeast("sigma_iterations", sigma_iterations, 0);
  RequireAtLeast("patience", patience, 1);
  RequireAtLeast("rel_tol", rel_tol, 0.0);
  RequirePositive("edge_eps", edge_eps);
  RequirePositive("boundary_beta", boundary_beta);
  RequirePositive("depth_beta", depth_beta);
  if (depth_points_margin_px < 0 || depth_points_margin_px > 64)
    throw ValueError("", fmt::format("depth_points_margin_px must be in [0, 64] pixels (got {})", depth_points_margin_px),
                     "");
  RequireAtLeast("lr_depth_scale", lr_depth_scale, 0.0);
  if (!(depth_points_robust_k == 0 || (std::isfinite(depth_points_robust_k) && depth_points_robust_k >= 1)))
    throw ValueError("", fmt::format("depth_points_robust_k must be 0 (off) or a finite number >= 1 (got {})", depth_points_robust_k),
                     "it is the multiple of the frame's median L_pts residual at which a point weighs half; 3 is a usual choice");
  RequireAtLeast("temporal_ramp_iterations", temporal_ramp_iterations, 0);
  RequireAtLeast("log_every", log_every, 0, "0 = no log rows");
}

}  // namespace paw4d::recon
