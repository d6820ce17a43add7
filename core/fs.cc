#include "core/fs.h"

#include <openssl/evp.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <memory>
#include <random>

#include <fmt/format.h>

#include "core/errors.h"

namespace paw4d {
namespace {

fs::path TemporaryPathFor(const fs::path& path) {
  static std::atomic<unsigned> counter{0};
  std::string name = fmt::format(".{}.tmp-{}-{}", path.filename().string(), ::getpid(), counter++);
  return path.parent_path() / name;
}

void CreateParent(const fs::path& path) {
  fs::path parent = path.parent_path();
  if (parent.empty()) return;
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw IoError(parent.string(), "cannot create folder: " + ec.message(), "check permissions and free space");
}

void RenameInto(const fs::path& tmp, const fs::path& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(path.string(), "cannot rename the finished temporary file into place: " + ec.message());
  }
}

std::string HexDigest(EVP_MD_CTX* ctx) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_DigestFinal_ex(ctx, digest, &length) != 1) throw InternalError("", "SHA-256 finalisation failed");
  std::string hex;
  hex.reserve(2 * length);
  for (unsigned i = 0; i < length; ++i) hex += fmt::format("{:02x}", digest[i]);
  return hex;
}

using DigestContext = std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)>;
DigestContext NewSha256() {
  DigestContext ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!ctx || EVP_DigestInit_ex(ctx.get(), EVP_sha256(), nullptr) != 1)
    throw InternalError("", "cannot initialise SHA-256 (OpenSSL)");
  return ctx;
}

}  // namespace

void WriteAtomicWith(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  CreateParent(path);
  fs::path tmp = TemporaryPathFor(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  if (!fs::exists(tmp)) throw IoError(path.string(), "the writer produced no file");
  RenameInto(tmp, path);
}

void WriteFileAtomic(const fs::path& path, std::string_view bytes) {
  WriteAtomicWith(path, [&](const fs::path& tmp) {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f)
      throw IoError(path.string(), fmt::format("cannot create a file in its folder: {}", std::strerror(errno)),
                    "check permissions and free space");
    errno = 0;
    bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
    ok = (std::fflush(f) == 0) && ok;
    int error = errno;  // ENOSPC on a full disk
    if (std::fclose(f) != 0) ok = false, error = error ? error : errno;
    if (!ok)
      throw IoError(path.string(), fmt::format("write failed: {}", std::strerror(error ? error : EIO)),
                    "free space on that disk or write the output elsewhere");
  });
}

std::string ReadFileBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string(), "cannot open for reading", "check that the file exists and is readable");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw IoError(path.string(), "read failed");
  return bytes;
}

std::string ReadFileRange(const fs::path& path, std::uint64_t offset, std::uint64_t count) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string(), "cannot open for reading", "check that the file exists and is readable");
  in.seekg(static_cast<std::streamoff>(offset));
  std::string bytes(count, '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(count));
  if (static_cast<std::uint64_t>(in.gcount()) != count)
    throw FormatError(path.string(), fmt::format("file ends before byte {}", offset + count), "the file is truncated");
  return bytes;
}

std::string Sha256Bytes(std::string_view bytes) {
  DigestContext ctx = NewSha256();
  EVP_DigestUpdate(ctx.get(), bytes.data(), bytes.size());
  return HexDigest(ctx.get());
}

std::string Sha256File(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string(), "cannot open for hashing");
  DigestContext ctx = NewSha256();
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    if (in.gcount() > 0) EVP_DigestUpdate(ctx.get(), buffer.data(), static_cast<size_t>(in.gcount()));
  }
  if (in.bad()) throw IoError(path.string(), "read failed while hashing");
  return HexDigest(ctx.get());
}

void RequireFile(const fs::path& path, std::string_view what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw IoError(path.string(), fmt::format("{} not found", what), "check the path");
}

void RequireDirectory(const fs::path& path, std::string_view what) {
  std::error_code ec;
  if (!fs::is_directory(path, ec))
    throw IoError(path.string(), fmt::format("{} not found or not a directory", what), "check the path");
}

fs::path ResolveInside(const fs::path& root, const fs::path& relative) {
  if (relative.is_absolute())
    throw ValueError(relative.string(), "absolute path where a path relative to " + root.string() + " is required");
  for (const auto& part : relative)
    if (part == "..") throw ValueError((root / relative).string(), "path leaves its directory through '..'");
  std::error_code ec;
  fs::path canonical_root = fs::weakly_canonical(root, ec);
  fs::path resolved = fs::weakly_canonical(root / relative, ec);
  if (ec) throw IoError((root / relative).string(), "cannot resolve path: " + ec.message());
  auto [root_end, unused] = std::mismatch(canonical_root.begin(), canonical_root.end(), resolved.begin(), resolved.end());
  if (root_end != canonical_root.end())
    throw ValueError((root / relative).string(), "path leaves its directory (symlink to " + resolved.string() + ")",
                     "copy the file into the directory instead of linking it");
  return root / relative;
}

std::string FrameFileName(int frame, std::string_view extension) {
  return fmt::format("{:06d}{}", frame, extension);
}

std::vector<fs::path> ListFiles(const fs::path& dir, const std::vector<std::string>& extensions) {
  RequireDirectory(dir);
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (extensions.empty() || std::find(extensions.begin(), extensions.end(), ext) != extensions.end())
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace paw4d
