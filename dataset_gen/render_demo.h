#pragma once
// paw4d-gen demo: the built-in end-to-end run. Procedural animals (dataset_gen/animals.h) ->
// plan -> render at low resolution and few samples -> validate -> stats, in a few minutes on
// 2 cores. Layout of DIR:
//   DIR/animals/      the procedural source set (DeformingThings4D layout)
//   DIR/plan.json     the plan
//   DIR/dataset/      the PAW4D dataset (docs/formats/dataset.md)
//   DIR/validate.json the validation report
//   DIR/stats.md, DIR/stats.tex
//   DIR/render_timing.json  per-job timings of the last render run (not part of the dataset)
// Rerunning skips finished render jobs.
#include <string>
#include <vector>

#include "core/fs.h"
#include "dataset_gen/animal_motion.h"
#include "dataset_gen/animal_rig.h"
#include "dataset_gen/plan.h"
#include "dataset_gen/validate.h"

namespace paw4d::gen {

struct DemoOptions {
  fs::path out;
  std::vector<Species> species = {Species::kDog, Species::kFox, Species::kPuma, Species::kBear};
  std::vector<Action> actions = {Action::kWalk};
  std::vector<CameraMode> camera_modes = {CameraMode::kFollow, CameraMode::kFixed, CameraMode::kOrbit};
  int modes_per_source = 1;  // one mode per animal, rotating: dog follow, fox fixed, puma orbit, ...
  int frames = 24;
  double fps = 24;
  int width = 160, height = 120, samples = 6;
  int vertices = 6000;  // approximate vertices per procedural animal
  int workers = 1;
  int num_ablation = 1;
  std::string seed = "paw4d-demo";
  void Check() const;  // throws UsageError
};

struct DemoResult {
  int sequences = 0, frames = 0;
  double render_seconds = 0, total_seconds = 0;
  ValidateReport validation;
};

// Throws when rendering fails or validation finds bad frames (after writing the report).
DemoResult RunDemo(const DemoOptions& options);

}  // namespace paw4d::gen
