// paw4d-gen demo: procedural animals -> plan -> render (low resolution) -> validate -> stats.
#include <memory>
#include <string>
#include <vector>

#include "cli/cli.h"
#include "dataset_gen/commands.h"
#include "dataset_gen/render_demo.h"

namespace paw4d::gen {

void AddDemoCommand(CLI::App& app) {
  auto o = std::make_shared<DemoOptions>();
  auto out = std::make_shared<std::string>();
  auto species = std::make_shared<std::vector<std::string>>();
  for (const Species s : o->species) species->push_back(SpeciesName(s));
  auto actions = std::make_shared<std::vector<std::string>>();
  for (const Action a : o->actions) actions->push_back(ActionName(a));
  auto camera_modes = std::make_shared<std::vector<std::string>>(CameraModeNames(o->camera_modes));
  CLI::App* cmd = app.add_subcommand(
      "demo", "End-to-end demo in a few minutes on 2 cores: procedural animals -> plan -> render (low resolution, few "
              "samples) -> validate -> stats, all under --out");
  cmd->add_option("--out", *out, "Output folder (created; rerunning skips finished render jobs)")->required();
  AddListOption(cmd, "--species", species.get(), "Species, comma separated; allowed: dog, fox, puma, bear")
      ->default_str("dog,fox,puma,bear");
  AddListOption(cmd, "--actions", actions.get(), "Procedural actions, comma separated; allowed: walk, trot, gallop, idle, turn")
      ->default_str("walk");
  AddListOption(cmd, "--camera-modes", camera_modes.get(), "Camera modes, comma separated; allowed: follow, fixed, orbit")
      ->default_str("follow,fixed,orbit");
  cmd->add_option("--modes-per-source", o->modes_per_source,
                  "Camera modes per animal (rotating through --camera-modes); 0: all")->capture_default_str();
  cmd->add_option("--frames", o->frames, "Frames per sequence (>= 1 s at --fps)")->capture_default_str();
  cmd->add_option("--fps", o->fps, "Frame rate (frames/s)")->capture_default_str();
  cmd->add_option("--width", o->width, "Image width (pixels)")->capture_default_str();
  cmd->add_option("--height", o->height, "Image height (pixels)")->capture_default_str();
  cmd->add_option("--samples", o->samples, "Cycles samples per pixel")->capture_default_str();
  cmd->add_option("--vertices", o->vertices, "Approximate vertices per procedural animal")->capture_default_str();
  cmd->add_option("--workers", o->workers, "Parallel Blender processes")->capture_default_str();
  cmd->add_option("--seed", o->seed, "Dataset seed (string)")->capture_default_str();
  cmd->callback([o, out, species, actions, camera_modes]() {
    o->out = *out;
    o->species = ParseNameList<Species>(*species, "--species", ParseSpecies);
    o->actions = ParseNameList<Action>(*actions, "--actions", ParseAction);
    o->camera_modes = ParseNameList<CameraMode>(*camera_modes, "--camera-modes", ParseCameraMode);
    RunDemo(*o);
  });
}

}  // namespace paw4d::gen
