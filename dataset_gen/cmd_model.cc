// paw4d-gen model: writes the built-in procedural quadruped model (docs/model.md) as a
// SMAL-format npz (docs/formats/model.md).
#include <string>

#include "core/errors.h"
#include "core/log.h"
#include "dataset_gen/commands.h"
#include "model/model.h"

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

void AddModelCommand(CLI::App& app) {
  auto options = std::make_shared<ModelCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "model", "Write the built-in procedural quadruped model (35-joint SMAL layout, metres) as a SMAL-format .npz");
  cmd->add_option("--out", options->out, "Output .npz file (written atomically)")->required();
  cmd->add_option("--preset", options->preset,
                  "Bake a species preset into the template: dog, fox, puma, bear or horse (default: none, the mean "
                  "shape, a medium dog)")
      ->default_str("");
  cmd->callback([options]() { RunModelCommand(*options); });
}

}  // namespace paw4d::gen
