#pragma once
// paw4d-gen stats: the paper's dataset statistics (species × animations and texture variants,
// totals) plus videos, frames and durations per species, camera mode and split, as Markdown and
// LaTeX (booktabs). Read from DATASET/manifest.json and each sequence's meta.json.
#include <map>
#include <set>
#include <string>
#include <vector>

#include "core/json_io.h"

namespace paw4d::gen {

struct GroupStats {
  std::set<std::string> animations;  // source sequences "<objectID>_<action>"
  std::set<std::string> textures;    // texture variant names
  int videos = 0, frames = 0;
  double duration_s = 0;
};

struct DatasetStats {
  std::vector<std::string> species;  // in a stable order: dog, fox, puma, bear first, then others
  std::map<std::string, GroupStats> per_species;
  std::map<std::string, GroupStats> per_camera_mode;
  std::map<std::string, GroupStats> per_split;
  GroupStats total;
  int texture_variants_total = 0;    // distinct (species, texture) pairs used
  // Texture variants the plan offered (DATASET/plan.json): per species, the species table's coats
  // for identities without external appearance plus every appearance variant of the others.
  std::map<std::string, std::set<std::string>> textures_available;
  Json ToJson() const;
};

DatasetStats ComputeStats(const fs::path& dataset);
std::string StatsMarkdown(const DatasetStats& stats);
std::string StatsLatex(const DatasetStats& stats);

}  // namespace paw4d::gen
