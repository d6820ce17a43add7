#pragma once
// The fit world of a sequence whose priors are not metric and Z-up (docs/reconstruction.md,
// "Estimated priors"):
//
// * Depth that does not share the cameras' scale (the dataset's cameras with MegaSaM depth, or
//   prior cameras with the dataset's metric depth) is calibrated by one factor per sequence:
//   multi-view consistency of the static background under the cameras (CalibrateDepthScale), or,
//   when the cameras do not move enough to tell, the size of the model (ModelSizeScale).
// * Prior cameras of arbitrary scale and world (MegaSaM) are kept as they are: the fit runs in
//   their world, rotated so that the estimated ground normal is +Z (EstimateGroundUp) and divided
//   by the estimated world scale s (input units per metre, from the size of the metric model on
//   the reference frame's depth). The metric model keeps its metric shape; s is the one world
//   scale. Every metric setting of the fit (learning rates in metres, temporal weights in m²,
//   distance thresholds of the shape stage) therefore keeps its meaning. The outputs are mapped
//   back (x_input = s·R·x_fit): the prediction lives in the prior cameras' world.
#include <optional>

#include "model/model.h"
#include "reconstruct/sequence_inputs.h"

namespace paw4d::recon {

// Ground normal (unit, pointing towards the cameras) of the background depth of every frame
// (pixels off the animal, not at the far value), by a trimmed plane fit; nullopt when fewer than
// 300 background points or no dominant plane. `report` gets the figures.
std::optional<Vec3d> EstimateGroundUp(const SequenceInputs& in, Json* report);

// Factor c such that c·depth agrees with the cameras (their unit per depth unit): a search over
// log c of the median relative disagreement of background points re-projected between frame
// pairs; nullopt when the minimum is not clearly better than other values (a static or purely
// rotating camera cannot tell the scale).
std::optional<double> CalibrateDepthScale(const SequenceInputs& in, Json* report);

// Scale s of the similarity aligning the model (`betas`, mean pose, metric; oriented with
// `rotation`) onto the back-projected depth of `frame`: depth units per model metre.
double ModelSizeScale(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const SequenceInputs& in,
                      int frame, const Mat3d& rotation, Json* report);

// Decides and applies the depth calibration and the fit world (in->world; cameras and depth of
// in->frames are then in the fit world; the pose prior is placed again). Returns the report
// recorded under fit_log "prior_world" and the manifest's inputs.
Json PrepareFitWorld(SequenceInputs* in, const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                     int reference_frame);

}  // namespace paw4d::recon
