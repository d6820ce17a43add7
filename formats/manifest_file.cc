#include "formats/manifest_file.h"

namespace paw4d::formats {

ManifestFile ReadManifestFile(const fs::path& path, const char* what, std::string_view format,
                              std::string_view supported_version) {
  RequireFile(path, what);
  ManifestFile m;
  m.file = path.string();
  m.json = ReadManifest(path, format, supported_version);
  m.sha256 = Sha256File(path);
  m.format_version = JsonGet<std::string>(m.json, "format_version", m.file);
  return m;
}

}  // namespace paw4d::formats
