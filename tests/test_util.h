#pragma once
// Helpers shared by the tests: a clean temporary directory per test, and reading the
// environment CTest sets (source dir, system python, blender).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace paw4d::testing {

// A fresh, empty directory named after the running test; removed when the object dies.
class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info ? info->test_suite_name() : "suite") + "_" + (info ? info->name() : "test");
    for (char& c : name)
      if (c == '/') c = '_';
    path_ = std::filesystem::temp_directory_path() / ("paw4d_test_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    if (!std::getenv("PAW4D_KEEP_TEST_FILES")) {
      std::error_code ec;
      std::filesystem::remove_all(path_, ec);
    }
  }
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

inline std::string EnvOr(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value && *value ? std::string(value) : fallback;
}

// Path to a built command (e.g. "paw4d-gen") in the build tree.
inline std::string ToolPath(const std::string& tool) { return EnvOr("PAW4D_BINARY_DIR", ".") + "/bin/" + tool; }

// /usr/bin/python3 with numpy available, or "" when it is not installed.
inline std::string SystemPythonWith(const std::string& module) {
  std::string python = EnvOr("PAW4D_SYSTEM_PYTHON", "/usr/bin/python3");
  std::string probe = python + " -c 'import " + module + "' >/dev/null 2>&1";
  return std::system(probe.c_str()) == 0 ? python : std::string();
}

// Runs a shell command, returns its exit code (not the raw wait status).
inline int RunCommand(const std::string& command) {
  int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Expects `fn()` to throw E whose one-line message contains `needle`; any other outcome fails.
template <typename E, typename F>
void ExpectError(F&& fn, const std::string& needle) {
  try {
    fn();
    FAIL() << "expected an error containing '" << needle << "'";
  } catch (const E& e) {
    EXPECT_NE(e.OneLine().find(needle), std::string::npos) << e.OneLine();
  } catch (const std::exception& e) {
    FAIL() << "wrong exception type: " << e.what();
  }
}

}  // namespace paw4d::testing
