#pragma once
// Files: atomic writes (temporary file in the same folder, then rename), whole-file reads with
// clear errors, SHA-256, and the path checks every reader of user directories needs.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace paw4d {

namespace fs = std::filesystem;

// Writes `bytes` to `path` atomically: a reader sees the old file or the complete new one,
// never a half-written file. Creates missing parent folders. Throws IoError.
void WriteFileAtomic(const fs::path& path, std::string_view bytes);

// Calls `write(tmp_path)` to produce the file under a temporary name in the same folder, then
// renames it to `path`. For writers that need a path (OpenCV, OpenEXR, libzip). If `write`
// throws, the temporary file is removed and the exception propagates.
void WriteAtomicWith(const fs::path& path, const std::function<void(const fs::path& tmp_path)>& write);

// Reads a whole file. Throws IoError naming the file if it cannot be opened or read.
std::string ReadFileBytes(const fs::path& path);

// Reads `count` bytes at `offset`. Throws FormatError if the file is shorter.
std::string ReadFileRange(const fs::path& path, std::uint64_t offset, std::uint64_t count);

// Lower-case hex SHA-256 of a file's content / of bytes (OpenSSL EVP).
std::string Sha256File(const fs::path& path);
std::string Sha256Bytes(std::string_view bytes);

// Throws IoError unless `path` exists and is a regular file / a directory.
void RequireFile(const fs::path& path, std::string_view what = "file");
void RequireDirectory(const fs::path& path, std::string_view what = "directory");

// Resolves `relative` inside `root` and throws ValueError if the result leaves `root` (through
// "..", an absolute path or a symlink): for paths taken from user manifests.
fs::path ResolveInside(const fs::path& root, const fs::path& relative);

// Per-frame file name: FrameFileName(7, ".png") == "000007.png".
std::string FrameFileName(int frame, std::string_view extension);

// Sorted regular files in `dir` whose extension (lower case, with dot) is in `extensions`.
std::vector<fs::path> ListFiles(const fs::path& dir, const std::vector<std::string>& extensions);

}  // namespace paw4d
