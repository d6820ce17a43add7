// paw4d-recon: the ORMA reconstruction core (docs/reconstruction.md). This file only dispatches;
// each command lives in cmd_<name>.cc.
#include "cli/cli.h"
#include "reconstruct/commands.h"

int main(int argc, char** argv) {
  return paw4d::RunTool({"paw4d-recon", "Reconstruct quadruped motion in world space by fitting an articulated model (ORMA)."},
                        argc, argv, [](CLI::App& app) {
                          paw4d::recon::AddRunCommand(app);
                          paw4d::recon::AddShapeCommand(app);
                          paw4d::recon::AddOracleFitCommand(app);
                          paw4d::recon::AddFitJointRegressorCommand(app);
                        });
}
