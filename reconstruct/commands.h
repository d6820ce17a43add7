#pragma once
// The subcommands of paw4d-recon; each is defined in its own cmd_<name>.cc, compiled only into
// the executable (the library headers do not include CLI11).
#include <CLI/CLI.hpp>

namespace paw4d::recon {

void AddRunCommand(CLI::App& app);    // paw4d-recon run   (cmd_run.cc)
void AddShapeCommand(CLI::App& app);  // paw4d-recon shape (cmd_shape.cc)
void AddOracleFitCommand(CLI::App& app);  // paw4d-recon oracle-fit (cmd_oracle_fit.cc): diagnostic, reads GT meshes

}  // namespace paw4d::recon
