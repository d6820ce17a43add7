#pragma once
// The list of every versioned file format of core/version.h, for `--version` (core/cli.h
// VersionText) and the Python package's `paw4d.format_versions`: one list, so neither can leave
// a format out.
#include <vector>

namespace paw4d {

struct FormatVersion {
  const char* key;      // Python key: "cameras", "species_table", ...
  const char* label;    // --version label: "cameras", "species table", ...
  const char* version;  // semver (a constant of core/version.h)
};

// In the order --version prints them.
const std::vector<FormatVersion>& FormatVersions();

}  // namespace paw4d
