// paw4d-eval: scores predictions against a PAW4D dataset (docs/evaluation.md). This file only
// dispatches; each command lives in cmd_<name>.cc.
#include <fmt/core.h>

#include "cli/cli.h"
#include "core/version.h"
#include "eval/commands.h"

int main(int argc, char** argv) {
  const std::string description =
      fmt::format("Scores a method's predictions against a PAW4D dataset (protocol {}).", paw4d::kProtocolVersion);
  return paw4d::RunTool({"paw4d-eval", description, false}, argc, argv, [](CLI::App& app) {
    paw4d::eval::AddEvalCommand(app);
    paw4d::eval::AddCheckCommand(app);
  });
}
