// paw4d-recon oracle-fit: the command line of RunOracleFit (reconstruct/oracle_fit.h). A
// DIAGNOSTIC that reads the GT meshes, not a reconstruction method.
#include <memory>
#include <string>

#include "cli/cli.h"
#include "formats/dataset.h"
#include "reconstruct/commands.h"
#include "reconstruct/oracle_fit.h"

namespace paw4d::recon {

void AddOracleFitCommand(CLI::App& app) {
  auto opts = std::make_shared<OracleFitOptions>();
  auto preset = std::make_shared<std::string>("auto");
  auto split = std::make_shared<std::string>(formats::SplitName(opts->split));
  CLI::App* cmd = app.add_subcommand(
      "oracle-fit",
      "DIAGNOSTIC, NOT A METHOD: the model ceiling. READS THE GROUND-TRUTH WORLD MESHES (DATASET/<seq>/mesh/*.ply) and "
      "fits the articulated model to them directly in 3D (no images): one shape (betas) per sequence, per-frame pose, "
      "global orientation and translation, with --offsets also per-vertex rest offsets shared by the frames. Writes a "
      "prediction directory for paw4d-eval whose scores bound what any fit of this model can reach "
      "(docs/reconstruction.md, 'Model ceiling').");
  cmd->add_option("DATASET", opts->dataset, "dataset folder with GT world meshes (docs/formats/dataset.md)")->required();
  cmd->add_option("--out", opts->out, "prediction directory to write (docs/formats/prediction.md); its manifest says oracle")->required();
  AddListOption(cmd, "--sequence", &opts->sequences, "NAME: fit only this sequence (repeatable); default: every sequence of --split");
  cmd->add_option("--split", *split, "without --sequence: eval | ablation | all")->default_val("all")->check(CLI::IsMember({"eval", "ablation", "all"}));
  cmd->add_flag("--offsets", opts->fit.offsets, "also fit per-vertex rest-frame offsets shared by all frames (ARAP per frame, pooled by least squares), then refit the poses");
  cmd->add_option("--model", opts->model, "articulated model .npz (docs/formats/model.md); default: the built-in quadruped");
  cmd->add_option("--preset", *preset, "initial shape: a preset name of the model, 'auto' (species of meta.json) or 'mean'")->default_val("auto");
  cmd->add_option("--method-name", opts->method_name, "method name in the manifest; default: 'Model ceiling (oracle: fit to GT meshes, beta + pose[ + offsets])'");
  cmd->add_option("--samples", opts->samples, "area-weighted GT surface samples per frame (>= 100)")->default_val(5000);
  cmd->add_option("--first-frame-iterations", opts->fit.first_frame_iterations, "Adam iterations on frame 0 (betas, pose, translation), the start iterations included")->default_val(400);
  cmd->add_option("--start-iterations", opts->fit.start_iterations, "Adam iterations on frame 0 from each of the 5 starting placements (the multi-start rigid alignment; the upright rest pose along the GT principal horizontal axis + 0/90/180/270 deg) before the best is fitted on; part of --first-frame-iterations")->default_val(400);
  cmd->add_option("--frame-iterations", opts->fit.frame_iterations, "Adam iterations per later frame (pose, translation; started from the previous frame)")->default_val(100);
  cmd->add_option("--joint-iterations", opts->fit.joint_iterations, "Adam iterations of the joint fit (shared betas, every frame's pose and translation; again after --offsets)")->default_val(300);
  cmd->add_option("--arap-iterations", opts->fit.arap.iterations, "with --offsets: ARAP local-global iterations per frame (>= 1)")->default_val(15);
  const auto joints = AddJointOptions(cmd, &opts->joints);
  cmd->callback([opts, preset, split, joints]() {
    opts->split = formats::ParseSplit(*split);
    opts->joints.source = ParseJointSource(*joints);
    opts->preset = ShapePreset::Parse(*preset);
    RunOracleFit(*opts);
  });
}

}  // namespace paw4d::recon
