#pragma once
// `paw4d-recon fit-joint-regressor`: learns the joint regressor of a model (model/joint_regressor.h)
// from oracle fits of a DEVELOPMENT dataset (docs/reconstruction.md, "Joints"). Training pairs:
// every frame's model mesh of `paw4d-recon oracle-fit` (the model fitted to that frame's GT mesh,
// posed from the prediction's params.npz) and the frame's GT rig joints (DATASET/<seq>/joints.npy),
// same world. The support size K and the ridge λ are chosen by cross-validation over whole
// sequences (folds: sequences in name order, sequence k in fold k mod N), the regressor is then
// refitted on every sequence. The file records the dataset (path, manifest SHA-256, seed), the
// sequences, the frame count, the oracle predictions' options, the selection table and the
// held-out errors (world joint error; PA-MPJPE against the name map of model/joint_map.h).
#include <string>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/types.h"
#include "model/joint_regressor.h"
#include "model/model.h"

namespace paw4d::recon {

// One sequence's training frames (vertices = the oracle's posed model, joints = GT rig joints)
// and the model's own joints of the same fits (the map comparison).
struct JointTrainingSequence {
  std::string name, species;
  double oracle_chamfer = 0;         // the oracle fit's final Chamfer (metres)
  std::vector<model::JointTrainingFrame> frames;
  std::vector<MatX3d> model_joints;  // T×(J_model×3), world
};

struct FitJointRegressorOptions {
  fs::path dataset;                        // DATASET: GT joints, manifest (seed), sequences' species
  std::vector<fs::path> oracle;            // oracle-fit prediction directories (repeatable)
  fs::path out;                            // the paw4d.joint_regressor file to write
  std::vector<int> supports = {8, 16, 32, 64};     // K candidates
  std::vector<double> ridges = {0.0, 1e-5, 1e-4};  // λ candidates (m²)
  std::vector<double> keeps = {1.0, 0.8, 0.6};     // trimmed-LS kept fractions (JointRegressorFitOptions::keep)
  // Sequences whose oracle fit is worse than this (oracle_report.json: the last Chamfer, metres)
  // are left out: their model is not on the animal (a flipped start, a leg in the wrong place).
  double max_oracle_chamfer = 0.03;
  int folds = 4;                           // cross-validation folds over sequences (>= 2)
  fs::path model;                          // model npz; empty = the built-in quadruped
  void Check() const;                      // UsageError naming the option
};

// Reads every sequence of the oracle predictions that the dataset has, with GT joints. Errors
// name the file: a prediction that is not an oracle fit of this model (vertex count, params),
// a sequence the dataset lacks, a frame count that differs.
std::vector<JointTrainingSequence> ReadJointTrainingSequences(const fs::path& dataset, const std::vector<fs::path>& oracle,
                                                              const model::ArticulatedModel& model);

// Mean PA-MPJPE (mm) of `pred` (frames of P×3) against `gt` (frames of G×3) over the pairs
// (pred index, gt index): per frame Umeyama Sim(3) of the pairs, mean distance, as paw4d-eval.
double MeanPaMpjpeMm(const std::vector<MatX3d>& pred, const std::vector<MatX3d>& gt,
                     const std::vector<std::pair<int, int>>& pairs);

// Cross-validation over sequences for every (K, λ, keep) of `options`; returns the table (one row
// per candidate: held-out median and mean, training mean joint error, mm) and sets *best to the
// lowest held-out MEDIAN (robust to held-out frames whose oracle model misses the animal, which
// no regressor can fix and which would otherwise decide the choice).
Json CrossValidateJointRegressor(const model::ArticulatedModel& model, const std::vector<JointTrainingSequence>& seqs,
                                 const std::vector<std::string>& joint_names, const FitJointRegressorOptions& options,
                                 model::JointRegressorFitOptions* best);

// Writes options.out; returns the regressor.
model::JointRegressor RunFitJointRegressor(const FitJointRegressorOptions& options);

}  // namespace paw4d::recon
