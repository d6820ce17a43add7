// Directory outputs that appear whole or not at all (core/staged_dir.h).
#include "core/staged_dir.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <map>

#include "core/errors.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).string()] = ReadFileBytes(e.path());
  return files;
}

size_t Entries(const fs::path& dir) {
  return static_cast<size_t>(std::distance(fs::directory_iterator(dir), fs::directory_iterator()));
}

TEST(StagedDirectory, NewOutputAppearsOnlyOnCommit) {
  TempDir tmp;
  const fs::path out = tmp / "sub" / "out";
  StagedDirectory staged(out, true);
  WriteFileAtomic(staged.path() / "a" / "x.txt", "x");
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(staged.path().parent_path(), out.parent_path());  // same filesystem: rename works
  staged.Commit();
  EXPECT_EQ(Snapshot(out), (std::map<std::string, std::string>{{"a/x.txt", "x"}}));
  EXPECT_EQ(Entries(tmp / "sub"), 1u);
}

TEST(StagedDirectory, UpdateStartsFromTheOldOutputAndNeverTouchesItBeforeCommit) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  WriteFileAtomic(out / "keep.txt", "old keep");
  WriteFileAtomic(out / "seq" / "replace.txt", "old replace");
  {
    StagedDirectory staged(out, true);
    EXPECT_EQ(Snapshot(staged.path()), Snapshot(out));  // hard-linked copy
    WriteFileAtomic(staged.path() / "seq" / "replace.txt", "new");  // replaced by rename: the link breaks
    fs::remove(staged.path() / "keep.txt");
    EXPECT_EQ(ReadFileBytes(out / "seq" / "replace.txt"), "old replace");
    EXPECT_TRUE(fs::exists(out / "keep.txt"));
    staged.Commit();
  }
  EXPECT_EQ(Snapshot(out), (std::map<std::string, std::string>{{"seq/replace.txt", "new"}}));
  EXPECT_EQ(Entries(tmp.path()), 1u);  // the previous output is gone, no staging folder left
}

TEST(StagedDirectory, FailureLeavesTheTargetAsItWasAndErrorsNameTheTarget) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  WriteFileAtomic(out / "a.txt", "a");
  try {
    WriteDirectoryAtomic(out, true, [](const fs::path& staging) {
      WriteFileAtomic(staging / "a.txt", "half");
      throw FormatError((staging / "b.txt").string(), "broken", "fix " + staging.string());
    });
    FAIL() << "expected the FormatError";
  } catch (const FormatError& e) {
    EXPECT_EQ(e.file(), (out / "b.txt").string());
    EXPECT_EQ(e.hint(), "fix " + out.string());
  }
  EXPECT_EQ(Snapshot(out), (std::map<std::string, std::string>{{"a.txt", "a"}}));
  EXPECT_EQ(Entries(tmp.path()), 1u);
  // Without an earlier output nothing appears.
  EXPECT_THROW(WriteDirectoryAtomic(tmp / "new", false, [](const fs::path&) { throw IoError("", "disk full"); }), IoError);
  EXPECT_FALSE(fs::exists(tmp / "new"));
  EXPECT_EQ(Entries(tmp.path()), 1u);
}

TEST(StagedDirectory, StagingOfAKilledProcessIsRemovedByTheNextRun) {
  TempDir tmp;
  const fs::path out = tmp / "out";
  const pid_t child = ::fork();
  if (child == 0) {
    StagedDirectory staged(out, false);  // the child dies without Commit or destructor
    WriteFileAtomic(staged.path() / "partial.txt", "p");
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_EQ(Entries(tmp.path()), 1u);  // the abandoned ".out.staging-<pid>-0"
  EXPECT_FALSE(fs::exists(out));
  WriteDirectoryAtomic(out, false, [](const fs::path& staging) { WriteFileAtomic(staging / "done.txt", "d"); });
  EXPECT_EQ(Entries(tmp.path()), 1u);  // only out
  EXPECT_EQ(Snapshot(out), (std::map<std::string, std::string>{{"done.txt", "d"}}));
}

TEST(StagedDirectory, ATargetThatIsAFileIsRefused) {
  TempDir tmp;
  WriteFileAtomic(tmp / "out", "file");
  EXPECT_THROW(WriteDirectoryAtomic(tmp / "out", false, [](const fs::path&) {}), IoError);
  EXPECT_EQ(ReadFileBytes(tmp / "out"), "file");
  EXPECT_EQ(Entries(tmp.path()), 1u);
}

}  // namespace
}  // namespace paw4d
