#include "core/progress.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include <fmt/format.h>

#include "core/log.h"

namespace paw4d {
namespace {
std::string FormatDuration(double seconds) {
  if (!(seconds >= 0) || seconds > 360000) return "--:--";
  int s = static_cast<int>(seconds + 0.5);
  if (s >= 3600) return fmt::format("{}:{:02d}:{:02d}", s / 3600, (s / 60) % 60, s % 60);
  return fmt::format("{:02d}:{:02d}", s / 60, s % 60);
}
}  // namespace

Progress::Progress(std::string label, std::size_t total, std::string unit, double plain_interval_s)
    : label_(std::move(label)),
      unit_(std::move(unit)),
      total_(total),
      plain_interval_s_(plain_interval_s),
      tty_(isatty(fileno(stderr)) != 0),
      enabled_(GetLogLevel() <= LogLevel::kInfo),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() { Finish(); }

std::string Progress::FormatLine(const std::string& label, std::size_t done, std::size_t total,
                                 const std::string& unit, double elapsed_s, int bar_width) {
  double fraction = total > 0 ? std::min(1.0, static_cast<double>(done) / total) : 1.0;
  double rate = elapsed_s > 0 ? done / elapsed_s : 0.0;
  double eta = rate > 0 ? (total - std::min(done, total)) / rate : -1.0;
  std::string bar;
  if (bar_width > 0) {
    int filled = static_cast<int>(fraction * bar_width);
    bar = "[" + std::string(filled, '#') + std::string(bar_width - filled, '.') + "] ";
  }
  return fmt::format("{} {}{}/{} {} {:3.0f}% {:.2f} {}/s elapsed {} ETA {}", label, bar, done, total, unit,
                     100.0 * fraction, rate, unit, FormatDuration(elapsed_s), FormatDuration(eta));
}

void Progress::Advance(std::size_t n) {
  done_ += n;
  if (!enabled_) return;
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_draw_).count();
  double min_interval = tty_ ? 0.1 : plain_interval_s_;
  if (since < min_interval) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  last_draw_ = now;
  Draw(false);
}

void Progress::Finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (enabled_) Draw(true);
}

void Progress::Draw(bool final_line) {
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::string line = FormatLine(label_, done_, total_, unit_, elapsed, tty_ ? 24 : 0);
  if (tty_)
    fmt::print(stderr, "\r{}\x1b[K{}", line, final_line ? "\n" : "");
  else
    fmt::print(stderr, "[info] {}\n", line);
  std::fflush(stderr);
}

}  // namespace paw4d
