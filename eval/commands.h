#pragma once
// The commands of paw4d-eval; each is defined in its own cmd_<name>.cc and compiled only into
// the executable (the library, eval/evaluate.h, has no CLI).
#include <CLI/CLI.hpp>

namespace paw4d::eval {

void AddEvalCommand(CLI::App& app);   // paw4d-eval --pred DIR [--gt DATASET] (cmd_eval.cc)
void AddCheckCommand(CLI::App& app);  // paw4d-eval check                      (cmd_check.cc)

}  // namespace paw4d::eval
