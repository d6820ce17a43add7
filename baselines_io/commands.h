#pragma once
// paw4d-import subcommands (CLI11), compiled into the executable only: main.cc dispatches, and
// tests compile the cmd_*.cc files they run (tests/baselines_io/CMakeLists.txt).
#include <string>

#include <CLI/CLI.hpp>

namespace paw4d::io {

// animer, animer-plus, genzoo, 3dfauna, 4dfauna, orma (cmd_methods.cc).
void AddMethodCommands(CLI::App& app);
// prior {megasam, sam, hunyuan3d, animer-plus, features} (cmd_prior.cc).
void AddPriorCommands(CLI::App& app);
// dataset {pferd} (cmd_dataset.cc).
void AddDatasetCommands(CLI::App& app);

// The help texts of the options every importer shares (what the folders and sizes are differs
// between method and prior importers).
struct SourceOptionHelp {
  std::string input, out, seq, dataset, width, height, pattern, num_frames;
};

// --input, --out, --seq, --dataset, --width, --height, --pattern, --first-frame, --num-frames
// for the options struct of a method (ImportOptions) or a prior (PriorOptions) importer.
template <class Options>
void AddSourceOptions(CLI::App* cmd, Options& o, const SourceOptionHelp& help) {
  cmd->add_option("--input,-i", o.input, help.input)->required();
  cmd->add_option("--out,-o", o.out, help.out)->required();
  cmd->add_option("--seq", o.seq, help.seq)->required();
  cmd->add_option("--dataset", o.dataset, help.dataset);
  cmd->add_option("--width", o.width, help.width)->check(CLI::NonNegativeNumber);
  cmd->add_option("--height", o.height, help.height)->check(CLI::NonNegativeNumber);
  cmd->add_option("--pattern", o.frames.pattern, help.pattern);
  cmd->add_option("--first-frame", o.frames.first_frame, "With --pattern: number in the file name of frame 0");
  cmd->add_option("--num-frames", o.frames.num_frames, help.num_frames);
}

// Every paw4d-import subcommand, in the order of its --help.
inline void AddImportCommands(CLI::App& app) {
  AddMethodCommands(app);
  AddPriorCommands(app);
  AddDatasetCommands(app);
}

}  // namespace paw4d::io
