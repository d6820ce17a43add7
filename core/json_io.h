#pragma once
// JSON files and the manifest every dataset, prediction, prior and result directory carries.
//
// A manifest is a JSON object with at least:
//   "format":          "paw4d.dataset" | "paw4d.prediction" | "paw4d.priors" | "paw4d.results" | ...
//   "format_version":  semver string, e.g. "1.0.0"
//   "tool":            {"name": "paw4d-gen", "version": "0.1.0", "git": "abc1234"}
//   "options":         the options the producing command ran with
// Readers accept the same major version (warning on a newer minor) and refuse anything else
// with a message that says what to do. See docs/formats/manifest.md.
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>

#include <fmt/format.h>

#include <nlohmann/json.hpp>

#include "core/fs.h"

namespace paw4d {

using Json = nlohmann::ordered_json;

// Reads and parses a JSON file; throws IoError / FormatError naming the file and the position.
Json ReadJson(const fs::path& path);
// Writes pretty JSON (2-space indent, insertion order, '\n' at the end) atomically.
// Numbers are written with full round-trip precision.
void WriteJson(const fs::path& path, const Json& value);

struct SemVer {
  int major = 0, minor = 0, patch = 0;
  std::string ToString() const;
};
// Parses "MAJOR.MINOR.PATCH"; throws FormatError (with `file` in the message) otherwise.
SemVer ParseSemVer(std::string_view text, const std::string& file = {});

// A manifest skeleton: format, format_version, tool {name, version, git}, options.
Json MakeManifest(std::string_view format, std::string_view format_version, std::string_view tool_name,
                  const Json& options = Json::object());

// Checks that `manifest` (read from `file`) has the expected format and a readable version:
// same major as `supported_version` (FormatError otherwise, saying which tool version reads
// it), a warning when its minor is newer. Returns the parsed version.
SemVer CheckManifest(const Json& manifest, std::string_view expected_format, std::string_view supported_version,
                     const std::string& file);

// Reads `path`, then CheckManifest.
Json ReadManifest(const fs::path& path, std::string_view expected_format, std::string_view supported_version);

// Typed access to a member with a clear error naming the file and the key:
//   double fx = JsonGet<double>(cam, "fx", file);
template <typename T>
T JsonGet(const Json& object, std::string_view key, const std::string& file);

// Throws FormatError naming `file` and `key` (helper for JsonGet and custom readers).
[[noreturn]] void ThrowJsonKeyError(const std::string& file, std::string_view key, std::string_view problem);

// Whether JSON number `value` is an integer that T holds exactly (nlohmann's get<int> would
// truncate 2.5, wrap 2^32 + 5 and, for 1e300, convert out of range: undefined behaviour).
template <typename T>
bool JsonIntegerFits(const Json& value) {
  if (value.is_number_unsigned()) return value.get<std::uint64_t>() <= std::uint64_t(std::numeric_limits<T>::max());
  if (value.is_number_integer()) {
    const std::int64_t v = value.get<std::int64_t>();
    if constexpr (std::is_signed_v<T>) return v >= std::numeric_limits<T>::min() && v <= std::numeric_limits<T>::max();
    else return v >= 0 && std::uint64_t(v) <= std::uint64_t(std::numeric_limits<T>::max());
  }
  const double v = value.get<double>();
  // 2^63 and 2^64 are exact doubles; max() of a 64-bit type is not.
  return v == std::floor(v) && v >= double(std::numeric_limits<T>::min()) &&
         v < 2.0 * (double(std::numeric_limits<T>::max() / 2) + 1);
}

template <typename T>
T JsonGet(const Json& object, std::string_view key, const std::string& file) {
  if (!object.is_object()) ThrowJsonKeyError(file, key, "parent is not a JSON object");
  auto it = object.find(key);
  if (it == object.end()) ThrowJsonKeyError(file, key, "missing");
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (it->is_number() && !JsonIntegerFits<T>(*it))
      ThrowJsonKeyError(file, key,
                        fmt::format("must be an integer in [{}, {}], found {}", std::numeric_limits<T>::min(),
                                    std::numeric_limits<T>::max(), it->dump()));
  }
  try {
    return it->template get<T>();
  } catch (const nlohmann::json::exception& e) {
    ThrowJsonKeyError(file, key, std::string("wrong type: ") + e.what());
  }
}

}  // namespace paw4d
