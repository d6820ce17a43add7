// paw4d-gen animals: writes the built-in procedural animals as a DeformingThings4D-layout
// source set (docs/animals.md).
#include <string>
#include <vector>

#include "cli/cli.h"
#include "dataset_gen/animals.h"
#include "dataset_gen/commands.h"

namespace paw4d::gen {

void AddAnimalsCommand(CLI::App& app) {
  auto options = std::make_shared<AnimalsOptions>();
  auto out = std::make_shared<std::string>();
  auto species = std::make_shared<std::vector<std::string>>();
  auto actions = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand(
      "animals",
      "Write the built-in procedural animals (dog, fox, puma, bear, horse; walk, trot, gallop, idle, turn) as "
      "DeformingThings4D-layout .anime files with per-frame SMAL-35 joints and metadata");
  cmd->add_option("--out", *out, "Output directory (created; existing sequence files are overwritten)")->required();
  cmd->add_option("--seed", options->seed, "Random seed: identities (sizes, colours, objectIDs), gait phases, turn "
                                            "directions, idle head turns; same seed = same bytes")
      ->default_val(0);
  AddListOption(cmd, "--species", species.get(),
                  "Species to generate, comma separated; allowed: dog, fox, puma, bear, horse (default: all)");
  AddListOption(cmd, "--actions", actions.get(),
                  "Actions to generate, comma separated; allowed: walk, trot, gallop (alias run), idle, turn (default: all)");
  cmd->add_option("--identities", options->identities, "Animals per species, in [1, 100]")->default_val(1);
  cmd->add_option("--frames", options->num_frames, "Frames per sequence, in [2, 100000] (60 = 2 s at 30 fps)")
      ->default_val(60);
  cmd->add_option("--fps", options->fps, "Frame rate in frames per second, in (0, 1000]; recorded in the metadata")
      ->default_val(30.0);
  cmd->add_option("--vertices", options->target_vertices,
                  "Approximate vertex count per animal mesh, in [1000, 200000]")
      ->default_val(9000);
  cmd->add_flag("--preview", options->preview,
                "Also write shaded PNG pictures (middle frame of each sequence, rest pose of each animal) to "
                "DIR/previews/");
  cmd->callback([options, out, species, actions]() {
    options->out = *out;
    options->species = ParseNameList<Species>(*species, "--species", ParseSpecies);
    options->actions = ParseNameList<Action>(*actions, "--actions", ParseAction);
    GenerateAnimals(*options);
  });
}

}  // namespace paw4d::gen
