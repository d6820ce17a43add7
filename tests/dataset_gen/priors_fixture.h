#pragma once
// Shared by the tests of paw4d-gen priors (prior_sim_test.cc, prior_pose_test.cc): the manifests
// of a one-sequence dataset and the options of a simulation.
#include <string>

#include "core/json_io.h"
#include "dataset_gen/prior_sim.h"

namespace paw4d::gen::testing {

// ROOT/<name>/meta.json and ROOT/manifest.json of a dataset with one sequence (written last, as
// the generator does); `species` empty = none in meta.json.
inline void WriteOneSequenceManifests(const fs::path& root, const std::string& name, int frames, int width, int height,
                                      const std::string& species = "") {
  Json meta = MakeManifest("paw4d.sequence", "1.0.0", "test");
  meta["name"] = name;
  if (!species.empty()) meta["species"] = species;
  meta["num_frames"] = frames;
  meta["width"] = width;
  meta["height"] = height;
  WriteJson(root / name / "meta.json", meta);
  Json manifest = MakeManifest("paw4d.dataset", "1.0.0", "test");
  manifest["sequences"] = Json::array({{{"name", name}, {"split", "eval"}, {"num_frames", frames}}});
  WriteJson(root / "manifest.json", manifest);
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
