#pragma once
// The ORMA pipeline behind `paw4d-recon run` (docs/reconstruction.md): per sequence, inputs
// (sequence_inputs.h) → fit world (prior_world.h) → reference stage (reference_stage.h) →
// initialisation (initialisation.h) → motion stage (fitter.h) → prediction directory
// (docs/formats/prediction.md). Callable from code; the command line lives in cmd_run.cc.
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"
#include "formats/dataset.h"
#include "model/model.h"
#include "reconstruct/fitter.h"
#include "reconstruct/initialisation.h"
#include "reconstruct/joint_output.h"
#include "reconstruct/reference_stage.h"
#include "reconstruct/sequence_inputs.h"

namespace paw4d::formats {
struct PredictionManifestFields;
}

namespace paw4d::recon {

struct RunOptions {
  fs::path seq;            // DATASET/SEQ (one sequence), or empty
  fs::path all;            // DATASET (every sequence of `split`), or empty
  formats::Split split = formats::Split::kAll;  // which sequences of `all` (formats::ParseSplit)
  fs::path priors;         // PRIORS dir, optional
  fs::path out;            // PRED dir
  fs::path config;         // JSON fit configuration, optional
  fs::path model;          // model npz; empty = built-in quadruped
  ShapePreset preset;
  std::string method_name = "ORMA";
  int fit_size = 256;      // longest image side used for fitting (pixels)
  int iterations = -1;     // override of the config (-1 = keep)
  bool no_depth = false, no_temporal = false, fit_shape = false, no_fit_shape = false, force = false;
  bool fit_offsets = false, no_fit_offsets = false;  // fit shared per-vertex offsets in the motion stage (or not)
  int offsets_start = -1;  // override of offsets_start_iteration (-1 = keep)
  double lr_offsets = -1;  // override of lr_offsets (-1 = keep)
  std::vector<std::string> weights;   // "term=value"
  std::vector<std::string> disable;   // term names
  int init_yaws = 8;       // yaw candidates of the mask/depth placement
  bool both_ends = true;   // also fit from the initial placement turned end to end, keep the better (--no-both-ends: off)
  bool ends_by_loss = false;  // --ends-by-loss: the lower final loss decides, never the direction of travel (ChooseEnd)
  JointOutputOptions joints;  // --joints regressor|map, --joint-regressor FILE (joint_output.h)
  fs::path shape;          // shape.npz of `paw4d-recon shape` (betas + offsets + scale), optional
  // The reference stage's one-view instance shape (betas + offsets + scale) for the motion stage;
  // off by default since the issue-17 dev sweep (docs/reconstruction.md "Development protocol":
  // the motion stage's shared β from the preset reaches a higher IoU3D on dev).
  bool reference_shape = false;
  bool no_reference_shape = false;  // explicit off (the default; contradicts reference_shape)
  bool no_rsc = false;     // no L_RSC (the default weight is 0 since the dev sweep; --weight rsc=0.5 turns it on)
  int reference_frame = -1;  // -1 = automatic (shape_stage.h ChooseReferenceFrame)
  int rsc_refine_iterations = 100;  // epochs of the second motion pass (RSC re-baked, fused shape), taken out of iterations
  int shape_frames = 1;    // frames whose depth the multi-frame reference shape fuses (1 = the reference frame only)
  double animal_size = 1.0;  // assumed animal size over its species preset's: sets the estimated world scale
  bool metric_fit_world = false;  // metric Z-up cameras fit in metres and +Z (not equivariant; prior_world.h)

  void Check() const;      // UsageError naming the option
};

// `--iterations` counts the epochs of the whole motion stage. With the RSC second pass (features
// baked on the reference frame) the second pass gets min(refine_iterations, total / 2) of them and
// the first pass the rest; one pass gets them all.
struct EpochSplit {
  int first = 0, second = 0;
};
EpochSplit SplitEpochs(int total, int refine_iterations);

// Builds the effective fit configuration: defaults, then --config, then flags.
FitConfig EffectiveConfig(const RunOptions& options);

// Everything one sequence's reconstruction produced, in the fit world, plus the map to the input
// world (in.world) in which the prediction is written.
struct SequenceReconstruction {
  SequenceInputs in;
  ReferenceStageResult ref;
  SequenceFitResult fit;
  double scale = 1.0;          // model scale in the fit world
  MatX3d offsets;
  std::string shape_source;
  Json prior_world = Json::object();  // PrepareFitWorld's report
  Json fused_shape = Json::object();  // the multi-frame reference shape's report (empty when not used)
  Json both_ends = Json::object();    // --both-ends: both fits' final losses and which was kept (else empty)
  int passes = 1;
};

// Reconstructs one sequence folder (no files written). `stage` (optional) names the stage being
// run ("inputs", "prior world", "reference stage", "initialisation", "motion stage"), so that a
// caller that catches an error knows where it came from.
SequenceReconstruction ReconstructSequence(const fs::path& seq_dir, const RunOptions& options, const FitConfig& config,
                                           const model::ArticulatedModel& model, std::string* stage = nullptr);

// The manifest fields every prediction of `model` written by paw4d-recon shares (`run` and
// `oracle-fit`): its version, world-frame meshes placed in the world, metric, root-joint
// trajectory, and the joints' layout of `joints` (joint_output.h: the regressed rig joints in the
// dataset's SMAL-35 layout, or the model's own with the name map; docs/metrics.md "PA-MPJPE").
formats::PredictionManifestFields ReconManifestFields(const model::ArticulatedModel& model, const JointWriter& joints);

// Runs the command; returns the number of sequences that failed. With --all a sequence whose
// reconstruction throws (bad files, too little reference geometry, ...) or diverges is listed in
// the manifest's failed_sequences ({stage, error, hint}) and the others go on; with --seq its
// error is thrown (a usage error always is).
int RunRecon(const RunOptions& options);

}  // namespace paw4d::recon
