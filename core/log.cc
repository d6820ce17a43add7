#include "core/log.h"

#include <atomic>

#include "core/errors.h"

namespace paw4d {
namespace {
std::atomic<LogLevel> g_level{LogLevel::kInfo};
constexpr const char* kLevelNames[] = {"debug", "info", "warning", "error", "off"};
}  // namespace

void SetLogLevel(LogLevel level) { g_level = level; }
LogLevel GetLogLevel() { return g_level; }

LogLevel ParseLogLevel(std::string_view name) {
  for (int i = 0; i <= static_cast<int>(LogLevel::kOff); ++i)
    if (name == kLevelNames[i]) return static_cast<LogLevel>(i);
  throw UsageError("", fmt::format("unknown log level '{}'", name), "use debug, info, warning, error or off");
}

void LogMessage(LogLevel level, std::string_view message) {
  std::string line = fmt::format("[{}] {}\n", kLevelNames[static_cast<int>(level)], message);
  std::fwrite(line.data(), 1, line.size(), stderr);
}

}  // namespace paw4d
