#pragma once
// The subcommands of paw4d-gen; each is defined in its own cmd_<name>.cc.
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/errors.h"

namespace paw4d::gen {

// The values of list option `flag` parsed once into enums with `parse` (ParseSpecies,
// ParseAction, ParseCameraMode): an unknown name is a UsageError naming the flag.
template <class Enum, class Parse>
std::vector<Enum> ParseNameList(const std::vector<std::string>& names, const char* flag, Parse parse) {
  std::vector<Enum> values;
  for (const auto& name : names) {
    try {
      values.push_back(parse(name));
    } catch (const Error& e) {
      throw UsageError(flag, e.problem(), e.hint());
    }
  }
  return values;
}

void AddModelCommand(CLI::App& app);     // paw4d-gen model    (cmd_model.cc)
void AddAnimalsCommand(CLI::App& app);   // paw4d-gen animals  (cmd_animals.cc)
void AddPlanCommand(CLI::App& app);      // paw4d-gen plan     (cmd_plan.cc)
void AddRenderCommand(CLI::App& app);    // paw4d-gen render   (cmd_render.cc)
void AddValidateCommand(CLI::App& app);  // paw4d-gen validate (cmd_validate.cc)
void AddStatsCommand(CLI::App& app);     // paw4d-gen stats    (cmd_stats.cc)
void AddDemoCommand(CLI::App& app);      // paw4d-gen demo     (cmd_demo.cc)
void AddPriorsCommand(CLI::App& app);    // paw4d-gen priors   (cmd_priors.cc)

}  // namespace paw4d::gen
