// paw4d-gen: builds the PAW4D benchmark (model, procedural animals, plan, render, validate,
// stats, demo, simulated priors). This file only dispatches; each command lives in cmd_<name>.cc.
#include "cli/cli.h"
#include "dataset_gen/commands.h"

int main(int argc, char** argv) {
  return paw4d::RunTool({"paw4d-gen", "Generate the PAW4D benchmark: model, animals, plan, render, validate, stats."},
                        argc, argv, [](CLI::App& app) {
                          paw4d::gen::AddModelCommand(app);
                          paw4d::gen::AddAnimalsCommand(app);
                          paw4d::gen::AddPlanCommand(app);
                          paw4d::gen::AddRenderCommand(app);
                          paw4d::gen::AddValidateCommand(app);
                          paw4d::gen::AddStatsCommand(app);
                          paw4d::gen::AddDemoCommand(app);
                          paw4d::gen::AddPriorsCommand(app);
                        });
}
