#pragma once
// Initial per-frame parameters of the motion stage when the priors have no pose
// (docs/reconstruction.md, "Inputs and initialisation").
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

// Rest pose placed by each frame's mask and depth: translation from the unprojected mask
// centroid, heading from the best-IoU yaw about the fit world's +Z among `num_yaws` candidates,
// chosen jointly over frames (Viterbi with a penalty on heading changes). `scale` is the model
// scale of the fit. Returns fit-world parameters.
std::vector<FrameParams> InitialiseFromMasks(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                             const std::vector<FrameObservation>& frames, int num_yaws,
                                             double scale = 1.0);

// Centre of the rest-pose model's bounding box (model units × `scale`), its half extent and
// its root joint.
Vec3d ModelCentre(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, double scale, Vec3d* half_extent,
                  Vec3d* root);

}  // namespace paw4d::recon
