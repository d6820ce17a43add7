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
//   the reference frame's depth, EstimateWorldScale). The metric model keeps its metric shape; s is the one world
//   scale. Every metric setting of the fit (learning rates in metres, temporal weights in m²,
//   distance thresholds of the shape stage) therefore keeps its meaning. The outputs are mapped
//   back (x_input = s·R·x_fit): the prediction lives in the prior cameras' world.
// * Every run (the dataset's metric cameras too) turns its fit world about +Z so that the
//   reference camera looks along +y: the heading candidates of the initialisation and the shape
//   stage's starting rotations are then the same relative to the view in any world.
// * By default the dataset's metric cameras also get the estimated up and world scale: the fit's
//   settings in metres (learning rates, temporal weights, the shape stage's distances, the
//   metric model at scale 1) make it sensitive to the world's scale and tilt, so only the same
//   estimated fit world makes a run on priors in a moved world the dataset-camera run moved.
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
// `rotation`, the fit world's axes in the input world) onto the back-projected depth of `frame`:
// depth units per model metre. The alignment runs in the fit world's axes.
double ModelSizeScale(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const SequenceInputs& in,
                      int frame, const Mat3d& rotation, Json* report);

// The world scale of priors without a metric anchor (input units per metre): ModelSizeScale s0,
// times the size of the shape stage's fit in the world of s0 over the preset's (the stage absorbs
// the preset pose's and the partial view's misfit), over `animal_size`, the assumed size of the
// animal relative to its preset (1: the preset is the animal's size). `in` in the input world with
// calibrated depth; `rotation` the fit world's axes.
double EstimateWorldScale(const model::ArticulatedModel& model, const Eigen::VectorXd& betas, const SequenceInputs& in,
                          int frame, const Mat3d& rotation, double animal_size, Json* report);

// Decides and applies the depth calibration and the fit world (in->world; cameras and depth of
// in->frames are then in the fit world; the pose prior is placed again). `animal_size` as for
// EstimateWorldScale. `equivariant`: metric Z-up cameras (the dataset's) get the fit world that
// priors get, up from the ground plane and scale from the model's size on the depth, both
// estimated from the scene; the fit world then depends on the scene only, not on the world it is
// written in, and a run on level-0 priors (the dataset in a similarity-moved world) is the
// dataset-camera run moved. false: metric cameras keep metres and +Z (only the heading turns).
// Returns the report recorded under fit_log "prior_world" and the manifest's inputs.
Json PrepareFitWorld(SequenceInputs* in, const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                     int reference_frame, double animal_size = 1.0, bool equivariant = true);

// Yaw about +Z of the fit world (whose axes in the input world are `up_rotation`) that makes the
// reference camera `frame` look along +y; identity for a camera looking straight down.
Mat3d CanonicalHeading(const SequenceInputs& in, int frame, const Mat3d& up_rotation, Json* report);

}  // namespace paw4d::recon
