#include "core/staged_dir.h"

#include <fcntl.h>
#include <signal.h>
#include <stdio.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include <fmt/format.h>

#include "core/errors.h"

namespace paw4d {
namespace {

std::string StagingPrefix(const fs::path& target) { return "." + target.filename().string() + ".staging-"; }

// Removes staging folders of `target` left by processes that no longer run (a killed import).
void RemoveAbandonedStaging(const fs::path& target) {
  const fs::path parent = target.parent_path().empty() ? fs::path(".") : target.parent_path();
  const std::string prefix = StagingPrefix(target);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(parent, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0) continue;
    const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
    if (pid > 0 && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) fs::remove_all(entry.path(), ec);
  }
}

// Copies the tree `from` into the existing empty folder `to`, regular files as hard links.
void LinkTree(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(from); it != fs::recursive_directory_iterator(); ++it) {
    const fs::path destination = to / fs::relative(it->path(), from);
    if (it->is_symlink()) {
      fs::copy_symlink(it->path(), destination, ec);
    } else if (it->is_directory()) {
      fs::create_directory(destination, ec);
    } else {
      fs::create_hard_link(it->path(), destination, ec);
      if (ec) fs::copy_file(it->path(), destination, ec);  // e.g. a filesystem without hard links
    }
    if (ec)
      throw IoError(destination.string(), "cannot stage a copy of the existing output: " + ec.message(),
                    "check permissions and free space");
  }
}

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  for (size_t at = text.find(from); !from.empty() && at != std::string::npos; at = text.find(from, at + to.size()))
    text.replace(at, from.size(), to);
  return text;
}

}  // namespace

StagedDirectory::StagedDirectory(fs::path target, bool start_from_target) : target_(std::move(target)) {
  static std::atomic<unsigned> counter{0};
  std::error_code ec;
  if (!target_.parent_path().empty()) fs::create_directories(target_.parent_path(), ec);
  RemoveAbandonedStaging(target_);
  staging_ = target_.parent_path() / fmt::format("{}{}-{}", StagingPrefix(target_), ::getpid(), counter++);
  fs::remove_all(staging_, ec);
  if (!fs::create_directory(staging_, ec) || ec)
    throw IoError(staging_.string(), "cannot create the staging folder: " + ec.message(),
                  "check that the parent folder of the output is writable");
  if (start_from_target && fs::is_directory(target_, ec)) LinkTree(target_, staging_);
}

StagedDirectory::~StagedDirectory() {
  if (committed_) return;
  std::error_code ec;
  fs::remove_all(staging_, ec);
}

void StagedDirectory::Commit() {
  std::error_code ec;
  if (fs::exists(target_, ec)) {
    if (!fs::is_directory(target_, ec))
      throw IoError(target_.string(), "exists and is not a folder", "remove it or choose another output path");
    // One atomic step: the staging folder becomes the target, the old target the staging name.
    if (::renameat2(AT_FDCWD, staging_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
      if (errno != EINVAL && errno != ENOSYS)
        throw IoError(target_.string(), fmt::format("cannot rename the finished output into place: {}", std::strerror(errno)));
      // No RENAME_EXCHANGE on this filesystem: two renames (the target is briefly absent, never partial).
      const fs::path old = staging_.string() + ".old";
      fs::rename(target_, old, ec);
      if (!ec) fs::rename(staging_, target_, ec);
      if (ec) throw IoError(target_.string(), "cannot rename the finished output into place: " + ec.message());
      fs::remove_all(old, ec);
      committed_ = true;
      return;
    }
    fs::remove_all(staging_, ec);  // now the previous output
    committed_ = true;
    return;
  }
  fs::rename(staging_, target_, ec);
  if (ec) throw IoError(target_.string(), "cannot rename the finished output into place: " + ec.message());
  committed_ = true;
}

void WriteDirectoryAtomic(const fs::path& target, bool start_from_target,
                          const std::function<void(const fs::path& staging)>& write) {
  StagedDirectory staged(target, start_from_target);
  const std::string from = staged.path().string(), to = target.string();
  auto fix = [&](const std::string& text) { return Replace(text, from, to); };
  try {
    write(staged.path());
  } catch (const UsageError& e) {
    throw UsageError(fix(e.file()), fix(e.problem()), fix(e.hint()));
  } catch (const IoError& e) {
    throw IoError(fix(e.file()), fix(e.problem()), fix(e.hint()));
  } catch (const FormatError& e) {
    throw FormatError(fix(e.file()), fix(e.problem()), fix(e.hint()));
  } catch (const ValueError& e) {
    throw ValueError(fix(e.file()), fix(e.problem()), fix(e.hint()));
  } catch (const InternalError& e) {
    throw InternalError(fix(e.file()), fix(e.problem()), fix(e.hint()));
  }
  staged.Commit();
}

}  // namespace paw4d
