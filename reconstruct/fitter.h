#pragma once
// The ORMA motion stage: fit the articulated model to every frame of a sequence at once, in one
// world frame, by Adam on analytic gradients (render → camera-frame vertices → world vertices →
// LBS backward from paw4d::model → per-frame pose, global rotation and world translation).
// The temporal terms couple the frames; everything else is per frame and runs in parallel.
//
// Loss terms plug in through two small interfaces (FrameTerm: one frame, gradients to the soft
// silhouette, the rendered depth, the world vertices / joints and the pose; SequenceTerm: all
// frames, gradients to the same per-frame buffers). MakeTerms builds the built-in ones from the
// configuration; part 2 (instance shape, RSC) adds its own terms the same way.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/json_io.h"
#include "core/types.h"
#include "model/model.h"
#include "reconstruct/instance_offsets.h"
#include "reconstruct/losses.h"
#include "reconstruct/rsc.h"
#include "reconstruct/soft_raster.h"

namespace paw4d::recon {

// One frame of the observation, at the fitting resolution.
struct FrameObservation {
  Camera camera;                      // world_from_camera and intrinsics at width × height
  Image mask;                         // observed foreground in [0, 1] (area-averaged when resized)
  std::vector<uint8_t> mask_binary;   // mask > 0.5
  Image depth;                        // observed planar depth, metres; 0 = unknown
  Image mask_edges;                   // E(mask): Sobel magnitude, filled by PrepareObservation
  PixelRect mask_edge_rect;           // where mask_edges > 0, grown by one pixel
  PixelRect mask_rect;                // where mask or depth is not exactly 0 (NaN included)
};
// Fills mask_binary and mask_edges; throws ValueError on size mismatch or an empty mask
// (`context` names the frame in the message).
void PrepareObservation(FrameObservation* obs, double edge_eps, const std::string& context);

// `mask` (0/1 per pixel, row-major at `k`'s size) eroded by a disc of radius `margin` pixels
// (cv::erode, elliptical element of side 2·margin + 1, outside the image counts as background):
// the pixels whose whole disc lies in the mask; margin 0: the mask itself. L_pts takes its points
// from there (`depth_points_margin_px`): an estimated depth mixes the animal's and the
// background's depths across the mask's edge.
std::vector<uint8_t> ErodedMask(const std::vector<uint8_t>& mask, const Intrinsics& k, int margin);

// Names of the built-in terms, in log-column order, with default weights.
struct TermInfo {
  std::string name;
  std::string group;  // "app" | "depth" | "pose" | "temp" | "shape" | "depth_model" (the fitted depth-error model's prior)
  double default_weight;
  std::string description;
};
const std::vector<TermInfo>& BuiltinTerms();

struct FitConfig {
  std::map<std::string, double> weights;  // term name -> weight; 0 or absent = disabled
  int iterations = 300;                   // maximum number of epochs (all frames, one Adam step)
  int rigid_iterations = 40;              // first epochs: only global rotation and translation
  double lr_translation = 0.01;           // Adam step, metres
  double lr_rotation = 0.02;              // Adam step, radians (global orientation)
  double lr_pose = 0.02;                  // Adam step, radians (joints 1..J-1)
  double lr_betas = 0.05;                 // Adam step for shape coefficients (when fit_shape)
  double adam_beta1 = 0.9, adam_beta2 = 0.999, adam_eps = 1e-8;
  double lr_final_fraction = 0.1;         // learning rates decay (cosine) to this fraction
  double sigma_start_px2 = 3.0;           // coarse-to-fine: σ of the soft silhouette (pixels²)
  double sigma_end_px2 = 0.15;            // ... reached after sigma_iterations (0.4 before the soft-union dev sweep)
  int sigma_iterations = 100;
  int patience = 30;                      // early stop: no relative gain > rel_tol in this many epochs
  double rel_tol = 1e-4;
  double edge_eps = 1e-2;                 // Sobel magnitude smoothing
  double boundary_beta = 0.1;             // Smooth-L1 β of the boundary terms
  double depth_beta = 0.02;               // Smooth-L1 β of the depth terms (relative depth)
  int depth_points_margin_px = 0;         // L_pts: only mask pixels at least this far inside the mask (mask erosion)
  // L_pts's model of the observed depth's error (depth_points.h DepthPointsErrorModel;
  // docs/reconstruction.md "L_pts with estimated depth"): a per-frame depth scale e^a_t fitted
  // with the animal from epoch rigid_iterations on (Adam step lr_depth_scale, in log units),
  // regularised towards the frames' shared value ā by depth_scale_spread and ā towards the
  // calibrated scale 1 (ā = 0) by depth_scale_mean; and a Cauchy robustifier
  // whose scale is depth_points_robust_k times the frame's median residual (0 = off).
  bool depth_points_frame_scale = false;
  double depth_points_robust_k = 0;
  double lr_depth_scale = 0.002;
  int temporal_ramp_iterations = 100;     // temporal weights: 0 in the rigid stage, then a linear ramp to 1
  bool fit_shape = true;                  // also fit shared betas (all frames' silhouettes refine the reference shape's size)
  // Also fit rest-frame per-vertex offsets shared by all frames (instance_offsets.h), from epoch
  // offsets_start_iteration on (σ small by then), regularised by offsets_lap and offsets_l2; on
  // since the issue-17 dev sweep (docs/reconstruction.md "Fitted instance offsets").
  bool fit_offsets = true;
  int offsets_start_iteration = 150;
  double lr_offsets = 0.002;              // Adam step for the offsets, model units (metres for the built-in model)
  bool cull_backfaces = true;
  // How faces form the soft silhouette (SoftRasterOptions::Union): "nearest" (the nearest
  // silhouette edge: A = 0.5 on the outline; default since the issue-17 dev sweep) or "product"
  // (SoftRas, wider than the hard silhouette), docs/reconstruction.md "Soft union".
  SoftRasterOptions::Union soft_union = SoftRasterOptions::Union::kNearest;
  int log_every = 10;                     // log row every N epochs (0 = none)
  // ValueError naming the configuration key (docs/reconstruction.md) of a value out of range;
  // FitSequence calls it first, MergeJson after merging (as a FormatError naming the file).
  void Check() const;

  // The default configuration (weights of BuiltinTerms).
  static FitConfig Default();
  double Weight(const std::string& term) const;
  Json ToJson() const;
  // Overrides the fields present in `json` (same keys as ToJson); unknown keys or terms are a
  // FormatError naming `file`.
  void MergeJson(const Json& json, const std::string& file);
};

// Inputs of L_RSC (docs/reconstruction.md, "Robust semantic correspondences"): features baked on
// a sparse set of model vertices and each frame's dense descriptor and foreground.
struct RscInput {
  std::vector<int> vertices;              // model vertex ids with a baked feature
  MatXd features;                         // #vertices × C, L2-normalised
  std::vector<DescriptorImage> frames;    // per frame, at the fitting resolution, C channels
  std::vector<cv::Mat> masks;             // per frame CV_8U 0/255: where matches may lie
  RscOptions options;
};

// Per-frame parameters of the model in the world frame.
struct FrameParams {
  MatX3d pose;        // J×3 axis-angle, row 0 = global orientation (world)
  Vec3d translation;  // world translation
  double depth_log_scale = 0;  // a_t: L_pts takes the frame's observed depth × e^a_t (depth_points_frame_scale)
};

// ---- Term interfaces ---------------------------------------------------------------------
struct SequenceFitInput;
struct FrameContext {
  int frame = 0;
  const FrameObservation* obs = nullptr;
  const RenderBuffers* render = nullptr;
  const model::ModelOutput* body = nullptr;  // world-frame posed model
  const MatX3d* vertices_in_camera = nullptr;
  const FrameParams* params = nullptr;
  const FrameParams* init = nullptr;         // the initialisation (pose prior target)
  const FitConfig* config = nullptr;
  const SequenceFitInput* input = nullptr;  // the whole input (RSC data, model, ...)
  PixelRect edge_roi;  // rectangle outside which E(A) and E(M) vanish (band ∪ mask edges)
  ImageRoi image_roi;  // rectangle outside which A, the rendered depth, M and the observed depth vanish
  const EdgeMap* pred_edges = nullptr;  // E(A) inside edge_roi (shared by the boundary terms), or null
  const MatchablePixels* rsc_pixels = nullptr;  // MakeMatchablePixels of this frame's RSC descriptor and mask, or null
};
struct FrameGradient {
  Image silhouette;        // dL/dA (H·W)
  Image depth;             // dL/d(rendered depth) (H·W)
  MatX3d vertices_world;   // dL/d(world vertices) (V×3)
  MatX3d joints_world;     // dL/d(world joints) (J×3)
  MatX3d pose;             // direct dL/dpose (J×3)
  Vec3d translation = Vec3d::Zero();
  double depth_log_scale = 0;  // dL/da_t
  // The images are non-zero only inside this rectangle of a `width`-wide image: the terms write
  // inside their ROIs only, and the objective sets it to their union.
  PixelRect written;
  int width = 0;
  // Zeroes everything; images that already have `num_pixels` pixels are cleared inside `written`
  // only (then set to empty), other sizes are reallocated.
  void Reset(int num_pixels, int num_vertices, int num_joints);
};
class FrameTerm {
 public:
  virtual ~FrameTerm() = default;
  virtual std::string name() const = 0;
  // Returns the unweighted loss; when `grad` is given adds weight × gradient to it, the image
  // gradients inside ctx.image_roi and ctx.edge_roi grown by one pixel only.
  virtual double Evaluate(const FrameContext& ctx, double weight, FrameGradient* grad) const = 0;
};
struct SequenceContext {
  const std::vector<model::ModelOutput>* bodies = nullptr;
  const std::vector<FrameParams>* params = nullptr;
  const FitConfig* config = nullptr;
};
class SequenceTerm {
 public:
  virtual ~SequenceTerm() = default;
  virtual std::string name() const = 0;
  virtual double Evaluate(const SequenceContext& ctx, double weight, std::vector<FrameGradient>* grads) const = 0;
};
struct TermSet {
  std::vector<std::pair<std::unique_ptr<FrameTerm>, double>> frame_terms;  // with weights
  std::vector<std::pair<std::unique_ptr<SequenceTerm>, double>> sequence_terms;
  std::vector<std::string> Names() const;
};
// The built-in terms with non-zero weight in `config`.
TermSet MakeTerms(const FitConfig& config);
// The log columns of a fit with `config`: MakeTerms(config).Names(), then the shape terms that
// are on (shape_prior with fit_shape; offsets_lap, offsets_l2 with fit_offsets), then
// depth_scale_spread, depth_scale_mean with depth_points_frame_scale.
std::vector<std::string> LogTermNames(const FitConfig& config);

// ---- The fit ------------------------------------------------------------------------------
struct SequenceFitInput {
  const model::ArticulatedModel* model = nullptr;
  Eigen::VectorXd betas;              // shape (fixed unless fit_shape)
  double scale = 1.0;                 // uniform model scale
  MatX3d offsets;                     // V×3 rest-frame instance offsets (shape stage), or empty; with
                                      // fit_offsets the start of the fitted offsets and their regularisers' zero
  std::shared_ptr<const RscInput> rsc;  // L_RSC inputs, or null (the term is then 0)
  std::vector<FrameObservation> frames;
  std::vector<FrameParams> init;      // per-frame initialisation (also the pose-prior target)
};

struct IterationLog {
  int iteration = 0;
  double total = 0;
  std::vector<double> terms;  // unweighted, summed over frames / mean per frame, TermSet order
  double sigma_px2 = 0;
  double mean_iou = 0;        // hard-coverage IoU vs the observed mask, mean over frames
  double seconds = 0;         // wall time of this epoch
};
struct StageTimes {             // seconds summed over all frames and epochs (CPU time per stage)
  double lbs_forward = 0, render_forward = 0, losses = 0, render_backward = 0, lbs_backward = 0;
};
struct SequenceFitResult {
  std::vector<FrameParams> params;
  Eigen::VectorXd betas;
  MatX3d offsets;                      // the offsets of the returned fit: fitted (fit_offsets) or the input's
  std::vector<std::string> term_names;
  std::vector<IterationLog> log;       // one row per logged epoch (and the first and last)
  IterationLog initial, final;
  int iterations = 0;
  bool diverged = false;
  std::string stop_reason;             // "max_iterations" | "converged" | "diverged: ..."
  StageTimes times;
  double seconds = 0;
};

// Evaluates the loss and (when `grads` non-null) the per-frame parameter gradients once; used by
// the fit and by tests (finite differences of the whole chain).
struct Evaluation {
  double total = 0;
  std::vector<double> terms;
  double mean_iou = 0;
  std::vector<FrameParams> grad;  // dL/dpose, dL/dtranslation (and dL/da_t) per frame
  Eigen::VectorXd grad_betas;     // summed over frames
  MatX3d grad_offsets;            // dL/d offsets (V×3), summed over frames, with fit_offsets only
};
class SequenceObjective {
 public:
  SequenceObjective(const SequenceFitInput& input, const FitConfig& config);
  ~SequenceObjective();
  void set_sigma_px2(double sigma);
  // Multiplies the weights of the sequence (temporal) terms, for the schedule's ramp.
  void set_sequence_weight_factor(double factor) { sequence_factor_ = factor; }
  // `offsets` (V×3, with fit_offsets): the current fitted offsets; null = the input's.
  Evaluation Evaluate(const std::vector<FrameParams>& params, const Eigen::VectorXd& betas, bool with_gradient,
                      StageTimes* times = nullptr, const MatX3d* offsets = nullptr);
  const std::vector<std::string>& term_names() const { return term_names_; }
  const RenderBuffers& last_render(int frame) const { return renders_[frame]; }

 private:
  const SequenceFitInput& input_;
  const FitConfig& config_;
  TermSet terms_;
  std::vector<std::string> term_names_;
  std::vector<std::unique_ptr<SoftRenderer>> renderers_;
  std::vector<RenderBuffers> renders_;
  std::vector<MatchablePixels> rsc_pixels_;  // per frame, when L_RSC is on
  bool uses_edges_ = false;  // a boundary term is on: E(A) is computed once per frame for both
  // Per-frame buffers kept between evaluations (no reallocation in the fit's loop).
  std::vector<model::ModelOutput> bodies_;
  std::vector<MatX3d> vertices_in_camera_;
  std::vector<FrameGradient> grads_;
  std::vector<EdgeMap> pred_edges_;  // per frame E(A), when uses_edges_
  double sequence_factor_ = 1.0;
  bool fit_offsets_ = false;  // fit_offsets: offsets' gradient and regularisers
  bool fit_depth_scale_ = false;  // depth_points_frame_scale: a_t's gradient and their regularisers
  SparseRowMatrix laplacian_;  // uniform Laplacian of the model's mesh (offsets_lap)
  std::vector<MatX3d> offsets_grads_;  // per frame dL/d offsets, summed in frame order
};

// Runs the schedule. `log_row` (optional) receives each logged row as formatted text.
SequenceFitResult FitSequence(const SequenceFitInput& input, const FitConfig& config,
                              const std::function<void(const std::string&)>& log_row = {});

// Header and row of the Ceres-style log table.
std::string FormatLogHeader(const std::vector<std::string>& term_names);
std::string FormatLogRow(const IterationLog& row);

// World-frame model outputs for given parameters (`offsets`: rest-frame instance offsets or
// empty, see model::ModelParams::offsets).
model::ModelOutput PoseModel(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, double scale,
                             const FrameParams& params, const MatX3d& offsets = MatX3d());

// Hard IoU of two binary masks (pred = rendered, obs = observed); 1 when both are empty. With
// `roi`, both masks must be 0 outside it.
double MaskIoU(const std::vector<uint8_t>& pred, const std::vector<uint8_t>& obs, const ImageRoi* roi = nullptr);

}  // namespace paw4d::recon
