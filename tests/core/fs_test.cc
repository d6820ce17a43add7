// Tests of core/fs.h: atomic writes, reads, SHA-256 against published test vectors, and the
// path checks for paths taken from user manifests.
#include "core/fs.h"

#include <fstream>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

TEST(FsTest, AtomicWriteLeavesOnlyTheFile) {
  TempDir dir;
  fs::path path = dir / "sub/folder/out.bin";  // parents are created
  std::string bytes("binary\0data\xff", 12);
  WriteFileAtomic(path, bytes);
  EXPECT_EQ(ReadFileBytes(path), bytes);
  EXPECT_EQ(Entries(path.parent_path()), std::vector<std::string>{"out.bin"});
  // Overwrite replaces the content completely (shorter content, no leftover tail).
  WriteFileAtomic(path, "new");
  EXPECT_EQ(ReadFileBytes(path), "new");
  EXPECT_EQ(Entries(path.parent_path()), std::vector<std::string>{"out.bin"});
}

TEST(FsTest, FailingWriterLeavesNothing) {
  TempDir dir;
  fs::path path = dir / "out.txt";
  fs::path seen_tmp;
  EXPECT_THROW(WriteAtomicWith(path,
                               [&](const fs::path& tmp) {
                                 seen_tmp = tmp;
                                 std::ofstream(tmp) << "half-written";
                                 throw ValueError("", "writer failed");
                               }),
               ValueError);
  EXPECT_EQ(seen_tmp.parent_path(), path.parent_path());  // temporary in the same folder
  EXPECT_NE(seen_tmp, path);
  EXPECT_TRUE(Entries(dir.path()).empty());
  // With an existing file, a failing writer leaves the old content.
  WriteFileAtomic(path, "old");
  EXPECT_THROW(WriteAtomicWith(path,
                               [&](const fs::path& tmp) {
                                 std::ofstream(tmp) << "partial";
                                 throw IoError(tmp.string(), "disk full");
                               }),
               IoError);
  EXPECT_EQ(ReadFileBytes(path), "old");
  EXPECT_EQ(Entries(dir.path()), std::vector<std::string>{"out.txt"});
  // A writer that produces nothing is an error, and the old file stays.
  EXPECT_THROW(WriteAtomicWith(path, [](const fs::path&) {}), IoError);
  EXPECT_EQ(ReadFileBytes(path), "old");
}

TEST(FsTest, ReadErrors) {
  TempDir dir;
  try {
    ReadFileBytes(dir / "missing.bin");
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(e.OneLine().find("missing.bin: cannot open for reading"), std::string::npos) << e.OneLine();
  }
  WriteFileAtomic(dir / "ten.bin", "0123456789");
  EXPECT_EQ(ReadFileRange(dir / "ten.bin", 3, 4), "3456");
  EXPECT_EQ(ReadFileRange(dir / "ten.bin", 10, 0), "");
  EXPECT_THROW(ReadFileRange(dir / "ten.bin", 8, 3), FormatError);
  EXPECT_THROW(ReadFileRange(dir / "ten.bin", 20, 1), FormatError);
  EXPECT_THROW(ReadFileRange(dir / "missing.bin", 0, 1), IoError);
}

TEST(FsTest, Sha256KnownVectors) {
  // FIPS 180-2 test vectors.
  EXPECT_EQ(Sha256Bytes("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(Sha256Bytes(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(Sha256Bytes("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  TempDir dir;
  WriteFileAtomic(dir / "abc.txt", "abc");
  EXPECT_EQ(Sha256File(dir / "abc.txt"), Sha256Bytes("abc"));
  // One million 'a' (FIPS 180-2), spanning the file reader's 1 MiB buffer boundary.
  WriteFileAtomic(dir / "million.txt", std::string(1000000, 'a'));
  EXPECT_EQ(Sha256File(dir / "million.txt"), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  std::string big(3 * (1 << 20) + 17, 'x');
  for (std::size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7 % 251);
  WriteFileAtomic(dir / "big.bin", big);
  EXPECT_EQ(Sha256File(dir / "big.bin"), Sha256Bytes(big));
  EXPECT_THROW(Sha256File(dir / "missing"), IoError);
}

TEST(FsTest, ResolveInside) {
  TempDir dir;
  fs::path root = dir / "root";
  fs::create_directories(root / "seq/rgb");
  fs::create_directories(dir / "outside");
  WriteFileAtomic(root / "seq/rgb/000000.png", "x");
  WriteFileAtomic(dir / "outside/secret.txt", "s");

  EXPECT_EQ(ResolveInside(root, "seq/rgb/000000.png"), root / "seq/rgb/000000.png");
  EXPECT_EQ(ResolveInside(root, "seq/not_yet_written.png"), root / "seq/not_yet_written.png");
  EXPECT_THROW(ResolveInside(root, "../outside/secret.txt"), ValueError);
  EXPECT_THROW(ResolveInside(root, "seq/../../outside/secret.txt"), ValueError);
  EXPECT_THROW(ResolveInside(root, "seq/.."), ValueError);  // any ".." component is refused
  EXPECT_THROW(ResolveInside(root, (dir / "outside/secret.txt").string()), ValueError);
  EXPECT_THROW(ResolveInside(root, "/etc/passwd"), ValueError);

  // Symlinks: one leaving the root is refused, one staying inside is fine.
  fs::create_directory_symlink(dir / "outside", root / "escape");
  fs::create_symlink(root / "seq/rgb/000000.png", root / "alias.png");
  try {
    ResolveInside(root, "escape/secret.txt");
    FAIL() << "symlink leaving the root was accepted";
  } catch (const ValueError& e) {
    EXPECT_NE(e.OneLine().find("symlink"), std::string::npos) << e.OneLine();
  }
  EXPECT_EQ(ResolveInside(root, "alias.png"), root / "alias.png");
  // A sibling folder sharing the root's name as a prefix is outside ("root" vs "root2").
  fs::create_directories(dir / "root2");
  fs::create_directory_symlink(dir / "root2", root / "sibling");
  EXPECT_THROW(ResolveInside(root, "sibling/x"), ValueError);
}

TEST(FsTest, FrameFileNameAndListFiles) {
  EXPECT_EQ(FrameFileName(7, ".png"), "000007.png");
  EXPECT_EQ(FrameFileName(0, ".exr"), "000000.exr");
  EXPECT_EQ(FrameFileName(1234567, ".ply"), "1234567.ply");
  TempDir dir;
  for (const char* name : {"000002.png", "000000.png", "000001.PNG", "notes.txt", "000003.jpg"})
    WriteFileAtomic(dir / name, "x");
  fs::create_directories(dir / "folder.png");
  std::vector<fs::path> pngs = ListFiles(dir.path(), {".png"});
  ASSERT_EQ(pngs.size(), 3u);
  EXPECT_EQ(pngs[0].filename(), "000000.png");
  EXPECT_EQ(pngs[1].filename(), "000001.PNG");
  EXPECT_EQ(pngs[2].filename(), "000002.png");
  EXPECT_EQ(ListFiles(dir.path(), {".png", ".jpg"}).size(), 4u);
  EXPECT_EQ(ListFiles(dir.path(), {}).size(), 5u);  // every regular file, not the folder
  EXPECT_THROW(ListFiles(dir / "missing", {".png"}), IoError);
}

TEST(FsTest, RequireFileAndDirectory) {
  TempDir dir;
  WriteFileAtomic(dir / "f.txt", "x");
  EXPECT_NO_THROW(RequireFile(dir / "f.txt"));
  EXPECT_THROW(RequireFile(dir.path()), IoError);
  EXPECT_THROW(RequireFile(dir / "none", "mesh"), IoError);
  EXPECT_NO_THROW(RequireDirectory(dir.path()));
  EXPECT_THROW(RequireDirectory(dir / "f.txt"), IoError);
}

}  // namespace
}  // namespace paw4d
