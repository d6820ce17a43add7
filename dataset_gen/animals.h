#pragma once
// `paw4d-gen animals`: the built-in procedural animals written as a DeformingThings4D-layout
// source set (docs/animals.md, docs/formats/animals.md):
//
//   DIR/manifest.json                           {"format": "paw4d.animals", ...}
//   DIR/<objectID>_<action>/<objectID>_<action>.anime        (core/anime.h; metres, z up)
//   DIR/<objectID>_<action>/<objectID>_<action>_joints.npy   (T, 35, 3) float32 world joints
//   DIR/<objectID>_<action>/<objectID>_<action>.json         species, fps, units, up axis, ...
//   DIR/previews/... (only with `preview`)                   PNG pictures for a person
//
// objectIDs follow DeformingThings4D (species word + short code, e.g. "foxK2", "doggieQ7").
#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/fs.h"
#include "core/json_io.h"
#include "core/version.h"
#include "dataset_gen/animal_motion.h"
#include "dataset_gen/animal_rig.h"

namespace paw4d::gen {

struct AnimalsOptions {
  fs::path out;                        // output directory (created)
  uint64_t seed = 0;                   // identities, sizes, phases, turn directions
  std::vector<Species> species;        // subset of AllSpecies() (ParseSpecies); empty = all
  std::vector<Action> actions;         // subset of AllActions() (ParseAction); empty = all
  int identities = 1;                  // animals per species
  int num_frames = 60;                 // frames per sequence
  double fps = 30.0;                   // frames per second
  int target_vertices = 9000;          // approximate vertices per animal
  bool preview = false;                // also write PNG previews under DIR/previews/
  // Validates the options (ValueError / UsageError with a hint); GenerateAnimals calls it first.
  void Check() const;
};

// Generates everything and returns the manifest that was written. Deterministic: the same
// options give byte-identical .anime / .npy files whatever the thread count.
Json GenerateAnimals(const AnimalsOptions& options);

// The name of a sequence: "<objectID>_<action>".
std::string AnimalSequenceName(const Animal& animal, Action action);

// Writes one sequence folder under `out` and returns its manifest entry.
Json WriteAnimalSequence(const fs::path& out, const Animal& animal, const AnimalClip& clip, uint64_t seed);

// A shaded picture (BGR, CV_8UC3) of a posed animal standing on a checkered ground plane, seen
// from `azimuth` (radians about z, 0 = from +x) and `elevation` above the horizon, framed on
// `look_at` with a view that fits `extent` metres.
cv::Mat RenderAnimalPreview(const MatX3d& vertices, const MatX3i& faces, const MatX3d& colors, const Vec3d& look_at,
                            double extent, double azimuth, double elevation, int width = 320, int height = 240);

}  // namespace paw4d::gen
