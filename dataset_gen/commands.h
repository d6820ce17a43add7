#pragma once
// The subcommands of paw4d-gen; each is defined in its own cmd_<name>.cc.
#include <CLI/CLI.hpp>

namespace paw4d::gen {

void AddModelCommand(CLI::App& app);     // paw4d-gen model    (cmd_model.cc)
void AddAnimalsCommand(CLI::App& app);   // paw4d-gen animals  (cmd_animals.cc)
void AddPlanCommand(CLI::App& app);      // paw4d-gen plan     (cmd_plan.cc)
void AddRenderCommand(CLI::App& app);    // paw4d-gen render   (cmd_render.cc)
void AddValidateCommand(CLI::App& app);  // paw4d-gen validate (cmd_validate.cc)
void AddStatsCommand(CLI::App& app);     // paw4d-gen stats    (cmd_stats.cc)
void AddDemoCommand(CLI::App& app);      // paw4d-gen demo     (cmd_demo.cc)
void AddPriorsCommand(CLI::App& app);    // paw4d-gen priors   (cmd_priors.cc)

}  // namespace paw4d::gen
