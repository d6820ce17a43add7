#pragma once
// Directory outputs that appear whole or not at all: a command builds its output folder under a
// temporary name next to the target (same filesystem) and renames it into place on success.
#include <functional>

#include "core/fs.h"

namespace paw4d {

// A folder built as `.<target name>.staging-<pid>-<n>` beside `target` and put in place only by
// Commit(): a reader of `target` sees the old folder or the complete new one, never a partial
// one, also after a crash or SIGKILL (what is left is the hidden staging folder, removed by the
// next StagedDirectory of the same target once its process is gone).
//
// `start_from_target`: the staging folder starts as a copy of an existing target whose regular
// files are hard links (cheap for large outputs; safe because every writer of the toolkit
// replaces a file by renaming a temporary one, never writes into it), for commands that add to
// an existing output (paw4d-import merging one sequence into a prediction directory).
//
// Commit() swaps the folders with one atomic rename (renameat2 RENAME_EXCHANGE when the target
// exists, plain rename otherwise) and removes the old one. Destroyed without Commit() (an
// exception), it removes the staging folder. Throws IoError naming the folder on failure.
class StagedDirectory {
 public:
  StagedDirectory(fs::path target, bool start_from_target);
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;

  const fs::path& path() const { return staging_; }  // where to write
  const fs::path& target() const { return target_; }
  void Commit();

 private:
  fs::path target_, staging_;
  bool committed_ = false;
};

// Runs `write(staging folder)` in a StagedDirectory of `target` and commits it when `write`
// returns. A paw4d::Error thrown by `write` is rethrown (same type) with the staging folder in
// its file name replaced by `target`, so the user reads the path they gave; nothing of the
// attempt remains.
void WriteDirectoryAtomic(const fs::path& target, bool start_from_target,
                          const std::function<void(const fs::path& staging)>& write);

}  // namespace paw4d
