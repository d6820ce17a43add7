#pragma once
// `paw4d-gen priors`: a seeded, documented degradation of a dataset's ground truth into a priors
// directory (docs/formats/priors.md, docs/generator.md, section "priors"). It SIMULATES the kind
// of input MegaSaM (cameras and depth in one arbitrary world), SAM (masks) would give, so that the
// non-oracle reconstruction path runs anywhere; it is not the output of those methods.
//
// Level 0 is the ground truth exactly, in a world moved by a random similarity
//   x_prior = s · R · x_gt + t        (s log-uniform in [0.2, 5] unless fixed),
// so cameras and depth share the unknown scale s, as MegaSaM's do. Higher levels add noise whose
// sizes grow linearly with the level (PriorSimParams::AtLevel). On request (kind pose_init) an
// AniMer+-like per-frame pose of the built-in model, fitted to the GT joints (prior_pose.h).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "geometry/similarity.h"

namespace paw4d::gen {

// The similarity from the dataset's (metric, Z-up) world to the simulated prior's world:
// geometry::Similarity with x_prior = scale · rotation · x_dataset + translation.
using geometry::Similarity;

// The same physical camera expressed in the prior's world `prior_from_dataset` (intrinsics
// unchanged): R_prior = R · R_gt, c_prior = s · R · c_gt + t.
Camera MoveCamera(const Similarity& prior_from_dataset, const Camera& gt);
// {"scale", "rotation" (3×3 rows), "translation", "formula"} as the priors manifest records it.
Json PriorFromDatasetJson(const Similarity& prior_from_dataset);

// Random rotation (uniform on SO(3)), translation uniform in [-5, 5]³ (prior units), scale
// log-uniform in [0.2, 5] or `fixed_scale` when > 0.
Similarity RandomWorldSimilarity(uint64_t seed, double fixed_scale = 0);

// Every noise size of the simulation (units in the names; metres are dataset metres, applied
// before the world similarity). AtLevel(L) scales the unit sizes below by L.
struct PriorSimParams {
  // Cameras (MegaSaM-like): per-frame noise, a slow drift reaching its size at the last frame,
  // and one relative focal-length error per sequence.
  double camera_rotation_deg = 0;    // σ per axis of a per-frame rotation perturbation (camera frame)
  double camera_translation_m = 0;   // σ per axis of a per-frame camera-centre perturbation
  double drift_rotation_deg = 0;     // rotation about one random axis, growing linearly to this
  double drift_translation_m = 0;    // centre offset along one random direction, growing linearly to this
  double focal_error = 0;            // σ of the relative focal error (fx and fy scaled alike)
  // Depth (MegaSaM-like, in the prior's scale).
  double depth_noise = 0;            // σ of the per-pixel log-normal multiplicative noise
  double depth_frame_scale = 0;      // σ of one log-normal scale factor per frame (temporal flicker)
  double depth_blur_px = 0;          // Gaussian blur σ (pixels): blurred edges, "flying" pixels
  double depth_far_m = 0;            // far clip (dataset metres); 0 = none. Sky always gets the far value
  // Masks (SAM-like).
  double mask_offset_px = 0;         // erosion (< 0) / dilation (> 0): per sequence uniform in [-k, k]
                                     //   plus per frame N(0, (k/3)²), pixels
  double mask_boundary_px = 0;       // amplitude (σ) of a smooth boundary displacement field, pixels
  double mask_drop_rate = 0;         // probability that a frame repeats the previous frame's mask
  double mask_shift_rate = 0;        // probability that a frame's mask is shifted
  double mask_shift_px = 0;          // length of such a shift, pixels (random direction)
  // Pose (AniMer+-like single-frame estimator; dataset_gen/prior_pose.h).
  double pose_rotation_deg = 0;      // σ per axis of a rotation perturbation of every joint k ≥ 1 (its own frame)
  double pose_root_deg = 0;          // σ per axis of a perturbation of the root orientation (camera frame)
  double pose_depth_error = 0;       // σ of a per-frame log-normal factor on the root's camera distance
  double pose_swap_rate = 0;         // probability that a frame's left and right legs are exchanged
  double pose_flip_rate = 0;         // probability that a frame is turned by π about the model's up axis

  static PriorSimParams AtLevel(double level);
  // Sets one parameter by its name above (ValueError for an unknown name).
  void Set(const std::string& name, double value);
  static std::vector<std::string> Names();
  void Check() const;  // ValueError unless every size is finite and >= 0 and rates <= 1
  Json ToJson() const;
};

// Which prior kinds `paw4d-gen priors` writes (pose_init: only on request, it needs GT joints).
enum class PriorKind { kCameras, kDepth, kMasks, kPoseInit };
PriorKind ParsePriorKind(const std::string& name);  // "cameras" | "depth" | "masks" | "pose_init" (UsageError otherwise)
std::string PriorKindName(PriorKind kind);

struct PriorSimOptions {
  fs::path dataset;                    // DATASET (with manifest.json)
  fs::path out;                        // PRIORS directory to write
  std::vector<std::string> sequences;  // empty: every sequence of the dataset
  uint64_t seed = 0;
  double level = 1.0;
  // Per-component levels (< 0: `level`), then single parameters by name (PriorSimParams::Set).
  double camera_level = -1, depth_level = -1, mask_level = -1, pose_level = -1;
  std::map<std::string, double> params;
  double world_scale = 0;              // > 0: fixed world scale instead of a random one
  std::vector<PriorKind> kinds = {PriorKind::kCameras, PriorKind::kDepth, PriorKind::kMasks};
  bool force = false;                  // replace an existing --out

  void Check() const;                  // UsageError / ValueError naming the option
  PriorSimParams EffectiveParams() const;
};

// ---- Per-sequence simulations (pure; `seed` is the sequence's seed) -------------------------

// Cameras of the prior: noise in the dataset's world, then the world similarity.
CameraSequence SimulateCameras(const CameraSequence& gt, const Similarity& world, const PriorSimParams& p,
                               uint64_t seed);
// One frame's depth (CV_32F, dataset metres, 0 = sky) → prior depth (CV_32F, every pixel > 0,
// in the prior's unit: × world.scale).
cv::Mat SimulateDepth(const cv::Mat& gt_depth, double world_scale, const PriorSimParams& p, uint64_t seed);
// All masks of a sequence (CV_8U 0/255) → SAM-like masks; `events` (optional) gets per frame
// "ok" | "dropped" | "shifted".
std::vector<cv::Mat> SimulateMasks(const std::vector<cv::Mat>& gt_masks, const PriorSimParams& p, uint64_t seed,
                                   std::vector<std::string>* events = nullptr);

// Writes the priors directory (OUT.partial, renamed to OUT when complete); returns its manifest.
Json SimulatePriors(const PriorSimOptions& options);

}  // namespace paw4d::gen
