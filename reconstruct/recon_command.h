#pragma once
// `paw4d-recon run`: inputs (dataset / priors), initialisation, the fit, and the prediction
// directory (docs/reconstruction.md, docs/formats/prediction.md).
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "model/model.h"
#include "reconstruct/fitter.h"

namespace paw4d::recon {

struct RunOptions {
  fs::path seq;            // DATASET/SEQ (one sequence), or empty
  fs::path all;            // DATASET (every sequence of `split`), or empty
  std::string split = "all";  // eval | ablation | all
  fs::path priors;         // PRIORS dir, optional
  fs::path out;            // PRED dir
  fs::path config;         // JSON fit configuration, optional
  fs::path model;          // model npz; empty = built-in quadruped
  std::string preset = "auto";  // shape preset name | auto (species of meta.json) | mean
  std::string method_name = "ORMA";
  int fit_size = 256;      // longest image side used for fitting (pixels)
  int iterations = -1;     // override of the config (-1 = keep)
  bool no_depth = false, no_temporal = false, fit_shape = false, force = false;
  std::vector<std::string> weights;   // "term=value"
  std::vector<std::string> disable;   // term names
  int init_yaws = 8;       // yaw candidates of the mask/depth placement
  fs::path shape;          // shape.npz of `paw4d-recon shape` (betas + offsets + scale), optional
  bool no_reference_shape = false;  // ablation: keep the preset shape (no shape stage result)
  bool no_rsc = false;     // ablation: no L_RSC
  int reference_frame = -1;  // -1 = automatic (shape_stage.h ChooseReferenceFrame)
  int rsc_refine_iterations = 100;  // RSC baked on the reference frame: epochs of the second pass (0 = one pass)
};

// Registers the `run` subcommand on `app`.
void AddRunCommand(CLI::App& app);

// Runs the command; returns the number of sequences that failed (diverged).
int RunRecon(const RunOptions& options);

// Builds the effective fit configuration: defaults, then --config, then flags.
FitConfig EffectiveConfig(const RunOptions& options);

// The observations of one sequence at fitting resolution plus what the output needs.
struct SequenceInputs {
  std::string name, species;
  int width = 0, height = 0;           // full image size
  std::vector<Camera> cameras;         // full-size cameras
  std::vector<FrameObservation> frames;  // at fit resolution
  std::vector<fs::path> rgb_files;
  bool has_pose_init = false;
  std::vector<FrameParams> pose_init;  // world frame, when has_pose_init
  Eigen::VectorXd pose_init_betas;
  Json sources = Json::object();       // input -> where it came from
  bool uses_gt_cameras = true;
  fs::path prior_dir;                  // PRIORS/<seq> when the priors have this sequence
  Json priors = Json::object();        // its manifest entry ("features", "reference_mesh", ...)
};
SequenceInputs LoadSequenceInputs(const fs::path& seq_dir, const fs::path& priors, int fit_size, double edge_eps,
                                  const model::ArticulatedModel& model);

// Rest pose placed by each frame's mask and depth: translation from the unprojected mask
// centroid, heading from the best-IoU yaw among `num_yaws` candidates, chosen jointly over
// frames (Viterbi with a penalty on heading changes). Returns world-frame parameters.
std::vector<FrameParams> InitialiseFromMasks(const model::ArticulatedModel& model, const Eigen::VectorXd& betas,
                                             const std::vector<FrameObservation>& frames, int num_yaws);

}  // namespace paw4d::recon
