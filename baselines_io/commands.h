#pragma once
// paw4d-import subcommands (CLI11). main.cc only dispatches; tests call RunTool with these.
#include <CLI/CLI.hpp>

namespace paw4d::io {

// Adds animer, animer-plus, genzoo, 3dfauna, 4dfauna, orma and prior {megasam, sam, hunyuan3d,
// animer-plus, features} to `app`.
void AddImportCommands(CLI::App& app);
// Adds dataset {pferd} (cmd_dataset.cc).
void AddDatasetCommands(CLI::App& app);

}  // namespace paw4d::io
