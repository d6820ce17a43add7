#pragma once
// Helpers of the formats/ reader and writer tests: a JSON object's keys in file order, and the
// one-line error a bad file must give.
#include <functional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::formats::testing {

inline std::vector<std::string> Keys(const Json& object) {
  std::vector<std::string> keys;
  for (auto it = object.begin(); it != object.end(); ++it) keys.push_back(it.key());
  return keys;
}

// Runs `read` and returns the one line of the error E it must throw (empty when it throws none).
template <typename E>
std::string ErrorLine(const std::function<void()>& read) {
  try {
    read();
  } catch (const E& e) {
    return e.OneLine();
  }
  return "";
}

// `line` is one line that names `file` and contains `what`.
inline void ExpectOneLineNaming(const std::string& line, const fs::path& file, const std::string& what) {
  EXPECT_NE(line.find(file.string()), std::string::npos) << line;
  EXPECT_NE(line.find(what), std::string::npos) << line;
  EXPECT_EQ(line.find('\n'), std::string::npos) << line;
}

// The checks every formats/ reader shares, run by `read` on `file`: no file is an IoError naming
// it; `valid` with a newer major version, or with format `other_format`, is one FormatError line
// naming the file and the value. Leaves `valid` written to `file`.
inline void ExpectHeaderChecks(const fs::path& file, const Json& valid, const std::function<void()>& read,
                        const std::string& other_format) {
  fs::remove(file);
  EXPECT_NE(ErrorLine<IoError>(read).find(file.string()), std::string::npos) << "no " << file;
  Json newer = valid;
  newer["format_version"] = "99.0.0";
  WriteJson(file, newer);
  ExpectOneLineNaming(ErrorLine<FormatError>(read), file, "99.0.0");
  Json other = valid;
  other["format"] = other_format;
  WriteJson(file, other);
  ExpectOneLineNaming(ErrorLine<FormatError>(read), file, other_format);
  WriteJson(file, valid);
  EXPECT_NO_THROW(read());
}

}  // namespace paw4d::formats::testing
