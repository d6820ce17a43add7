// paw4d-eval: scores predictions against a PAW4D dataset (docs/evaluation.md).
#include "core/cli.h"
#include "eval/evaluate.h"

int main(int argc, char** argv) {
  return paw4d::RunTool({"paw4d-eval", "Scores a method's predictions against a PAW4D dataset (protocol 1.0.0).", false},
                        argc, argv, [](CLI::App& app) { paw4d::eval::AddEvalCommands(app); });
}
