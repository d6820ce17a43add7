#pragma once
// Helpers of the crash-safety tests (issue 18): start a command as a child process (to kill it
// with SIGKILL at a chosen moment), wait for its exit code, and mount a small tmpfs to fill up.
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/mount.h>
#include <sys/statvfs.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

extern char** environ;

namespace paw4d::testing {

// Starts `args` (args[0] a path) as a child process with this process's environment; with
// `new_group` in a process group of its own (pid = group id), so that kill(-pid, SIGKILL)
// reaches the processes it starts too. Stdout and stderr go to `log` when given. Returns the pid,
// -1 when the process cannot be started.
inline pid_t SpawnProcess(const std::vector<std::string>& args, bool new_group = false, const std::string& log = "") {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  if (new_group) {
    posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
    posix_spawnattr_setpgroup(&attr, 0);
  }
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  if (!log.empty()) {
    posix_spawn_file_actions_addopen(&files, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&files, STDOUT_FILENO, STDERR_FILENO);
  }
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &files, &attr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&files);
  posix_spawnattr_destroy(&attr);
  return rc == 0 ? pid : -1;
}

// Waits for the child `pid`: its exit code, 128 + the signal when a signal ended it, -1 when
// `pid` is not a child.
inline int WaitExitCode(pid_t pid) {
  int status = 0;
  if (pid <= 0 || ::waitpid(pid, &status, 0) != pid) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// A tmpfs of `bytes` mounted on the (created) folder `dir` for the object's lifetime, to run a
// command into a disk that fills up. Mounting needs root (CAP_SYS_ADMIN) outside a restricted
// container: check mounted() and skip the test otherwise (error() says why).
class SmallTmpfs {
 public:
  SmallTmpfs(const std::filesystem::path& dir, std::uint64_t bytes) : dir_(dir) {
    std::filesystem::create_directories(dir_);
    const std::string options = "size=" + std::to_string(bytes);
    if (::mount("tmpfs", dir_.c_str(), "tmpfs", 0, options.c_str()) == 0) {
      mounted_ = true;
    } else {
      error_ = std::string("mount -t tmpfs: ") + std::strerror(errno);
    }
  }
  ~SmallTmpfs() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
  }
  SmallTmpfs(const SmallTmpfs&) = delete;
  SmallTmpfs& operator=(const SmallTmpfs&) = delete;
  bool mounted() const { return mounted_; }
  const std::string& error() const { return error_; }
  const std::filesystem::path& path() const { return dir_; }

  // Free bytes on the tmpfs.
  std::uint64_t FreeBytes() const {
    struct statvfs s {};
    return ::statvfs(dir_.c_str(), &s) == 0 ? std::uint64_t(s.f_bavail) * s.f_frsize : 0;
  }
  // Removes everything on the tmpfs, then writes a filler file so that `free` bytes stay free.
  void LeaveFree(std::uint64_t free) const {
    for (const auto& entry : std::filesystem::directory_iterator(dir_)) std::filesystem::remove_all(entry.path());
    const std::uint64_t available = FreeBytes();
    if (available <= free) return;
    std::ofstream filler(dir_ / "filler", std::ios::binary);
    const std::string block(4096, '\0');
    for (std::uint64_t n = (available - free) / block.size(); n > 0; --n) filler.write(block.data(), block.size());
  }

 private:
  std::filesystem::path dir_;
  bool mounted_ = false;
  std::string error_;
};

}  // namespace paw4d::testing
