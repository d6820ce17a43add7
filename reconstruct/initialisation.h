#pragma once
// Initial per-frame parameters of the motion stage when the priors have no pose
// (docs/reconstruction.md, "Inputs and initialisation").
#include <cstdint>
#include <string>
#include <vector>

#include "model/model.h"
#include "reconstruct/fitter.h"

namespace paw4d::recon {

// The initial shape: the species preset of meta.json (else the pose prior's betas), the model
// mean, or a named preset.
struct ShapePreset {
  enum class Kind { kAuto, kMean, kNamed } kind = Kind::kAuto;
  std::string name;                                   // kNamed only
  static ShapePreset Parse(const std::string& text);  // "auto" | "mean" | a preset name (UsageError when empty)
  std::string ToString() const;
};

// Betas of `preset` for a sequence of `species`; with kAuto and no preset of that species,
// `pose_prior_betas` when it has the model's size, else the mean. `source` says which.
Eigen::VectorXd InitialBetas(const model::ArticulatedModel& model, const ShapePreset& preset, const std::string& species,
                             const Eigen::VectorXd& pose_prior_betas, std::string* source);

// Score of a heading candidate on one frame: the IoU of its hard `coverage` with the observed
// `mask`, where a pixel of both counts as shared only if the candidate's rendered planar depth is
// within `depth_tolerance` of the observed depth (fit-world units; observed depth 0, NaN or an
// empty `observed_depth` never contradicts). Without depth it is the mask IoU. Why: a heading and
// its mirror through the view plane (or a shorter body turned towards the camera) have nearly the
// same silhouette; the depth tells which end is near (the dev bear: mask IoU chose a heading 95°
// or 140° off, docs/reconstruction.md "Level 0"). ValueError when the sizes differ.
double DepthConsistentIoU(const std::vector<uint8_t>& coverage, const std::vector<double>& rendered_depth,
                          const std::vector<uint8_t>& mask, const std::vector<double>& observed_depth,
                          double depth_tolerance);
// depth_tolerance of the heading candidates, as a fraction of the rest model's length (the
// largest side of its bounding box): scale-free, so the same candidate wins in any world scale.
inline constexpr double kHeadingDepthTolerance = 0.1;

// Rest pose placed by each frame's mask and depth: translation from the unprojected mask
// centroid, heading from the best yaw about the fit world's +Z among `num_yaws` candidates by
// DepthConsistentIoU, chosen jointly over frames (Viterbi with a penalty on heading changes).
// `scale` is the model scale of the fit. Returns fit-world parameters.
std::vector<FrameParams> InitialiseFromMasks(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                             const std::vector<FrameObservation>& frames, int num_yaws,
                                             double scale = 1.0);

// `init` turned end to end: each frame's root rotation turned by π about the fit world's +Z (up)
// through the rest model's bounding-box centre, so the body keeps its place and its silhouette's
// outline while head and tail swap. The joints (pose rows 1..) are kept. The mask/depth placement
// can start an animal head-to-tail (5 of the 19 dev fits); `--both-ends` (the default) fits from both.
std::vector<FrameParams> TurnedEndToEnd(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                        double scale, const std::vector<FrameParams>& init);

// How a fitted motion travels relative to the body's heading, in the fit world (z up; the model
// frame has x forward). `path_length`: the root's horizontal path, Σ_t ‖t_{t+1} − t_t‖ over the
// frames' translations (fit-world units). `agreement` = Σ_t v_t·f_t / Σ_t ‖v_t‖ in [−1, 1] over the
// interior frames, v_t = (t_{t+1} − t_{t−1})/2 the horizontal velocity and f_t the model's +x turned
// by the frame's root rotation, on the ground plane: +1 head first, −1 tail first, near 0 sideways
// or turning on the spot; 0 for fewer than 3 frames or no motion.
struct TravelDirection {
  double path_length = 0;
  double agreement = 0;
};
TravelDirection TravelAlongHeading(const std::vector<FrameParams>& frames);

// Which of `--both-ends`' two fits to keep. A diverged fit never wins. When both fits travel at
// least kTravelMinBodyLengths body lengths along their body axis (|agreement| ≥ kTravelMinAgreement)
// in opposite senses, the one moving head first is kept: quadrupeds walk, trot and gallop forwards,
// and a bushy tail can make the tail-first fit's silhouette loss the lower (two dev foxes). Otherwise
// (standing, turning on the spot, sideways, short sequences; `travel_decides` false: --ends-by-loss)
// the lower final loss decides.
// Thresholds chosen on the dev set (docs/reconstruction.md "Both ends: the direction of travel").
inline constexpr double kTravelMinBodyLengths = 0.5;
inline constexpr double kTravelMinAgreement = 0.5;
struct EndChoice {
  bool keep_turned = false;
  const char* decided_by = "loss";  // "loss" | "direction of travel" | "divergence"
};
EndChoice ChooseEnd(double loss_initial, bool diverged_initial, const TravelDirection& travel_initial,
                    double loss_turned, bool diverged_turned, const TravelDirection& travel_turned,
                    double body_length, bool travel_decides = true);

// Centre of the rest-pose model's bounding box (model units × `scale`), its half extent and
// its root joint.
Vec3d ModelCentre(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, double scale, Vec3d* half_extent,
                  Vec3d* root);

}  // namespace paw4d::recon
