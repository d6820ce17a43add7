#pragma once
// The list of every versioned file format of core/version.h, for `--version` (VersionText) and
// the Python package's `paw4d.format_versions`: one list, so neither can leave a format out.
#include <string>
#include <vector>

namespace paw4d {

struct FormatVersion {
  const char* key;      // Python key: "cameras", "species_table", ...
  const char* label;    // --version label: "cameras", "species table", ...
  const char* version;  // semver (a constant of core/version.h)
};

// In the order --version prints them.
const std::vector<FormatVersion>& FormatVersions();

// The --version text: "<name> <version> (git <hash>)" and the format versions (also recorded by
// paw4d-recon in its run log). No CLI11 here: library code may include this header.
std::string VersionText(const std::string& tool_name);

}  // namespace paw4d
