// paw4d-recon shape: the command line of RunShapeCommand (reconstruct/shape_command.h).
#include <memory>
#include <string>

#include "reconstruct/commands.h"
#include "reconstruct/shape_command.h"

namespace paw4d::recon {

void AddShapeCommand(CLI::App& app) {
  auto opts = std::make_shared<ShapeCommandOptions>();
  auto preset = std::make_shared<std::string>("auto");
  CLI::App* cmd = app.add_subcommand("shape", "Instance-specific shape stage: fit betas and per-vertex offsets to a reference frame's depth or a reference mesh (docs/reconstruction.md, 'Shape stage').");
  cmd->add_option("--seq", opts->seq, "sequence folder DATASET/SEQ (cameras.json, mask/, depth/, meta.json)")->required();
  cmd->add_option("--out", opts->out, "output directory for shape.npz and shape_report.json")->required();
  cmd->add_option("--reference-mesh", opts->reference_mesh, "imported reference mesh (.ply/.obj/.glb, scale-free; docs/formats/priors.md); default: back-projected depth of the reference frame");
  cmd->add_option("--model", opts->model, "articulated model .npz (docs/formats/model.md); default: the built-in quadruped");
  cmd->add_option("--preset", *preset, "initial shape: a preset name of the model, 'auto' (species of meta.json) or 'mean'")->default_val("auto");
  cmd->add_option("--frame", opts->frame, "reference frame (0-based); -1 = first frame with the mask away from the border and a large area")->default_val(-1);
  cmd->add_option("--stride", opts->stride, "pixel stride of the depth back-projection (>= 1)")->default_val(2)->check(CLI::PositiveNumber);
  cmd->add_option("--iterations", opts->iterations, "model-fit Adam iterations (>= 0)")->default_val(200)->check(CLI::NonNegativeNumber);
  cmd->add_option("--arap-iterations", opts->arap_iterations, "ARAP local-global iterations (0 = no vertex refinement)")->default_val(15)->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-points", opts->max_points, "reference points used (evenly subsampled, >= 50)")->default_val(4000)->check(CLI::Range(50, 1000000));
  cmd->callback([opts, preset]() {
    opts->preset = ShapePreset::Parse(*preset);
    RunShapeCommand(*opts);
  });
}

}  // namespace paw4d::recon
