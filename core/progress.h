#pragma once
// Progress of a long loop, on stderr. On a terminal: one bar redrawn in place with the rate
// and ETA; otherwise (logs, CI): a plain line every `plain_interval_s` seconds and at the end.
// Thread-safe: Advance() may be called from TBB workers. Silent when the log level is above
// info (--quiet).
//
//   Progress progress("render", jobs.size(), "job");
//   for (...) { ...; progress.Advance(); }
//   progress.Finish();
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace paw4d {

class Progress {
 public:
  Progress(std::string label, std::size_t total, std::string unit = "it", double plain_interval_s = 10.0);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Advance(std::size_t n = 1);
  // Prints the final line (idempotent; the destructor calls it too).
  void Finish();
  std::size_t done() const { return done_; }

  // The text of one status line, e.g. "render  12/40 job  30%  1.5 job/s  ETA 00:18".
  static std::string FormatLine(const std::string& label, std::size_t done, std::size_t total,
                                const std::string& unit, double elapsed_s, int bar_width);

 private:
  void Draw(bool final_line);
  std::string label_, unit_;
  std::size_t total_;
  std::atomic<std::size_t> done_{0};
  double plain_interval_s_;
  bool tty_, enabled_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
  std::mutex mutex_;
};

}  // namespace paw4d
