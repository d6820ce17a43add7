#include "core/json_io.h"

#include <charconv>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/version.h"

namespace paw4d {

Json ReadJson(const fs::path& path) {
  std::string text = ReadFileBytes(path);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FormatError(path.string(), fmt::format("invalid JSON at byte {}", e.byte), "fix or regenerate the file");
  } catch (const nlohmann::json::out_of_range&) {
    // The parser reports a number beyond a double's range (e.g. 1e309) as out_of_range 406, not
    // as a parse error (found by fuzz_cameras_json, fuzz_coco_rle and fuzz_dataset_manifest).
    throw FormatError(path.string(), "invalid JSON: a number is beyond the range of a double (e.g. 1e309)",
                      "fix or regenerate the file");
  }
}

void WriteJson(const fs::path& path, const Json& value) {
  // nlohmann writes doubles with the shortest round-trip representation, locale-independent.
  WriteFileAtomic(path, value.dump(2) + "\n");
}

std::string SemVer::ToString() const { return fmt::format("{}.{}.{}", major, minor, patch); }

SemVer ParseSemVer(std::string_view text, const std::string& file) {
  SemVer v;
  int* parts[3] = {&v.major, &v.minor, &v.patch};
  const char* p = text.data();
  const char* end = text.data() + text.size();
  for (int i = 0; i < 3; ++i) {
    auto [next, ec] = std::from_chars(p, end, *parts[i]);
    bool separator_ok = (i < 2) ? (next < end && *next == '.') : (next == end);
    if (ec != std::errc() || !separator_ok || *parts[i] < 0)
      throw FormatError(file, fmt::format("format_version '{}' is not MAJOR.MINOR.PATCH", text));
    if (i < 2) p = next + 1;  // never form a pointer past the end
  }
  return v;
}

Json MakeManifest(std::string_view format, std::string_view format_version, std::string_view tool_name,
                  const Json& options) {
  Json m;
  m["format"] = format;
  m["format_version"] = format_version;
  m["tool"] = {{"name", tool_name}, {"version", ToolkitVersion()}, {"git", GitHash()}};
  m["options"] = options;
  return m;
}

void ThrowJsonKeyError(const std::string& file, std::string_view key, std::string_view problem) {
  throw FormatError(file, fmt::format("key '{}': {}", key, problem), "see docs/formats/ for the expected layout");
}

SemVer CheckManifest(const Json& manifest, std::string_view expected_format, std::string_view supported_version,
                     const std::string& file) {
  std::string format = JsonGet<std::string>(manifest, "format", file);
  if (format != expected_format)
    throw FormatError(file, fmt::format("format is '{}', expected '{}'", format, expected_format),
                      "pass the right directory");
  SemVer found = ParseSemVer(JsonGet<std::string>(manifest, "format_version", file), file);
  SemVer supported = ParseSemVer(supported_version);
  if (found.major != supported.major)
    throw FormatError(file,
                      fmt::format("{} format version {} is not readable by this tool (reads {}.x)", format,
                                  found.ToString(), supported.major),
                      found.major > supported.major ? "upgrade the PAW4D toolkit"
                                                    : "regenerate the directory with this toolkit version");
  if (found.minor > supported.minor)
    LogWarning("{}: {} format version {} is newer than {}; fields added since are ignored", file, format,
               found.ToString(), supported_version);
  return found;
}

Json ReadManifest(const fs::path& path, std::string_view expected_format, std::string_view supported_version) {
  Json manifest = ReadJson(path);
  CheckManifest(manifest, expected_format, supported_version, path.string());
  return manifest;
}

}  // namespace paw4d
