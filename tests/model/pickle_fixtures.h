#pragma once
// Test pickles written once per test binary and protocol by a Python script (each python start
// costs ~1 s), each set in a temporary folder of its own that is removed at exit.
#include <map>
#include <string>
#include <unistd.h>

#include <gtest/gtest.h>

#include "core/fs.h"
#include "tests/test_util.h"

namespace paw4d::model::testing {

// Runs `python script OUT protocol` (script: a path; the folder OUT is made for it) the first
// time a (tag, protocol) pair is asked for, and returns OUT.
inline const fs::path& PickleFixtures(const std::string& python, const fs::path& script, const std::string& tag,
                                      int protocol) {
  struct Dir {
    fs::path path;
    ~Dir() {
      std::error_code ec;
      if (!path.empty()) fs::remove_all(path, ec);
    }
  };
  static std::map<std::pair<std::string, int>, Dir> dirs;
  Dir& dir = dirs[{tag, protocol}];
  if (dir.path.empty()) {
    dir.path = fs::temp_directory_path() /
               ("paw4d_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(protocol));
    fs::remove_all(dir.path);
    fs::create_directories(dir.path);
    const int rc = paw4d::testing::RunCommand(python + " " + script.string() + " " + dir.path.string() + " " +
                                              std::to_string(protocol));
    EXPECT_EQ(rc, 0) << "writing the test pickles with " << script << " failed";
  }
  return dir.path;
}

}  // namespace paw4d::model::testing
