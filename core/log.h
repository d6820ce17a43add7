#pragma once
// Logging to stderr with fmt. Results go to stdout or files, so `paw4d-eval ... | jq` works.
//
//   paw4d::LogInfo("scored {} sequences in {:.1f} s", n, seconds);
//   paw4d::SetLogLevel(paw4d::ParseLogLevel("debug"));
#include <cstdio>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace paw4d {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Accepts debug | info | warning | error | off; throws UsageError otherwise.
LogLevel ParseLogLevel(std::string_view name);
// Writes "[level] message\n" to stderr in one call (lines from threads do not interleave).
void LogMessage(LogLevel level, std::string_view message);

template <typename... Args>
void LogDebug(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kDebug) LogMessage(LogLevel::kDebug, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogInfo(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kInfo) LogMessage(LogLevel::kInfo, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogWarning(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kWarning) LogMessage(LogLevel::kWarning, fmt::format(f, std::forward<Args>(args)...));
}
template <typename... Args>
void LogError(fmt::format_string<Args...> f, Args&&... args) {
  if (GetLogLevel() <= LogLevel::kError) LogMessage(LogLevel::kError, fmt::format(f, std::forward<Args>(args)...));
}

}  // namespace paw4d
