#include "reconstruct/fitter.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <tuple>

#include "core/errors.h"
#include "core/raster.h"
#include "reconstruct/reference_stage.h"
#include "reconstruct/rsc.h"
#include "model/model.h"
#include "tests/analytic_silhouette.h"
#include "tests/reconstruct/test_model.h"

namespace paw4d::recon {
namespace {

const model::ArticulatedModel& Model() {
  static const model::ArticulatedModel m = testing::ToyQuadruped();
  return m;
}

// A walking-ish ground-truth motion: the animal moves along x with a slight turn.
std::vector<FrameParams> TruthMotion(int frames) {
  const int nj = Model().num_joints();
  std::vector<FrameParams> p(frames);
  for (int t = 0; t < frames; ++t) {
    p[t].pose = MatX3d::Zero(nj, 3);
    p[t].pose(0, 2) = 0.3 + 0.05 * t;             // yaw (world z)
    p[t].pose(testing::kToyHead, 1) = 0.25;       // head down a little
    p[t].pose(testing::kToyLegLF, 1) = 0.3 * std::sin(0.8 * t);
    p[t].pose(testing::kToyLegRH, 1) = -0.3 * std::sin(0.8 * t);
    p[t].pose(testing::kToyTail, 1) = -0.4;
    p[t].translation = Vec3d(0.04 * t, 0.01 * t, 0.0);
  }
  return p;
}

// Vertex colours of the toy (BGR in [0, 1]): one colour per part, stripes along the legs and
// the body so that a descriptor can localise along them.
MatXd ToyColours() {
  const model::ArticulatedModel& m = Model();
  const double part_colours[7][3] = {{0.5, 0.5, 0.5}, {0.9, 0.9, 0.9}, {0.9, 0.2, 0.1}, {0.1, 0.2, 0.9},
                                     {0.2, 0.8, 0.2}, {0.1, 0.8, 0.9}, {0.3, 0.3, 0.6}};
  MatXd c(m.num_vertices(), 3);
  for (int i = 0; i < m.num_vertices(); ++i) {
    int part = 0;
    for (model::SparseRowMat::InnerIterator it(m.weights, i); it; ++it) part = static_cast<int>(it.col());
    const Vec3d v = m.v_template.row(i).transpose();
    const double stripe = 0.65 + 0.35 * std::cos(40.0 * (part == 0 ? v.x() : v.z()));
    for (int ch = 0; ch < 3; ++ch) c(i, ch) = part_colours[part][ch] * stripe;
  }
  return c;
}

// Observations rendered with the core rasteriser (an independent implementation). `side_view`:
// a camera looking along +y at the body height, where left and right legs overlap; `rgb`
// (optional) receives 8-bit BGR renders of ToyColours over grey.
std::vector<FrameObservation> RenderTruth(const std::vector<FrameParams>& truth, int size, bool side_view = false,
                                          std::vector<cv::Mat>* rgb = nullptr) {
  std::vector<FrameObservation> obs;
  const Intrinsics k = Intrinsics::FromFocal(1.2 * size, size, size);
  for (size_t t = 0; t < truth.size(); ++t) {
    const model::ModelOutput body = PoseModel(Model(), Eigen::VectorXd(), 1.0, truth[t]);
    const Vec3d centre(0.04 * t, 0, 0.35);
    const Camera cam = side_view ? LookAt(centre + Vec3d(0, -2.6, 0.1), centre, k)
                                 : LookAt(Vec3d(0.3 + 0.04 * t, -2.6, 1.1), centre, k);
    RasterResult r;
    obs.push_back(testing::RasterObservation(cam, body.vertices, Model().faces, size, &r));
    if (rgb) {
      const cv::Mat colour = InterpolateVertexAttribute(r, Model().faces, ToyColours());
      cv::Mat img(size, size, CV_8UC3, cv::Scalar(128, 128, 128));
      for (int v = 0; v < size; ++v)
        for (int u = 0; u < size; ++u)
          if (r.face_id.at<int32_t>(v, u) >= 0) {
            const cv::Vec3f c = colour.at<cv::Vec3f>(v, u);
            img.at<cv::Vec3b>(v, u) = cv::Vec3b(cv::saturate_cast<uint8_t>(255 * c[0]), cv::saturate_cast<uint8_t>(255 * c[1]),
                                                cv::saturate_cast<uint8_t>(255 * c[2]));
          }
      rgb->push_back(img);
    }
  }
  return obs;
}

// L_RSC inputs of rendered frames, features baked from `bake_frame` with the model at `pose`.
// `baked` (optional) replaces the baking.
std::shared_ptr<RscInput> ToyRscInput(const std::vector<FrameObservation>& obs, const std::vector<cv::Mat>& rgb,
                                      int bake_frame, const FrameParams& pose, int radius,
                                      const FeatureBaker::Result* baked_features = nullptr) {
  auto rsc = std::make_shared<RscInput>();
  for (size_t t = 0; t < obs.size(); ++t) {
    const Intrinsics& k = obs[t].camera.intrinsics;
    cv::Mat m(k.height, k.width, CV_8U);
    for (int q = 0; q < k.width * k.height; ++q) m.data[q] = obs[t].mask_binary[q] ? 255 : 0;
    rsc->frames.push_back(ComputeDenseDescriptor(rgb[t], m));
    rsc->masks.push_back(m);
  }
  FeatureBaker baker(Model().num_vertices(), rsc->frames[0].channels);
  baker.AddRenderedView(rsc->frames[bake_frame], obs[bake_frame].camera,
                        PoseModel(Model(), Eigen::VectorXd(), 1.0, pose).vertices, Model().faces);
  FeatureBaker::Result baked = baked_features ? *baked_features : baker.Finish(300);
  rsc->vertices = baked.vertices;
  rsc->features = baked.features;
  rsc->options.radius = radius;
  return rsc;
}

// The whole chain (LBS → camera → soft rasteriser → every loss term → back) against central
// finite differences at a state whose motion is *not* linear in time: the second differences of
// translation, global rotation and joints are nonzero, so the temporal terms have nonzero
// gradients (with a linear motion they vanish on both sides and a sign error would pass).
//
// Tolerances (derived, not measured): everything is float64. A central difference with step
// h = 1e-6 has truncation error ≈ h²/6 |L‴| and rounding error ≈ ε_mach |L| / h, both ≲ 1e-9
// here. What remains is the soft silhouette's cut-off: D̃ = max(0, (D − ε)/(1 − ε)) has a slope
// jump of ≈ ε · 2r/σ ≈ 3.5e-4 per pixel of edge motion (ε = 1e-4, σ = 3 px², r ≈ 5.3 px) where a
// (pixel, face) pair crosses it, and about one pair crosses inside [x − h, x + h] per probe
// (~1e4 band pairs spread over r). Against a gradient summed over the ~150-pixel contour that is
// ≈ 2e-6 relative per crossing, so 1e-4 allows tens of crossings; a wrong sign, a missing
// factor 2 or a dropped chain-rule term is off by ≥ 50 %. A probe counts only when
// |dL/dx| ≥ kMinGradient (1e-4: far above the rounding floor, far below the 1e-2 … 1 of the
// terms here) and no pixel centre changed triangle between the two evaluations (hard face-id
// changes are not differentiable). Below kMinGradient both sides must be ≈ 0 (a term must not
// have a gradient where it has no effect, e.g. the pose prior wrt translation).
struct ChainCheck {
  int significant = 0;  // probes with |finite difference| ≥ kMinGradient, compared relatively
  int offsets_significant = 0;  // of which offset coordinates
  int skipped = 0;      // probes where a pixel centre crossed a hard edge
  double worst_relative_error = 0;
};
constexpr double kChainRelTol = 1e-4, kChainAbsTol = 1e-9, kMinGradient = 1e-4;

// A state off the truth by offsets that grow quadratically in time (nonzero second
// differences of translation, yaw, roll and the head), plus the truth's own non-linear legs.
std::vector<FrameParams> CurvedPerturbation(const std::vector<FrameParams>& truth) {
  std::vector<FrameParams> p = truth;
  for (size_t t = 0; t < p.size(); ++t) {
    const double tt = static_cast<double>(t * t);
    p[t].translation += Vec3d(0.03, -0.02, 0.02) + tt * Vec3d(0.012, -0.008, 0.01);
    p[t].pose(0, 2) += 0.08 + 0.03 * tt;
    p[t].pose(0, 0) += 0.02 * tt;
    p[t].pose(testing::kToyHead, 1) += 0.1 + 0.04 * tt;
  }
  return p;
}

// The toy's joints all hang from the root, so its root-relative joints never move and
// temporal_joints would be identically 0. For the chain check the tail hangs from the head
// instead (same mesh and rest pose): head rotations then move the tail joint.
const model::ArticulatedModel& ChainedModel() {
  static const model::ArticulatedModel m = [] {
    model::ArticulatedModel c = testing::ToyQuadruped();
    c.parents[testing::kToyTail] = testing::kToyHead;
    c.Validate("toy quadruped, tail on the head");
    return c;
  }();
  return m;
}

// A smooth rest-frame offset field (model units): `amplitude` × a product of sines of the rest
// coordinates, different per axis (`phase` varies it).
MatX3d SmoothOffsets(double amplitude, double phase) {
  const MatX3d& v = Model().v_template;
  MatX3d o(v.rows(), 3);
  for (int i = 0; i < v.rows(); ++i)
    for (int c = 0; c < 3; ++c)
      o(i, c) = amplitude * std::sin(3.0 * v(i, 0) + phase + c) * std::cos(2.0 * v(i, 2) - phase * c);
  return o;
}

// With config.fit_offsets the state also has fitted offsets (a smooth field away from the input's
// offsets, another smooth field, so that the regularisers' change D is not 0), and the probes
// include offset coordinates of the vertices with the largest analytic gradient of each axis
// (contour vertices: the others have none from the silhouette) and a few fixed ones.
ChainCheck CheckChain(const FitConfig& config) {
  const auto truth = TruthMotion(3);
  SequenceFitInput in;
  in.model = &ChainedModel();  // observations rendered with the toy: any state can be probed
  std::vector<cv::Mat> rgb;
  in.frames = RenderTruth(truth, 64, false, &rgb);
  in.init = truth;
  in.betas = Eigen::VectorXd::Constant(Model().num_betas(), 0.1);  // the shape prior's target
  in.rsc = ToyRscInput(in.frames, rgb, 0, truth[0], 6);
  std::vector<FrameParams> p = CurvedPerturbation(truth);
  // Per-frame depth scales away from 1 and from their mean (the regularisers' zeros). L_pts's
  // closest point is searched around each point's nearest vertex, which jumps where the nearest
  // vertex changes: the values are ones where no point of the 3 frames crosses such a switch
  // within ±h (at a_1 = 0.015 one does, and the difference quotient of a_1 is off by the jump / 2h).
  if (config.depth_points_frame_scale)
    for (int t = 0; t < 3; ++t) p[t].depth_log_scale = 0.005 * t * t + 0.02 * t - 0.015;
  const Eigen::VectorXd betas = Eigen::VectorXd::Constant(Model().num_betas(), 0.4);
  const bool offsets_on = config.fit_offsets;
  if (offsets_on) in.offsets = SmoothOffsets(0.003, 0.3);
  const MatX3d offsets = SmoothOffsets(0.006, 1.1);
  const MatX3d* fitted = offsets_on ? &offsets : nullptr;
  SequenceObjective obj(in, config);
  obj.set_sigma_px2(3.0);
  const Evaluation ev = obj.Evaluate(p, betas, true, nullptr, fitted);
  EXPECT_TRUE(std::isfinite(ev.total));
  // Loss at a probed state; `same` is cleared when a frame's face ids differ from those at p.
  std::vector<std::vector<int32_t>> ids_at_p;
  for (int t = 0; t < 3; ++t) ids_at_p.push_back(obj.last_render(t).face_id);
  MatX3d probed_offsets = offsets;  // the offsets of the state loss_at evaluates
  auto loss_at = [&](const std::vector<FrameParams>& q, const Eigen::VectorXd& b, bool* same) {
    const double l = obj.Evaluate(q, b, false, nullptr, offsets_on ? &probed_offsets : nullptr).total;
    for (int t = 0; t < 3; ++t) *same = *same && ids_at_p[t] == obj.last_render(t).face_id;
    return l;
  };
  struct Probe {
    int frame, row, col;  // row -1 = translation, -2 = betas (col = coefficient), -3 = offsets (frame = vertex), -4 = a_t
  };
  std::vector<Probe> probes = {{0, -2, 0}};
  if (offsets_on) {
    for (int c = 0; c < 3; ++c) {
      Eigen::Index top = 0;
      ev.grad_offsets.col(c).cwiseAbs().maxCoeff(&top);
      probes.push_back({static_cast<int>(top), -3, c});
    }
    for (int vertex : {0, 200, 500, 900}) probes.push_back({vertex, -3, 1});
  }
  for (int t = 0; t < 3; ++t)
    for (int c = 0; c < 3; ++c) probes.push_back({t, -1, c}), probes.push_back({t, 0, c});
  for (int t = 0; t < 3; ++t)
    for (int joint : {testing::kToyHead, testing::kToyLegLF, testing::kToyTail}) probes.push_back({t, joint, 1});
  if (config.depth_points_frame_scale)
    for (int t = 0; t < 3; ++t) probes.push_back({t, -4, 0});
  ChainCheck result;
  for (const Probe& pr : probes) {
    const double h = 1e-6;
    auto qp = p, qm = p;
    Eigen::VectorXd bp = betas, bm = betas;
    auto coordinate = [&](std::vector<FrameParams>& q, Eigen::VectorXd& b) -> double& {
      if (pr.row == -2) return b[pr.col];
      if (pr.row == -4) return q[pr.frame].depth_log_scale;
      return pr.row == -1 ? q[pr.frame].translation[pr.col] : q[pr.frame].pose(pr.row, pr.col);
    };
    double fd = 0;
    bool same = true;
    if (pr.row == -3) {
      probed_offsets(pr.frame, pr.col) = offsets(pr.frame, pr.col) + h;
      const double lp = loss_at(p, betas, &same);
      probed_offsets(pr.frame, pr.col) = offsets(pr.frame, pr.col) - h;
      const double lm = loss_at(p, betas, &same);
      probed_offsets(pr.frame, pr.col) = offsets(pr.frame, pr.col);
      fd = (lp - lm) / (2 * h);
    } else {
      coordinate(qp, bp) += h;
      coordinate(qm, bm) -= h;
      fd = (loss_at(qp, bp, &same) - loss_at(qm, bm, &same)) / (2 * h);
    }
    if (!same) {
      ++result.skipped;
      continue;
    }
    const double an = pr.row == -4   ? ev.grad[pr.frame].depth_log_scale
                      : pr.row == -3 ? ev.grad_offsets(pr.frame, pr.col)
                      : pr.row == -2 ? ev.grad_betas[pr.col]
                      : pr.row == -1 ? ev.grad[pr.frame].translation[pr.col]
                                     : ev.grad[pr.frame].pose(pr.row, pr.col);
    SCOPED_TRACE(::testing::Message() << "frame " << pr.frame << " row " << pr.row << " col " << pr.col);
    if (std::abs(fd) < kMinGradient) {
      EXPECT_LT(std::abs(an), kMinGradient) << "finite difference " << fd;
      continue;
    }
    EXPECT_NEAR(an, fd, kChainRelTol * std::abs(fd) + kChainAbsTol);
    result.worst_relative_error = std::max(result.worst_relative_error, std::abs(an - fd) / std::abs(fd));
    ++result.significant;
    if (pr.row == -3) ++result.offsets_significant;
  }
  return result;
}

TEST(FitterTest, ChainGradientMatchesFiniteDifferences) {
  FitConfig without_offsets = FitConfig::Default();
  without_offsets.fit_offsets = false;
  const ChainCheck c = CheckChain(without_offsets);
  std::printf("all terms: %d probes compared, %d skipped, worst relative error %.2e\n", c.significant, c.skipped,
              c.worst_relative_error);
  EXPECT_GE(c.significant, 20) << c.skipped << " probes crossed a hard edge";
  FitConfig with_offsets = FitConfig::Default();
  with_offsets.fit_offsets = true;
  const ChainCheck o = CheckChain(with_offsets);
  std::printf("all terms, fitted offsets: %d probes compared, %d skipped, worst relative error %.2e\n", o.significant,
              o.skipped, o.worst_relative_error);
  EXPECT_GE(o.significant, 25) << o.skipped << " probes crossed a hard edge";
  // L_pts's depth-error model: per-frame depth scales (probed) and the robustifier.
  FitConfig depth_model = FitConfig::Default();
  depth_model.depth_points_frame_scale = true;
  depth_model.depth_points_robust_k = 3;
  const ChainCheck d = CheckChain(depth_model);
  std::printf("all terms, depth scales and robustifier: %d probes compared, %d skipped, worst relative error %.2e\n",
              d.significant, d.skipped, d.worst_relative_error);
  EXPECT_GE(d.significant, 28) << d.skipped << " probes crossed a hard edge";
}

// Every term alone: each must have a clearly nonzero gradient on several probed coordinates
// (3 frames × translation / root / joints, the betas, and the fitted offsets), each matching the
// finite difference. Every term runs with fitted offsets, so that the chain to the offsets is
// checked for each (the offsets' own regularisers depend on nothing else).
TEST(FitterTest, ChainGradientOfEachTermMatchesFiniteDifferences) {
  for (const auto& term : BuiltinTerms()) {
    FitConfig c = FitConfig::Default();
    c.fit_offsets = true;
    c.depth_points_frame_scale = true;  // every term is probed along the depth scales a_t too
    for (auto& [k, w] : c.weights) w = k == term.name ? 1.0 : 0.0;
    SCOPED_TRACE(term.name);
    const ChainCheck r = CheckChain(c);
    std::printf("%s: %d probes compared, %d skipped, worst relative error %.2e\n", term.name.c_str(), r.significant,
                r.skipped, r.worst_relative_error);
    // The shape prior depends on the betas only (one probe); every other term on ≥ 3 coordinates.
    EXPECT_GE(r.significant, term.name == "shape_prior" ? 1 : 3) << r.skipped << " probes crossed a hard edge";
    // Every term of the posed surface reaches the offsets (≥ 2 of the probed offset coordinates);
    // the pose prior, the temporal terms (the offsets move no joint) and β's prior do not.
    const bool on_surface = term.group == "app" || term.group == "depth" || term.group == "rsc" || term.name.rfind("offsets_", 0) == 0;
    if (on_surface) {
      EXPECT_GE(r.offsets_significant, 2);
    } else {
      EXPECT_EQ(r.offsets_significant, 0);
    }
  }
}

// Observations that do not come from a rasteriser: the toy in its rest pose moved by
// `translation` is the union of its parts' ellipsoids, so each pixel's mask and planar depth follow
// from the closed-form ray / ellipsoid intersection (tests/analytic_silhouette.h) at the pixel
// centre. The toy camera of RenderTruth (focal 1.2 × size, about 2.7 m away).
std::vector<FrameObservation> AnalyticToyObservations(const std::vector<Vec3d>& translations, int size) {
  std::vector<FrameObservation> obs;
  const Intrinsics k = Intrinsics::FromFocal(1.2 * size, size, size);
  for (size_t t = 0; t < translations.size(); ++t) {
    std::vector<::paw4d::testing::Ellipsoid> parts;
    for (const testing::ToyPart& p : testing::ToyParts()) parts.push_back({p.centre + translations[t], p.radii});
    const Camera cam = LookAt(Vec3d(0.3 + 0.04 * t, -2.6, 1.1), Vec3d(0.04 * t, 0, 0.35), k);
    FrameObservation o;
    o.camera = cam;
    o.mask.assign(size * size, 0.0);
    o.depth.assign(size * size, 0.0);
    for (int v = 0; v < size; ++v)
      for (int u = 0; u < size; ++u) {
        double nearest = 0;
        for (const auto& el : parts) {
          const double depth = ::paw4d::testing::EllipsoidDepth(cam, u, v, el);
          if (depth > 0 && (nearest == 0 || depth < nearest)) nearest = depth;
        }
        if (nearest > 0) {
          o.mask[v * size + u] = 1.0;
          o.depth[v * size + u] = nearest;
        }
      }
    PrepareObservation(&o, 1e-2, "frame");
    obs.push_back(std::move(o));
  }
  return obs;
}

// The fit against masks and depth from that independent route recovers the translation to within
// one pixel's footprint at the animal (2.72 m / 153.6 px = 1.8 cm at 128 px), from 8 cm and 10°.
TEST(FitterTest, FitToAnalyticSilhouettesRecoversTheTranslation) {
  const int frames = 3, size = 128;
  std::vector<Vec3d> translations;
  std::vector<FrameParams> truth(frames);
  for (int t = 0; t < frames; ++t) {
    translations.push_back(Vec3d(0.04 * t, 0.01 * t, 0.0));
    truth[t].pose = MatX3d::Zero(Model().num_joints(), 3);
    truth[t].translation = translations[t];
  }
  SequenceFitInput in;
  in.model = &Model();
  in.frames = AnalyticToyObservations(translations, size);
  in.init = truth;
  for (int t = 0; t < frames; ++t) {
    in.init[t].translation += Vec3d(0.06, -0.05, 0.03);
    in.init[t].pose(0, 2) += 0.17;
  }
  FitConfig config = FitConfig::Default();
  config.iterations = 150;
  config.rigid_iterations = 30;
  config.sigma_iterations = 80;
  config.log_every = 0;
  const SequenceFitResult r = FitSequence(in, config);
  EXPECT_FALSE(r.diverged) << r.stop_reason;
  const double pixel_at_animal = Vec3d(0.3, -2.6, 1.1 - 0.35).norm() / (1.2 * size);
  for (int t = 0; t < frames; ++t) {
    const double err = (r.params[t].translation - truth[t].translation).norm();
    EXPECT_GT((in.init[t].translation - truth[t].translation).norm(), 4 * pixel_at_animal);  // a real recovery
    std::printf("frame %d: translation error %.4f m (one pixel %.4f m), IoU %.3f\n", t, err, pixel_at_animal,
                r.final.mean_iou);
    EXPECT_LT(err, pixel_at_animal) << "frame " << t;
  }
  EXPECT_GT(r.final.mean_iou, 0.9);
}

TEST(FitterTest, SyntheticFitConvergesAndRecoversTranslation) {
  const int frames = 4;
  const auto truth = TruthMotion(frames);
  SequenceFitInput in;
  in.model = &Model();
  in.frames = RenderTruth(truth, 128);
  // Perturbed initialisation: 8 cm, 10° of heading, and a wrong head.
  in.init = truth;
  for (int t = 0; t < frames; ++t) {
    in.init[t].translation += Vec3d(0.06, -0.05, 0.03);
    in.init[t].pose(0, 2) += 0.17;
    in.init[t].pose(testing::kToyHead, 1) -= 0.2;
  }
  FitConfig config = FitConfig::Default();
  config.iterations = 150;
  config.rigid_iterations = 30;
  config.sigma_iterations = 80;
  config.weights["pose_prior"] = 0.0;  // the initial pose is deliberately wrong
  config.log_every = 10;
  if (const char* extra = std::getenv("RECON_TEST_CONFIG")) config.MergeJson(Json::parse(extra), "env");
  std::printf("%s\n", FormatLogHeader(FitConfig().weights.empty() ? MakeTerms(config).Names() : MakeTerms(config).Names()).c_str());
  const SequenceFitResult r = FitSequence(in, config, [](const std::string& row) { std::printf("%s\n", row.c_str()); });
  std::printf("%s, %d iterations, %.2f s; lbs %.2f render %.2f losses %.2f render_bwd %.2f lbs_bwd %.2f\n", r.stop_reason.c_str(), r.iterations, r.seconds,
              r.times.lbs_forward, r.times.render_forward, r.times.losses, r.times.render_backward, r.times.lbs_backward);
  {
    SequenceObjective obj(in, config);
    obj.set_sigma_px2(config.sigma_end_px2);
    const Evaluation et = obj.Evaluate(truth, Eigen::VectorXd::Zero(1), false);
    std::printf("at truth: total %.5e iou %.4f terms", et.total, et.mean_iou);
    for (double x : et.terms) std::printf(" %.4e", x);
    std::printf("\n");
  }
  EXPECT_FALSE(r.diverged) << r.stop_reason;
  EXPECT_LT(r.initial.mean_iou, 0.8);
  EXPECT_GT(r.final.mean_iou, 0.9) << "initial IoU " << r.initial.mean_iou;
  EXPECT_LT(r.final.total, r.initial.total);
  for (int t = 0; t < frames; ++t) {
    std::printf("frame %d dt %.3f %.3f %.3f yaw %.3f head %.3f lf %.3f rh %.3f tail %.3f lr %.3f\n", t,
      r.params[t].translation.x()-truth[t].translation.x(), r.params[t].translation.y()-truth[t].translation.y(), r.params[t].translation.z()-truth[t].translation.z(),
      r.params[t].pose(0,2)-truth[t].pose(0,2), r.params[t].pose(1,1)-truth[t].pose(1,1), r.params[t].pose(2,1)-truth[t].pose(2,1), r.params[t].pose(5,1)-truth[t].pose(5,1), r.params[t].pose(6,1)-truth[t].pose(6,1), (r.params[t].pose.row(0)-truth[t].pose.row(0)).norm());
  }
  for (int t = 0; t < frames; ++t) {
    const double err0 = (in.init[t].translation - truth[t].translation).norm();
    const double err = (r.params[t].translation - truth[t].translation).norm();
    EXPECT_LT(err, 0.03) << "frame " << t << " initial error " << err0;
  }
}

// Seen from the side, the left and right legs overlap: a fit whose legs are swapped has nearly
// the silhouette of the truth, so without depth the silhouette terms keep the swap (a local
// minimum, paper "Robust Semantic Correspondence"); the differently coloured legs let L_RSC pull
// them back. Features baked on frame 0 at the true pose (`from_mesh` false: the built-in path),
// or from 8 renders of a coloured "reference mesh" (the true frame-0 shape under an unknown
// similarity, colours linear RGB as the priors store them) transferred by nearest neighbour.
struct LegSwapResult {
  double initial, without, with, iou_without, iou_with;
  size_t baked;
};
LegSwapResult FitSwappedLegs(bool from_mesh) {
  const int frames = 4;
  const int nj = Model().num_joints();
  std::vector<FrameParams> truth(frames);
  for (int t = 0; t < frames; ++t) {
    truth[t].pose = MatX3d::Zero(nj, 3);
    truth[t].pose(testing::kToyLegLF, 1) = 0.2 + 0.03 * t;
    truth[t].pose(testing::kToyLegRF, 1) = -0.2 - 0.03 * t;
    truth[t].translation = Vec3d(0.04 * t, 0, 0);
  }
  std::vector<cv::Mat> rgb;
  SequenceFitInput in;
  in.model = &Model();
  in.frames = RenderTruth(truth, 128, true, &rgb);
  in.init = truth;
  for (auto& p : in.init) std::swap(p.pose(testing::kToyLegLF, 1), p.pose(testing::kToyLegRF, 1));
  auto leg_error = [&](const std::vector<FrameParams>& params) {  // worst front-leg angle error (rad)
    double e = 0;
    for (int t = 0; t < frames; ++t)
      for (int leg : {testing::kToyLegLF, testing::kToyLegRF})
        e = std::max(e, std::abs(params[t].pose(leg, 1) - truth[t].pose(leg, 1)));
    return e;
  };
  FitConfig config = FitConfig::Default();
  config.iterations = 120;
  config.rigid_iterations = 10;
  config.sigma_iterations = 60;
  config.log_every = 0;
  config.weights["pose_prior"] = 0.0;  // the initial legs are deliberately wrong
  // Depth would tell near from far: with the default L_pts (depth_points 60) the silhouette-and-depth
  // fit alone undoes this swap (0.58 -> 0.06 rad), so every depth term is off to test RSC.
  config.weights["surface_depth"] = config.weights["root_depth"] = config.weights["depth_points"] = 0.0;
  config.weights["rsc"] = 0.0;
  const SequenceFitResult without = FitSequence(in, config);
  if (from_mesh) {
    const Mat3d rot = Eigen::AngleAxisd(0.7, Vec3d(0.2, -0.4, 1).normalized()).toRotationMatrix();
    const double s = 2.5;
    const Vec3d shift(0.3, -1.0, 0.2);
    Mesh mesh;
    mesh.vertices = ((s * PoseModel(Model(), Eigen::VectorXd(), 1.0, truth[0]).vertices * rot.transpose()).rowwise() +
                     shift.transpose());
    mesh.faces = Model().faces;
    const MatXd bgr = ToyColours();
    const MatXd srgb = bgr.rowwise().reverse();  // meshes store RGB
    mesh.colors = srgb.unaryExpr([](double c) { return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4); });
    const FeatureBaker::Result baked =
        BakeFromReferenceMesh(mesh, mesh.vertices, in.frames[0].camera.intrinsics, 8, 0.05 * s, 300);
    in.rsc = ToyRscInput(in.frames, rgb, 0, truth[0], 8, &baked);
  } else {
    in.rsc = ToyRscInput(in.frames, rgb, 0, truth[0], 8);
  }
  config.weights["rsc"] = 3.0;
  const SequenceFitResult with = FitSequence(in, config);
  return {leg_error(in.init), leg_error(without.params), leg_error(with.params), without.final.mean_iou,
          with.final.mean_iou, in.rsc->vertices.size()};
}

void ExpectUnswapped(const LegSwapResult& r, const char* what) {
  std::printf("%s: front-leg error initial %.3f rad, silhouette only %.3f, with RSC %.3f (IoU %.3f / %.3f), %zu baked vertices\n",
              what, r.initial, r.without, r.with, r.iou_without, r.iou_with, r.baked);
  // The swapped start is `initial` away from the truth (the worst front-leg angle): a leg that
  // ends less than initial / 2 from its true angle has passed the midpoint of the swap. The
  // silhouette terms alone keep the swap (a local minimum: they never get past the midpoint);
  // with RSC every front leg must pass it, in every frame.
  EXPECT_GT(r.without, 0.5 * r.initial);
  EXPECT_LT(r.with, 0.5 * r.initial);
  EXPECT_GT(r.iou_with, r.iou_without);
}

TEST(FitterTest, RscUnswapsLegsThatTheSilhouetteCannotTellApart) {
  ExpectUnswapped(FitSwappedLegs(false), "baked from frame 0");
}

// Features from renders of the mesh (8 azimuths at 20° elevation) meet the frames' side view with
// the built-in, view-dependent descriptor (its gradient-orientation bins change with the view):
// they move the legs the right way but do not fully undo the swap (0.58 → 0.40 rad here, vs 0.64
// without RSC), so this asserts only the direction. docs/reconstruction.md discusses it.
TEST(FitterTest, RscWithFeaturesBakedFromAReferenceMeshMovesLegsBack) {
  const LegSwapResult r = FitSwappedLegs(true);
  std::printf("baked from 8 reference-mesh renders: front-leg error initial %.3f rad, silhouette only %.3f, with RSC %.3f "
              "(IoU %.3f / %.3f), %zu baked vertices\n",
              r.initial, r.without, r.with, r.iou_without, r.iou_with, r.baked);
  EXPECT_LT(r.with, r.without - 0.1);
  EXPECT_LT(r.with, r.initial);
}

// Three frames of TruthMotion rendered at 48 px, initialised at the truth.
SequenceFitInput SmallInputAtTruth() {
  const auto truth = TruthMotion(3);
  SequenceFitInput in;
  in.model = &Model();
  in.frames = RenderTruth(truth, 48);
  in.init = truth;
  return in;
}

// Where the render does not cover the mask, the silhouette terms (beyond their soft band) and
// L_surf (overlap pixels only) give no gradient: the uncovered observation costs nothing in depth.
// The toy initialised 0.75 m above and 0.3 m in front of the truth (no pixel overlaps) stays off
// with them (root_depth only matches the mean depth, and moves it further off along the view ray),
// while L_pts, whose every observed point pulls towards the model, brings it onto the observation.
// A rigid fit (pose and shape fixed, only R_g and t move): with free legs the far points first
// bend the nearest extremities towards them, as in any ICP from a distant start.
double DisjointFitError(double depth_points_weight) {
  const int frames = 3;
  const auto truth = TruthMotion(frames);
  SequenceFitInput in;
  in.model = &Model();
  in.frames = RenderTruth(truth, 96);
  in.init = truth;
  for (int t = 0; t < frames; ++t) in.init[t].translation += Vec3d(0.0, -0.3, 0.75);
  FitConfig config = FitConfig::Default();
  config.iterations = 300;
  config.rigid_iterations = 30;
  config.sigma_iterations = 80;
  config.lr_pose = 0.0;
  config.fit_shape = false;
  config.log_every = 0;
  config.weights["depth_points"] = depth_points_weight;
  const SequenceFitResult r = FitSequence(in, config);
  EXPECT_FALSE(r.diverged) << r.stop_reason;
  EXPECT_LT(r.initial.mean_iou, 0.01);  // no overlap at the start
  double err = 0;
  for (int t = 0; t < frames; ++t) err += (r.params[t].translation - truth[t].translation).norm() / frames;
  std::printf("depth_points %.0f: mean translation error %.4f m (initial %.4f m), IoU %.3f -> %.3f\n", depth_points_weight,
              err, Vec3d(0.0, -0.3, 0.75).norm(), r.initial.mean_iou, r.final.mean_iou);
  return err;
}
TEST(FitterTest, DepthPointsPullAModelThatMissesTheMask) {
  SCOPED_TRACE("without L_pts, then with it");
  EXPECT_GT(DisjointFitError(0.0), 0.5);   // measured 1.24 m
  EXPECT_LT(DisjointFitError(20.0), 0.01);  // measured 1.6 mm (IoU 0.991)
}

// L_pts's per-frame depth scale: each frame's observed depth is off by a known factor k_t (as an
// estimated depth's per-frame scale error); with the animal held at the truth (pose, root, shape
// fixed) the fitted e^a_t recover 1/k_t, the factor that brings the points back onto the model,
// and the regularisers (weight 1, 10× and 1000× below their defaults) pull them by less than 0.1 %.
TEST(FitterTest, FittedDepthScalesRecoverAKnownPerFrameScaleError) {
  SequenceFitInput in = SmallInputAtTruth();
  const double k[3] = {1.04, 0.97, 1.015};
  for (int t = 0; t < 3; ++t)
    for (double& z : in.frames[t].depth) z *= k[t];
  FitConfig config = FitConfig::Default();
  for (auto& [name, w] : config.weights) w = name == "depth_scale_spread" || name == "depth_scale_mean" ? 1.0 : 0.0;
  config.weights["depth_points"] = 120;
  config.depth_points_frame_scale = true;
  config.lr_translation = config.lr_rotation = config.lr_pose = 0;
  config.fit_shape = config.fit_offsets = false;
  config.iterations = 200;
  config.rigid_iterations = 10;
  config.lr_depth_scale = 0.005;
  config.log_every = 0;
  const SequenceFitResult r = FitSequence(in, config);
  ASSERT_FALSE(r.diverged) << r.stop_reason;
  for (int t = 0; t < 3; ++t) {
    SCOPED_TRACE(t);
    EXPECT_NEAR(std::exp(r.params[t].depth_log_scale) * k[t], 1.0, 1e-3);
  }
  const std::vector<std::string> names = LogTermNames(config);
  EXPECT_NE(std::find(names.begin(), names.end(), "depth_scale_spread"), names.end());
  EXPECT_NE(std::find(names.begin(), names.end(), "depth_scale_mean"), names.end());
  EXPECT_LT(r.final.total, 0.05 * r.initial.total);
  // Off: the scales stay 1.
  config.depth_points_frame_scale = false;
  const SequenceFitResult off = FitSequence(in, config);
  for (int t = 0; t < 3; ++t) EXPECT_EQ(off.params[t].depth_log_scale, 0.0);
}

TEST(FitterTest, DivergenceIsReported) {
  SequenceFitInput in = SmallInputAtTruth();
  // A NaN in the observed soft mask poisons the Dice term (prepared again, as every observation
  // is: the terms look only where the prepared mask or depth is not 0).
  in.frames[1].mask[100] = std::nan("");
  PrepareObservation(&in.frames[1], 1e-2, "frame 1");
  FitConfig config = FitConfig::Default();
  config.iterations = 5;
  const SequenceFitResult r = FitSequence(in, config);
  EXPECT_TRUE(r.diverged);
  EXPECT_NE(r.stop_reason.find("diverged"), std::string::npos);
}

// Early stopping (docs/reconstruction.md: "no relative gain > rel_tol in patience epochs, once σ
// is final"): with rel_tol = 0.9 no epoch counts as a gain, so the fit stops exactly `patience`
// epochs after the settle point max(sigma_iterations, rigid_iterations + temporal ramp), and with
// fitted offsets not before offsets_start_iteration + patience.
TEST(FitterTest, EarlyStopComesPatienceEpochsAfterTheSettlePoint) {
  const SequenceFitInput in = SmallInputAtTruth();
  for (const auto& [sigma_iterations, rigid, ramp, offsets_start] :
       {std::tuple{0, 0, 0, -1}, std::tuple{6, 2, 3, -1}, std::tuple{6, 2, 3, 9}}) {
    FitConfig config = FitConfig::Default();
    config.fit_offsets = offsets_start >= 0;
    config.offsets_start_iteration = std::max(0, offsets_start);
    config.iterations = 100;
    config.patience = 4;
    config.rel_tol = 0.9;
    config.sigma_iterations = sigma_iterations;
    config.rigid_iterations = rigid;
    config.temporal_ramp_iterations = ramp;
    config.log_every = 0;
    const SequenceFitResult r = FitSequence(in, config);
    const int settle = std::max({sigma_iterations, rigid + ramp, offsets_start >= 0 ? offsets_start + config.patience : 0});
    EXPECT_EQ(r.iterations, settle + config.patience) << r.stop_reason;
    EXPECT_EQ(r.stop_reason.rfind("converged", 0), 0u) << r.stop_reason;
    EXPECT_FALSE(r.diverged);
  }
}

// The rigid stage moves only the root (docs/reconstruction.md, "Schedule"): with fit_shape on, β
// and the articulated pose keep their initial values until rigid_iterations epochs have passed,
// and β moves after it. The start is 6 cm off so that every parameter has a gradient.
TEST(FitterTest, RigidStageMovesOnlyTheRoot) {
  SequenceFitInput in = SmallInputAtTruth();
  for (auto& p : in.init) p.translation += Vec3d(0.06, 0.0, 0.0);
  in.betas = Eigen::VectorXd::Constant(1, 0.2);
  FitConfig config = FitConfig::Default();
  config.fit_shape = true;
  config.iterations = 6;
  config.log_every = 0;
  config.rigid_iterations = 6;
  const SequenceFitResult rigid = FitSequence(in, config);
  ASSERT_FALSE(rigid.diverged);
  EXPECT_EQ(rigid.betas[0], 0.2);
  for (size_t t = 0; t < in.init.size(); ++t) {
    EXPECT_EQ(rigid.params[t].pose.bottomRows(Model().num_joints() - 1), in.init[t].pose.bottomRows(Model().num_joints() - 1));
    EXPECT_GT((rigid.params[t].translation - in.init[t].translation).norm(), 1e-4) << "the root must move";
  }
  config.rigid_iterations = 2;
  const SequenceFitResult after = FitSequence(in, config);
  EXPECT_GT(std::abs(after.betas[0] - 0.2), 1e-4) << "β moves once the rigid stage is over";
}

// The offsets' regularisers (instance_offsets.h) on a tetrahedron, where each vertex's one-ring
// is the other three: analytic values, zero at zero, zero Laplacian for a constant field (a shift
// of the whole mesh is not a deformation), gradients by central differences.
TEST(InstanceOffsetsTest, RegularisersValuesGradientsAndZeros) {
  MatX3i tet(4, 3);
  tet << 0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3;
  const SparseRowMatrix lap = UniformLaplacian(4, tet);
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(lap.coeff(i, i), 1.0);
    for (int j = 0; j < 4; ++j) {
      if (j == i) continue;
      EXPECT_DOUBLE_EQ(lap.coeff(i, j), -1.0 / 3.0);
    }
  }
  MatX3d zero = MatX3d::Zero(4, 3), g = MatX3d::Zero(4, 3);
  EXPECT_EQ(OffsetsLaplacianLoss(lap, zero, 5.0, &g), 0.0);
  EXPECT_EQ(OffsetsMagnitudeLoss(zero, 5.0, &g), 0.0);
  EXPECT_EQ(g.norm(), 0.0);
  MatX3d shift(4, 3);
  shift.rowwise() = Eigen::RowVector3d(0.3, -0.2, 0.1);
  EXPECT_NEAR(OffsetsLaplacianLoss(lap, shift, 1.0, nullptr), 0.0, 1e-15);
  MatX3d spike = MatX3d::Zero(4, 3);
  spike(0, 0) = 1.0;  // (L D)_0 = (1, 0, 0), (L D)_j = (−1/3, 0, 0): 1 + 3/9
  EXPECT_NEAR(OffsetsLaplacianLoss(lap, spike, 1.0, nullptr), 4.0 / 3.0, 1e-12);
  EXPECT_NEAR(OffsetsMagnitudeLoss(spike * 2.0, 1.0, nullptr), 4.0, 1e-12);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  MatX3d d(4, 3);
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 3; ++c) d(i, c) = u(rng);
  for (const bool laplacian : {true, false}) {
    auto loss = [&](const MatX3d& x, MatX3d* grad) {
      return laplacian ? OffsetsLaplacianLoss(lap, x, 2.5, grad) : OffsetsMagnitudeLoss(x, 2.5, grad);
    };
    MatX3d grad = MatX3d::Zero(4, 3);
    loss(d, &grad);
    for (int i = 0; i < 4; ++i)
      for (int c = 0; c < 3; ++c) {
        MatX3d dp = d, dm = d;
        dp(i, c) += 1e-6, dm(i, c) -= 1e-6;
        const double fd = 2.5 * (loss(dp, nullptr) - loss(dm, nullptr)) / 2e-6;
        EXPECT_NEAR(grad(i, c), fd, 1e-8 + 1e-6 * std::abs(fd)) << (laplacian ? "laplacian" : "l2") << " " << i << " " << c;
      }
  }
  MatX3i bad = tet;
  bad(2, 1) = 4;
  EXPECT_THROW(UniformLaplacian(4, bad), ValueError);
}

// OffsetsLaplacianLoss loops over the sparse rows itself: the same value and gradient, bit for
// bit, as Eigen's products it replaces (on the built-in model's Laplacian, a random change, a
// weight whose double is not a power of two, a gradient that already holds values).
TEST(InstanceOffsetsTest, LaplacianLossIsBitIdenticalToEigensProducts) {
  const model::ArticulatedModel& m = Model();
  const int nv = m.num_vertices();
  const SparseRowMatrix lap = UniformLaplacian(nv, m.faces);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.01, 0.01);
  MatX3d d(nv, 3), g0(nv, 3);
  for (int i = 0; i < nv; ++i)
    for (int c = 0; c < 3; ++c) d(i, c) = u(rng), g0(i, c) = u(rng);
  const double w = 37.3;
  const MatX3d ld = lap * d;
  MatX3d expected = g0;
  expected.noalias() += (2.0 * w) * (lap.transpose() * ld);
  MatX3d grad = g0;
  EXPECT_EQ(OffsetsLaplacianLoss(lap, d, w, &grad), ld.squaredNorm());
  EXPECT_TRUE(grad == expected);
  MatX3d unchanged = g0;
  EXPECT_EQ(OffsetsLaplacianLoss(lap, MatX3d::Zero(nv, 3), w, &unchanged), 0.0);
  EXPECT_TRUE(unchanged == g0);
}

// The toy's true shape is the model plus a known smooth deformation no β makes: the tail twice
// as thick (as a fox's bushy tail against the model's) and a 4 cm hump on the back. Fitted from
// the true motion, the shared offsets widen the silhouettes (the IoU rises) and the recovered
// offsets follow the deformation (their cosine with it over the deformed vertices is positive and
// large); without fit_offsets nothing can.
TEST(FitterTest, FittedOffsetsRecoverASmoothDeformationOfTheTruth) {
  const model::ArticulatedModel& m = Model();
  const int nv = m.num_vertices();
  MatX3d bump = MatX3d::Zero(nv, 3);
  const testing::ToyPart& tail = testing::ToyParts()[testing::kToyTail];
  const testing::ToyPart& body = testing::ToyParts()[testing::kToyRoot];
  for (int i = 0; i < nv; ++i) {
    const Vec3d v = m.v_template.row(i).transpose();
    int part = 0;
    for (model::SparseRowMat::InnerIterator it(m.weights, i); it; ++it) part = static_cast<int>(it.col());
    if (part == testing::kToyTail) {
      bump(i, 1) = v.y() - tail.centre.y();  // radii 0.03 → 0.06 across the tail
      bump(i, 2) = v.z() - tail.centre.z();
    } else if (part == testing::kToyRoot && v.z() > body.centre.z()) {
      const double r2 = (v.x() * v.x() + v.y() * v.y()) / (0.12 * 0.12);
      bump(i, 2) = 0.04 * std::exp(-r2);
    }
  }
  // 192 px: a pixel (1.2 cm at the animal) finer than the tail's vertex spacing (≈ 4 cm). At 128 px
  // (1.8 cm) the IoU rose by only 0.005, and with 10× weaker regularisers it fell (0.89 → 0.85 by
  // the core rasteriser too) while the loss fell: single vertices pulled out into spikes narrower
  // than a pixel earn soft coverage that no pixel centre sees.
  const int frames = 4, size = 192;
  const auto truth = TruthMotion(frames);
  SequenceFitInput in;
  in.model = &m;
  const Intrinsics k = Intrinsics::FromFocal(1.2 * size, size, size);
  for (int t = 0; t < frames; ++t) {
    const MatX3d posed = PoseModel(m, Eigen::VectorXd(), 1.0, truth[t], bump).vertices;
    const Vec3d centre(0.04 * t, 0, 0.35);
    in.frames.push_back(testing::RasterObservation(LookAt(Vec3d(0.3 + 0.04 * t, -2.6, 1.1), centre, k), posed, m.faces, size));
  }
  in.init = truth;
  FitConfig config = FitConfig::Default();
  config.iterations = 150;
  config.rigid_iterations = 10;
  config.sigma_iterations = 60;
  config.log_every = 0;
  config.fit_shape = false;
  config.fit_offsets = false;
  const SequenceFitResult without = FitSequence(in, config);
  config.fit_offsets = true;
  config.offsets_start_iteration = 60;
  const SequenceFitResult with = FitSequence(in, config);
  ASSERT_FALSE(without.diverged || with.diverged);
  EXPECT_EQ(without.offsets.size(), 0);
  ASSERT_EQ(with.offsets.rows(), nv);
  double dot = 0, nb = 0, nf = 0, along = 0, amplitude = 0;
  int deformed = 0;
  for (int i = 0; i < nv; ++i) {
    if (bump.row(i).norm() < 0.01) continue;
    ++deformed;
    dot += with.offsets.row(i).dot(bump.row(i));
    nb += bump.row(i).squaredNorm();
    nf += with.offsets.row(i).squaredNorm();
    along += with.offsets.row(i).dot(bump.row(i).normalized());
    amplitude += bump.row(i).norm();
  }
  const double cosine = dot / std::sqrt(nb * nf);
  {
    int flipped = 0;  // rest-frame faces the offsets turned over

    const MatX3d moved = m.v_template + with.offsets;
    for (int f = 0; f < m.faces.rows(); ++f) {
      auto normal = [&](const MatX3d& v) {
        const Vec3d a = v.row(m.faces(f, 0)), b = v.row(m.faces(f, 1)), c = v.row(m.faces(f, 2));
        return Vec3d((b - a).cross(c - a));
      };
      if (normal(moved).dot(normal(m.v_template)) < 0) ++flipped;
    }
    // The IoU of the fitted meshes by the core rasteriser (independent of the soft renderer).
    auto raster_iou = [&](const SequenceFitResult& r) {
      double iou = 0;
      for (int t = 0; t < frames; ++t) {
        const MatX3d posed = PoseModel(m, r.betas, 1.0, r.params[t], r.offsets).vertices;
        const FrameObservation o = testing::RasterObservation(in.frames[t].camera, posed, m.faces, size);
        iou += MaskIoU(o.mask_binary, in.frames[t].mask_binary) / frames;
      }
      return iou;
    };
    const double iou_without = raster_iou(without), iou_with = raster_iou(with);
    std::printf("flipped faces %d of %d; IoU by the core rasteriser %.4f without, %.4f with offsets\n", flipped,
                static_cast<int>(m.faces.rows()), iou_without, iou_with);
    EXPECT_EQ(flipped, 0);
    EXPECT_GT(iou_with, iou_without + 0.008);
  }
  std::printf("IoU without offsets %.4f, with %.4f; %d deformed vertices: cosine %.3f, mean recovered %.4f m of %.4f m\n",
              without.final.mean_iou, with.final.mean_iou, deformed, cosine, along / deformed, amplitude / deformed);
  // Measured: IoU 0.898 → 0.913, cosine 0.79, 5.9 mm of the 24 mm mean deformation recovered
  // (the regularisers' pull at the default weights; the silhouette sees only the outline).
  EXPECT_GT(with.final.mean_iou, without.final.mean_iou + 0.008);
  EXPECT_GT(cosine, 0.6);
  EXPECT_GT(along / deformed, 0.15 * amplitude / deformed);
  // The regularisers are 0 at the start (zero offsets) and count once the offsets move.
  const auto column = [&](const std::string& name) {
    return std::find(with.term_names.begin(), with.term_names.end(), name) - with.term_names.begin();
  };
  ASSERT_LT(column("offsets_l2"), static_cast<long>(with.term_names.size()));
  EXPECT_EQ(with.initial.terms[column("offsets_lap")], 0.0);
  EXPECT_EQ(with.initial.terms[column("offsets_l2")], 0.0);
  EXPECT_GT(with.final.terms[column("offsets_l2")], 0.0);
}

TEST(FitterTest, ConfigJsonRoundTripAndErrors) {
  FitConfig c = FitConfig::Default();
  c.iterations = 17;
  c.weights["dice"] = 2.5;
  FitConfig d = FitConfig::Default();
  d.MergeJson(c.ToJson(), "cfg.json");
  EXPECT_EQ(d.iterations, 17);
  EXPECT_EQ(d.Weight("dice"), 2.5);
  EXPECT_EQ(d.ToJson().dump(), c.ToJson().dump());
  EXPECT_THROW(d.MergeJson(Json::parse(R"({"weights": {"dcie": 1}})"), "cfg.json"), FormatError);
  EXPECT_THROW(d.MergeJson(Json::parse(R"({"iterationz": 3})"), "cfg.json"), FormatError);
  EXPECT_THROW(d.MergeJson(Json::parse(R"({"iterations": "many"})"), "cfg.json"), FormatError);
  EXPECT_THROW(d.MergeJson(Json::parse(R"({"weights": {"dice": -1}})"), "cfg.json"), FormatError);
  FitConfig e = FitConfig::Default();
  e.fit_offsets = true;
  e.offsets_start_iteration = 7;
  e.lr_offsets = 0.004;
  e.weights["offsets_lap"] = 3.0;
  FitConfig f = FitConfig::Default();
  f.MergeJson(e.ToJson(), "cfg.json");
  EXPECT_EQ(f.ToJson().dump(), e.ToJson().dump());
  EXPECT_TRUE(f.fit_offsets);
  EXPECT_THROW(f.MergeJson(Json::parse(R"({"lr_offsets": -1})"), "cfg.json"), FormatError);
  EXPECT_THROW(f.MergeJson(Json::parse(R"({"offsets_start_iteration": -2})"), "cfg.json"), FormatError);
  // L_pts's depth-error model: round trip, and the line that names the key for a bad value.
  FitConfig g = FitConfig::Default();
  g.depth_points_frame_scale = true;
  g.depth_points_robust_k = 2.5;
  g.lr_depth_scale = 0.004;
  FitConfig h = FitConfig::Default();
  h.MergeJson(g.ToJson(), "cfg.json");
  EXPECT_EQ(h.ToJson().dump(), g.ToJson().dump());
  auto problem = [](const std::string& json) {
    try {
      FitConfig::Default().MergeJson(Json::parse(json), "cfg.json");
    } catch (const FormatError& err) {
      return std::string(err.what());
    }
    return std::string("no error");
  };
  // The soft union: a name, round trip, and a clear line for an unknown one.
  FitConfig product = FitConfig::Default();
  EXPECT_EQ(product.soft_union, SoftRasterOptions::Union::kNearest);
  product.MergeJson(Json::parse(R"({"soft_union": "product"})"), "cfg.json");
  EXPECT_EQ(product.soft_union, SoftRasterOptions::Union::kProduct);
  EXPECT_EQ(product.ToJson()["soft_union"], "product");
  EXPECT_NE(problem(R"({"soft_union": "max"})").find("soft_union must be \"nearest\" or \"product\""), std::string::npos)
      << problem(R"({"soft_union": "max"})");
  EXPECT_NE(problem(R"({"depth_points_robust_k": 0.5})").find("depth_points_robust_k must be 0 (off) or a finite number >= 1"),
            std::string::npos)
      << problem(R"({"depth_points_robust_k": 0.5})");
  EXPECT_NE(problem(R"({"depth_points_robust_k": -1})").find("depth_points_robust_k"), std::string::npos);
  EXPECT_NE(problem(R"({"lr_depth_scale": -0.1})").find("lr_depth_scale must be >= 0"), std::string::npos);
  EXPECT_NE(problem(R"({"depth_points_frame_scale": 1.5})").find("wrong type for \"depth_points_frame_scale\""),
            std::string::npos);
  EXPECT_NE(problem(R"({"weights": {"depth_scale_spread": -3}})").find("depth_scale_spread"), std::string::npos);
  EXPECT_NO_THROW(FitConfig::Default().MergeJson(Json::parse(R"({"depth_points_robust_k": 0})"), "cfg.json"));
  FitConfig bad = FitConfig::Default();
  bad.depth_points_robust_k = std::nan("");
  EXPECT_THROW(bad.Check(), ValueError);
}

TEST(FitterTest, EmptyMaskAndSizeMismatchAreErrors) {
  FrameObservation o;
  o.camera.intrinsics = Intrinsics::FromFocal(50, 8, 6);
  o.mask.assign(48, 0.0);
  EXPECT_THROW(PrepareObservation(&o, 1e-2, "frame 3"), ValueError);
  o.mask.assign(40, 1.0);
  EXPECT_THROW(PrepareObservation(&o, 1e-2, "frame 3"), ValueError);
}

}  // namespace
}  // namespace paw4d::recon
