#pragma once
// What every paw4d-* command shares: --help with defaults, --version (tool version, git hash,
// format versions), --log-level / --quiet, and the one place that turns exceptions into a
// one-line message and an exit code (0 success, 1 failure, 2 usage error).
//
//   int main(int argc, char** argv) {
//     return paw4d::RunTool({"paw4d-eval", "Scores predictions against PAW4D."}, argc, argv,
//                           [](CLI::App& app) { AddEvalCommands(app); });
//   }
// Commands register CLI11 subcommands with callbacks; the callbacks do the work and throw
// paw4d::Error on failure.
#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/format_versions.h"  // VersionText

namespace paw4d {

struct ToolSpec {
  std::string name;         // "paw4d-eval"
  std::string description;  // one sentence for --help
  // True for tools made only of subcommands (paw4d-gen): called without one, they print the
  // help and exit 2. False for tools whose top level runs a job itself (paw4d-eval --pred ...).
  bool requires_subcommand = true;
};


// Builds the app, lets `configure` add options and subcommands, parses and runs. Never throws.
int RunTool(const ToolSpec& spec, int argc, char** argv, const std::function<void(CLI::App&)>& configure);

// Same, for tests: arguments without the program name.
int RunTool(const ToolSpec& spec, const std::vector<std::string>& args,
            const std::function<void(CLI::App&)>& configure);

// The one convention for list options in every tool: `--name a,b` and `--name a --name b` both
// give {a, b}. Each occurrence takes one value, so a list option never swallows the positional
// arguments after it (`paw4d-board --metrics iou,chamfer a.json b.json`). `split_commas` false
// for values that may contain a comma (paths: `--pred NAME=DIR`): repeat the flag instead.
CLI::Option* AddListOption(CLI::App* app, const std::string& name, std::vector<std::string>* values,
                           const std::string& description, bool split_commas = true);

// Formats any exception as the single stderr line a command prints; returns the exit code.
int ReportException(const std::string& tool_name, std::exception_ptr error);

}  // namespace paw4d
