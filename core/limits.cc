#include "core/limits.h"

#include <charconv>
#include <cstdlib>
#include <cstring>

#include <fmt/format.h>

#include "core/errors.h"

namespace paw4d {
namespace {

struct CeilingInfo {
  const char* variable;
  std::uint64_t default_value;
};

CeilingInfo Info(Ceiling ceiling) {
  switch (ceiling) {
    case Ceiling::kMeshTriangles: return {"PAW4D_MAX_MESH_TRIANGLES", 50'000'000};
    case Ceiling::kImagePixels: return {"PAW4D_MAX_IMAGE_PIXELS", std::uint64_t{1} << 28};
    case Ceiling::kFrames: return {"PAW4D_MAX_FRAMES", 100'000};
    case Ceiling::kNpyBytes: return {"PAW4D_MAX_NPY_BYTES", std::uint64_t{8} << 30};
  }
  return {"?", 0};
}

}  // namespace

const char* CeilingVariable(Ceiling ceiling) { return Info(ceiling).variable; }

std::uint64_t CeilingValue(Ceiling ceiling) {
  const CeilingInfo info = Info(ceiling);
  const char* text = std::getenv(info.variable);
  if (text == nullptr || *text == '\0') return info.default_value;
  std::uint64_t value = 0;
  const char* end = text + std::strlen(text);
  const auto [ptr, ec] = std::from_chars(text, end, value);
  if (ec != std::errc() || ptr != end || value == 0)
    throw UsageError("", fmt::format("{}={} is not a positive integer", info.variable, text),
                     fmt::format("unset it (default {}) or give a count", info.default_value));
  return value;
}

void CheckCeiling(Ceiling ceiling, std::uint64_t count, const std::string& file, std::string_view what,
                  std::string_view unit) {
  const std::uint64_t limit = CeilingValue(ceiling);
  if (count <= limit) return;
  throw ValueError(file, fmt::format("{} = {} {} exceeds the ceiling of {} {}", what, count, unit, limit, unit),
                   fmt::format("set {} to raise it for a genuine file (docs/reliability.md)", CeilingVariable(ceiling)));
}

}  // namespace paw4d
