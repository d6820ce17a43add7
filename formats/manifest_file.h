#pragma once
// What every formats/ reader starts with: the file must exist (IoError naming what it is), be
// the expected format with a readable version (core ReadManifest: same major, a warning for a
// newer minor), and its SHA-256 and "format_version" are kept for the caller's struct.
#include <string>
#include <string_view>

#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::formats {

struct ManifestFile {
  std::string file;            // the path as text, for error messages
  std::string sha256;          // of the file's bytes
  std::string format_version;  // the file's "format_version"
  Json json;                   // the whole file
};

// `what` names the file in the IoError when it is missing, e.g. "dataset manifest (is DATASET a
// finished dataset?)".
ManifestFile ReadManifestFile(const fs::path& path, const char* what, std::string_view format,
                              std::string_view supported_version);

}  // namespace paw4d::formats
