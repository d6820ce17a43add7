// paw4d-gen model: writes the built-in procedural quadruped model (docs/model.md) as a
// SMAL-format npz (docs/formats/model.md); `paw4d-gen model pose` poses a model file with one
// fit's parameters (a converted SMAL fit) into a mesh.
#include <string>

#include "core/errors.h"
#include "core/log.h"
#include "core/mesh.h"
#include "dataset_gen/commands.h"
#include "model/model.h"
#include "model/params_io.h"

namespace paw4d::gen {

struct ModelCommandOptions {
  std::string out;     // .npz path
  std::string preset;  // empty = keep the mean shape as template
};

// Builds the model; with a preset, bakes that preset's shape into v_template (and J_regressor
// stays valid because it regresses from vertices) so the file's zero shape is that species.
void RunModelCommand(const ModelCommandOptions& options) {
  if (options.out.empty()) throw UsageError("", "--out is required", "pass e.g. --out quad.npz");
  model::ArticulatedModel m = model::BuildQuadrupedModel();
  if (!options.preset.empty()) {
    const Eigen::VectorXd beta = m.Preset(options.preset);  // ValueError lists the presets
    const Eigen::VectorXd offset = m.shapedirs * beta;
    for (int v = 0; v < m.num_vertices(); ++v)
      for (int c = 0; c < 3; ++c) m.v_template(v, c) += offset(3 * v + c);
    // The presets are relative to the mean shape: shift them so they stay the same animals.
    for (auto& [name, vec] : m.presets) vec -= beta;
    m.source += " (preset " + options.preset + " baked into v_template)";
  }
  model::SaveModel(options.out, m);
  LogInfo("wrote {} ({} vertices, {} faces, {} joints, {} shape directions)", options.out, m.num_vertices(),
          m.num_faces(), m.num_joints(), m.num_betas());
}

struct PoseCommandOptions {
  std::string model;   // model .npz (docs/formats/model.md)
  std::string params;  // paw4d.model_params .npz (convert_smal_pkl.py --fit)
  std::string out;     // .obj or .ply
  double scale = 1.0;  // uniform scale applied with the fit (model units → output units)
};

// Poses the model with the fit as model::Forward defines it; with --scale s the output is
// s·(LBS(β, θ) + t): the fit's translation is in model units and scales with the mesh.
void RunPoseCommand(const PoseCommandOptions& options) {
  const model::ArticulatedModel m = model::LoadModel(options.model);
  model::ModelParams params = model::LoadModelParams(options.params, m);
  params.scale = options.scale;
  params.translation *= options.scale;
  const model::ModelOutput posed = model::Forward(m, params);
  Mesh mesh;
  mesh.vertices = posed.vertices;
  mesh.faces = m.faces;
  WriteMesh(options.out, mesh);
  LogInfo("wrote {}: {} posed with {} ({} vertices, {} joints)", options.out, options.model, options.params,
          m.num_vertices(), m.num_joints());
}

void AddPoseSubcommand(CLI::App& model_cmd) {
  auto options = std::make_shared<PoseCommandOptions>();
  CLI::App* cmd = model_cmd.add_subcommand(
      "pose", "Pose a model .npz with one fit's parameters (a SMAL fit converted with scripts/convert_smal_pkl.py "
              "--fit) and write the mesh");
  cmd->add_option("--model", options->model, "Model .npz (docs/formats/model.md), e.g. a converted SMAL")
      ->required();
  cmd->add_option("--params", options->params,
                  "Parameter .npz: betas (zero-padded to the model's), pose (J, 3) axis-angle, trans (3)")
      ->required();
  cmd->add_option("--out", options->out, "Output mesh, .obj or .ply (written atomically)")->required();
  cmd->add_option("--scale", options->scale, "Uniform scale of the posed mesh and translation (model units to "
                                             "output units)")
      ->default_val(1.0)
      ->check(CLI::PositiveNumber);
  cmd->callback([options]() { RunPoseCommand(*options); });
}

void AddModelCommand(CLI::App& app) {
  auto options = std::make_shared<ModelCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "model", "Write the built-in procedural quadruped model (35-joint SMAL layout, metres) as a SMAL-format .npz; "
               "`model pose` poses a model with a fit");
  cmd->add_option("--out", options->out, "Output .npz file (written atomically); required without a subcommand");
  cmd->add_option("--preset", options->preset,
                  "Bake a species preset into the template: dog, fox, puma, bear or horse (default: none, the mean "
                  "shape, a medium dog)")
      ->default_str("");
  AddPoseSubcommand(*cmd);
  cmd->callback([options, cmd]() {
    if (cmd->get_subcommands().empty()) RunModelCommand(*options);  // `model pose` ran its own callback
  });
}

}  // namespace paw4d::gen
