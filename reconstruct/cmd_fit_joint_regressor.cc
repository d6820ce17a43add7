// paw4d-recon fit-joint-regressor: the command line of RunFitJointRegressor
// (reconstruct/joint_regressor_fit.h), and the --joints options `run` and `oracle-fit` share.
#include <memory>
#include <string>

#include "cli/cli.h"
#include "reconstruct/commands.h"
#include "reconstruct/joint_regressor_fit.h"

namespace paw4d::recon {

std::shared_ptr<std::string> AddJointOptions(CLI::App* cmd, JointOutputOptions* joints) {
  auto source = std::make_shared<std::string>(JointSourceName(joints->source));
  cmd->add_option("--joints", *source,
                  "joints.npy: 'regressor' = the built-in animals' rig joints regressed from the mesh by the learned "
                  "joint regressor (the dataset's SMAL-35 layout, joint_layout smal35); 'map' = the model's own joints "
                  "paired with the rigs' by name (joint_layout custom, 32 joints; the comparison); docs/reconstruction.md "
                  "'Joints'")
      ->default_val("regressor")
      ->check(CLI::IsMember({"regressor", "map"}));
  cmd->add_option("--joint-regressor", joints->regressor,
                  "paw4d.joint_regressor file (docs/formats/joint_regressor.md) learned for this model's mesh; default: "
                  "the one shipped for the built-in quadruped (model/data/quadruped_joint_regressor.json); with another "
                  "--model and none given, the model's joints with the map are written (a warning)");
  return source;
}

void AddFitJointRegressorCommand(CLI::App& app) {
  auto opts = std::make_shared<FitJointRegressorOptions>();
  auto oracle = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand(
      "fit-joint-regressor",
      "Learn the joint regressor of the model (each rig joint a sparse convex combination of mesh vertices: w >= 0, "
      "sum 1, so joints move exactly with any similarity of the mesh) from oracle fits of a DEVELOPMENT dataset: "
      "every frame's oracle-fit model mesh (its params.npz) paired with the frame's GT rig joints (joints.npy). "
      "Support K (the vertices with the smallest mean distance to the joint) and ridge are chosen by cross-validation "
      "over whole sequences, then the regressor is refitted on all of them; weights by non-negative least squares "
      "(Lawson-Hanson). Writes a paw4d.joint_regressor file with the provenance and the held-out errors "
      "(docs/reconstruction.md 'Joints'). Never run it on the eval set.");
  cmd->add_option("--dataset", opts->dataset, "the development dataset the oracle fits were made on (GT joints.npy, manifest)")->required();
  AddListOption(cmd, "--oracle", oracle.get(),
                "PRED: a paw4d-recon oracle-fit prediction directory of --dataset (repeatable; a sequence in several is "
                "taken from the first)",
                false)
      ->required();
  cmd->add_option("--out", opts->out, "the paw4d.joint_regressor JSON file to write")->required();
  cmd->add_option("--support", opts->supports, "K: candidate vertices per joint to try (space or comma separated)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--ridge", opts->ridges,
                  "lambda: ridge penalties lambda*|w|^2 (m^2, added to the mean squared joint residual) to try (space or comma separated)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--keep", opts->keeps,
                  "trimmed least squares: kept fractions of the frames (per joint, smallest residuals, 3 refits) to try "
                  "(space or comma separated; 1 = plain least squares)")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--max-oracle-chamfer", opts->max_oracle_chamfer,
                  "leave out sequences whose oracle fit's final Chamfer (oracle_report.json) exceeds this (metres): their "
                  "model is not on the animal")
      ->default_val(0.03);
  cmd->add_option("--folds", opts->folds, "cross-validation folds over sequences (>= 2)")->default_val(4);
  cmd->add_option("--model", opts->model, "articulated model .npz the oracle fits used (docs/formats/model.md); default: the built-in quadruped");
  cmd->callback([opts, oracle]() {
    opts->oracle.assign(oracle->begin(), oracle->end());
    RunFitJointRegressor(*opts);
  });
}

}  // namespace paw4d::recon
