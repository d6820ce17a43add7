#pragma once
// DIAGNOSTIC, NOT A METHOD: the model ceiling (issue 17; docs/reconstruction.md, "Model ceiling").
// It READS THE GROUND-TRUTH WORLD MESHES of a dataset (DATASET/<seq>/mesh/*.ply) and fits the
// articulated model to them directly in 3D (no rendering, no images): one shape β shared by all
// frames of a sequence, per-frame pose (global orientation included) and translation, then
// optionally per-vertex rest-frame offsets shared by all frames (the shape stage's ARAP
// refinement, pooled over the frames). The scores of its prediction bound what any fit of this
// model with this parameterisation can reach on the data: what the ceiling misses is the
// model's, not the fitter's, error.
//
// Stages per sequence (all fits: Adam with exact gradients through model::Backward on the
// trimmed bidirectional Chamfer of shape_stage.h's ChamferTarget, targets = area-weighted
// samples of the GT surface):
//   1. frame 0: the species preset (meta.json) at the GT centroid, the shape stage's multi-start
//      rigid alignment (24 cube rotations, no scale: the built-in model is metric) and the
//      upright rest pose turned to the GT's principal horizontal axis (+0, 90, 180, 270°); β,
//      pose and translation fitted (FitModelToPoints) from each of the 5 starts, the best start
//      (lowest Chamfer) fitted on;
//   2. frames 1 … T−1 in order: pose and translation from the previous frame's result, β fixed;
//   3. joint fit of the shared β and every frame's pose and translation (mean loss over frames,
//      step sizes decayed ×0.1 over the run);
//   4. with offsets: ARAP refinement of every frame's posed model towards its GT samples, the
//      rest-frame offsets that reproduce them pooled into one per-vertex least-squares offset,
//      then the joint fit of stage 3 again with the offsets fixed.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/types.h"
#include "formats/dataset.h"
#include "formats/dataset_layout.h"
#include "model/model.h"
#include "reconstruct/initialisation.h"
#include "reconstruct/joint_output.h"
#include "reconstruct/shape_stage.h"

namespace paw4d::recon {

// The fit itself (library, no files).
struct OracleFitSettings {
  int first_frame_iterations = 400;  // stage 1 Adam iterations (the start iterations included)
  int start_iterations = 400;        // stage 1: iterations from each of the 5 starts before choosing
  int frame_iterations = 100;        // stage 2, per frame
  int joint_iterations = 300;        // stage 3 (and again after the offsets)
  double learning_rate = 0.02;       // Adam step of β and pose (radians); stage 3 starts here
  double translation_rate = 0.005;   // Adam step of translation (metres)
  double warmup_keep = 0.9;          // trimmed-Chamfer kept fraction, stages 1–2 (robust start)
  double keep = 1.0;                 // stages 3–4: the plain symmetric mean (the eval's Chamfer)
  bool offsets = false;              // stage 4
  ArapOptions arap;                  // stage 4 per frame (use_view stays off: the GT is complete)
};

struct OracleSequenceFit {
  Eigen::VectorXd betas;                    // B, shared by all frames
  std::vector<model::ModelParams> frames;   // T: betas, pose (J×3), translation, scale, offsets
  MatX3d offsets;                           // V×3 rest-frame offsets (zero without stage 4)
  Json report = Json::object();             // Chamfer after each stage, iterations, timings
};

// Fits `model` to `targets` (T frames of GT surface points, world frame, metres) starting from
// `init_betas` (size B). Throws ValueError for an empty sequence or bad target geometry
// (CheckReferenceGeometry), and for non-finite gradients.
OracleSequenceFit FitModelToPointSequence(const model::ArticulatedModel& model, const std::vector<MatX3d>& targets,
                                          const Eigen::VectorXd& init_betas, const OracleFitSettings& settings);

// Where the fitted model still differs from the GT mesh, by body part (torso, head, front legs,
// hind legs, tail: each model vertex belongs to the part of its largest skinning weight, joints
// by their SMAL-35 index): mean distance model vertex → GT surface samples and GT sample → model
// surface (attributed to the part of the nearest model vertex), metres, over all frames; with
// `gt_joints` (T×J_gt×3 world, may be empty) and the joint map, the mean world-frame distance of
// mapped joints per part (no alignment: the fit is in the GT world).
Json CeilingResidualsByPart(const model::ArticulatedModel& model, const OracleSequenceFit& fit,
                            const std::vector<MatX3d>& targets, const std::vector<MatX3d>& gt_joints);

// The GT rig joints of a dataset sequence (DATASET/<seq>/joints.npy, T×J×3 world metres); empty
// when the sequence has none; FormatError naming the file for another shape.
std::vector<MatX3d> ReadGtJoints(const formats::SequenceLayout& seq, int frames);

// The command `paw4d-recon oracle-fit` (cmd_oracle_fit.cc).
struct OracleFitOptions {
  fs::path dataset;                      // DATASET (manifest.json, <seq>/mesh/*.ply, meta.json)
  fs::path out;                          // PRED directory to write (docs/formats/prediction.md)
  std::vector<std::string> sequences;    // empty = every sequence of `split`
  formats::Split split = formats::Split::kAll;  // which sequences without `sequences` (formats::ParseSplit)
  fs::path model;                        // model npz; empty = built-in quadruped
  ShapePreset preset;                    // initial β: auto (species of meta.json) | mean | name
  std::string method_name;               // empty = the default name (with or without offsets)
  int samples = 5000;                    // GT surface samples per frame (area-weighted)
  OracleFitSettings fit;
  JointOutputOptions joints;             // joints.npy: regressed rig joints (default) or the model's (joint_output.h)

  void Check() const;                    // UsageError naming the option
};

// The manifest's method name when --method-name is not given.
std::string DefaultOracleMethodName(bool offsets);

// Writes PRED (one folder per sequence: mesh/, joints.npy, trajectory.npy, params.npz,
// oracle_report.json; manifest.json last). Any sequence's bad input (missing or unreadable GT
// mesh, NaN vertices, wrong vertex count) is an error naming the file: nothing is written for a
// dataset the ceiling cannot be measured on.
void RunOracleFit(const OracleFitOptions& options);

}  // namespace paw4d::recon
