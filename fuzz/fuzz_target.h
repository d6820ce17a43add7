#pragma once
// Shared pieces of the fuzz targets (docs/reliability.md). Each target defines
// LLVMFuzzerTestOneInput; libFuzzer drives it in the fuzz build (PAW4D_FUZZ=ON, clang), and
// regress_main.cc feeds it every file of its corpus in the normal test suite.
//
// The contract every reader must keep on arbitrary bytes: return normally or throw one of the
// toolkit's user-facing errors (IoError, FormatError, ValueError). Anything else is a finding:
// a crash or sanitizer report, an InternalError (a broken invariant reached from input), or any
// other exception (std::bad_alloc, nlohmann::json, cv::Exception, ...), which escapes and aborts.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "core/errors.h"
#include "core/fs.h"
#include "core/log.h"

namespace paw4d::fuzz {

// Warnings and progress of the readers would flood the fuzzer's output: logging is off.
inline const bool kLoggingOff = (SetLogLevel(LogLevel::kOff), true);

// A private scratch folder for this process (in /dev/shm when it exists: no disk writes per
// input), removed at exit.
inline const fs::path& ScratchDir() {
  static const fs::path dir = [] {
    const fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("paw4d-fuzz-" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    std::atexit([] { std::error_code ec; fs::remove_all(ScratchDir(), ec); });
    return d;
  }();
  return dir;
}

// Writes the input to `relative` inside the scratch folder (readers that take a path see a real
// file with the extension they dispatch on) and returns its path.
inline fs::path WriteInput(const uint8_t* data, size_t size, const fs::path& relative) {
  const fs::path path = ScratchDir() / relative;
  fs::create_directories(path.parent_path());
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) std::abort();
  if (size > 0 && std::fwrite(data, 1, size, f) != size) std::abort();
  std::fclose(f);
  return path;
}

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// PAW4D_FUZZ_VERBOSE=1 prints each reader's outcome (to check that the seeds are read, not refused).
inline bool Verbose() {
  static const bool verbose = std::getenv("PAW4D_FUZZ_VERBOSE") != nullptr;
  return verbose;
}

// Runs `read`; a user-facing error is the expected outcome for bad input, an InternalError is a
// finding (abort so libFuzzer keeps the input), anything else propagates and aborts.
template <typename F>
int Expect(F&& read) {
  try {
    read();
  } catch (const InternalError& e) {
    std::fprintf(stderr, "finding: internal error reached from input: %s\n", e.what());
    std::abort();
  } catch (const Error& e) {
    // A clear IoError / FormatError / ValueError: the reader did its job.
    if (Verbose()) std::fprintf(stderr, "  refused: %s\n", e.OneLine().c_str());
    return 0;
  }
  if (Verbose()) std::fprintf(stderr, "  read\n");
  return 0;
}

}  // namespace paw4d::fuzz
