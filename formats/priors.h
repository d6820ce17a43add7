#pragma once
// The priors directory's manifest (docs/formats/priors.md), PRIORS/manifest.json: its one reader
// (paw4d-recon run --priors, paw4d-import prior when it merges into a directory) and its one
// writer (paw4d-gen priors, paw4d-import prior). The per-kind entries ("cameras", "depth",
// "masks", ...) stay JSON objects: each consumer reads the keys of its kind.
#include <string>
#include <string_view>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::formats {

// One entry of "sequences": the sizes every kind of the sequence shares, the producer's records
// (paw4d-gen priors: "simulation") and the kinds.
struct PriorsSequence {
  std::string name;
  int num_frames = 0;                  // 0 = not stated
  int image_width = 0, image_height = 0;  // the resolution the priors refer to; 0 = not stated
  Json records = Json::object();       // keys between the sizes and "priors", in file order
  Json priors = Json::object();        // kind -> entry (docs/formats/priors.md)

  bool Has(const std::string& kind) const { return priors.contains(kind); }
};

struct PriorsManifest {
  fs::path root;                        // PRIORS
  std::string sha256;                   // of PRIORS/manifest.json (empty until written)
  std::string format_version;           // the file's; the writer writes kPriorsFormatVersion when empty
  Json tool = Json::object(), options = Json::object();  // of the last command that wrote it
  Json records = Json::object();        // top-level keys between "options" and "sequences" ("simulated")
  std::vector<PriorsSequence> sequences;  // in file order

  const PriorsSequence* Find(const std::string& name) const;
  // The entry named `name`, appended (with no sizes and no kinds) when there is none.
  PriorsSequence& FindOrAdd(const std::string& name);
};

// Reads and checks PRIORS/manifest.json: format "paw4d.priors", the major version of
// kPriorsFormatVersion, "sequences" an object of objects whose num_frames / image_width /
// image_height are positive integers where present and whose "priors" is an object of objects.
// Throws IoError / FormatError with one line naming the file.
PriorsManifest ReadPriorsManifest(const fs::path& priors_dir);

// A kind's entry as written: `entry` plus "tool" (name `tool`, this build's version and git) and
// "options", the record of the command that wrote the kind.
Json PriorEntry(Json entry, std::string_view tool, const Json& options);

// The manifest of `manifest`: format, format_version (manifest.format_version, else
// kPriorsFormatVersion: a merge into an older directory keeps its version), tool (name `tool`,
// this build), options (`options`), the top-level records, "sequences" (num_frames, image_width,
// image_height where stated, the records, "priors"). Throws InternalError on an entry the reader
// would refuse (a writer's bug).
Json PriorsManifestJson(const PriorsManifest& manifest, std::string_view tool, const Json& options);
// Writes PriorsManifestJson to DIR/manifest.json atomically.
void WritePriorsManifest(const fs::path& dir, const PriorsManifest& manifest, std::string_view tool,
                         const Json& options);

}  // namespace paw4d::formats
