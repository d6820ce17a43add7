#pragma once
// The subcommands of paw4d-recon; each is defined in its own cmd_<name>.cc, compiled only into
// the executable (the library headers do not include CLI11).
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "reconstruct/joint_output.h"

namespace paw4d::recon {

void AddRunCommand(CLI::App& app);    // paw4d-recon run   (cmd_run.cc)
void AddShapeCommand(CLI::App& app);  // paw4d-recon shape (cmd_shape.cc)
void AddOracleFitCommand(CLI::App& app);  // paw4d-recon oracle-fit (cmd_oracle_fit.cc): diagnostic, reads GT meshes
void AddFitJointRegressorCommand(CLI::App& app);  // paw4d-recon fit-joint-regressor (cmd_fit_joint_regressor.cc)

// --joints regressor|map and --joint-regressor FILE of `run` and `oracle-fit`
// (cmd_fit_joint_regressor.cc). The returned name is parsed into joints->source by the caller's
// callback (ParseJointSource).
std::shared_ptr<std::string> AddJointOptions(CLI::App* cmd, JointOutputOptions* joints);

}  // namespace paw4d::recon
