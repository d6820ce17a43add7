#pragma once
// The toolkit's exception hierarchy. Every error carries the file it concerns (may be empty),
// the problem, and a hint saying what to do. Commands turn them into one line on stderr and an
// exit code (see core/cli.h): 1 for failures, 2 for usage errors.
//
//   throw FormatError(path, "expected 1234 bytes, found 1200", "re-export the file");
//   PAW4D_CHECK(n > 0, "empty mesh");           // internal invariant: [file.cc:42] empty mesh
//   PAW4D_CHECK_VALUE(fx > 0, "fx must be positive, got {}", fx);
#include <filesystem>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace paw4d {

class Error : public std::runtime_error {
 public:
  Error(std::string file, std::string problem, std::string hint = {});
  const std::string& file() const { return file_; }
  const std::string& problem() const { return problem_; }
  const std::string& hint() const { return hint_; }
  // "file: problem (hint)" on one line.
  std::string OneLine() const;

 private:
  std::string file_, problem_, hint_;
};

// A file could not be opened, read, written or renamed.
class IoError : public Error {
 public:
  using Error::Error;
};
// A file was read but its content is not what its format says (size, header, counts, version).
class FormatError : public Error {
 public:
  using Error::Error;
};
// A value is out of its allowed range (NaN, negative focal length, index out of range, ...).
class ValueError : public Error {
 public:
  using Error::Error;
};
// The command line is wrong (unknown option, missing argument). Exit code 2.
class UsageError : public Error {
 public:
  using Error::Error;
};
// A broken internal invariant: a bug in the toolkit, never the user's fault.
class InternalError : public Error {
 public:
  using Error::Error;
};

// Shortens an absolute source path to "dir/file.cc" for [file:line] prefixes.
std::string SourceLocation(const char* file, int line);

}  // namespace paw4d

// Throws InternalError("[file.cc:line] message") when cond is false.
#define PAW4D_CHECK(cond, ...)                                                          \
  do {                                                                                  \
    if (!(cond))                                                                        \
      throw ::paw4d::InternalError(                                                     \
          "", fmt::format("[{}] check failed: {}: {}", ::paw4d::SourceLocation(__FILE__, __LINE__), \
                          #cond, fmt::format(__VA_ARGS__)));                            \
  } while (false)

// Throws ValueError("[file.cc:line] message") when cond is false: for checks on user values.
#define PAW4D_CHECK_VALUE(cond, ...)                                                    \
  do {                                                                                  \
    if (!(cond))                                                                        \
      throw ::paw4d::ValueError(                                                        \
          "", fmt::format("[{}] {}", ::paw4d::SourceLocation(__FILE__, __LINE__),        \
                          fmt::format(__VA_ARGS__)));                                   \
  } while (false)
