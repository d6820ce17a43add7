#pragma once
// Shared by the tests of paw4d-gen priors (prior_sim_test.cc, prior_pose_test.cc): the manifests
// of a one-sequence dataset and the options of a simulation.
#include <string>

#include "core/json_io.h"
#include "dataset_gen/prior_sim.h"
#include "formats/dataset.h"

namespace paw4d::gen::testing {

// ROOT/<name>/meta.json and ROOT/manifest.json of a dataset with one sequence, by the
// generator's writers (formats/dataset.h; meta.json written last, as the generator does).
// The default species "box" is no preset of the built-in model (the simulated pose prior then
// starts from the model's mean shape).
inline void WriteOneSequenceManifests(const fs::path& root, const std::string& name, int frames, int width, int height,
                                      const std::string& species = "box") {
  formats::SequenceMeta meta;
  meta.sequence = {name, species, "orbit", "eval", frames, 24.0};
  meta.width = width;
  meta.height = height;
  meta.records["files"] = formats::SequenceFileHashes(root / name);
  formats::WriteSequenceMeta(root / name, meta);
  formats::WriteDatasetManifest(root, "test", Json::object(), {meta.sequence},
                                Json{{name + "/meta.json", Sha256File(root / name / "meta.json")}});
}

inline PriorSimOptions SimOptions(const fs::path& dataset, const fs::path& out, double level, uint64_t seed) {
  PriorSimOptions o;
  o.dataset = dataset;
  o.out = out;
  o.level = level;
  o.seed = seed;
  return o;
}

}  // namespace paw4d::gen::testing
