#include "core/anime.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/limits.h"

namespace paw4d {
namespace {

constexpr std::uint64_t kHeaderBytes = 12;
constexpr const char* kNotAnime = "truncated or not a DeformingThings4D .anime file";

std::int32_t ReadInt32Le(const char* p) {
  std::uint32_t u = static_cast<std::uint32_t>(static_cast<unsigned char>(p[0])) |
                    static_cast<std::uint32_t>(static_cast<unsigned char>(p[1])) << 8 |
                    static_cast<std::uint32_t>(static_cast<unsigned char>(p[2])) << 16 |
                    static_cast<std::uint32_t>(static_cast<unsigned char>(p[3])) << 24;
  std::int32_t v;
  std::memcpy(&v, &u, 4);
  return v;
}

float ReadFloatLe(const char* p) {
  std::int32_t bits = ReadInt32Le(p);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

void AppendInt32Le(std::string& out, std::int32_t v) {
  std::uint32_t u;
  std::memcpy(&u, &v, 4);
  char b[4] = {static_cast<char>(u & 0xff), static_cast<char>((u >> 8) & 0xff), static_cast<char>((u >> 16) & 0xff),
               static_cast<char>((u >> 24) & 0xff)};
  out.append(b, 4);
}

void AppendFloatLe(std::string& out, float f) {
  std::int32_t bits;
  std::memcpy(&bits, &f, 4);
  AppendInt32Le(out, bits);
}

// 12 + 12·nv + 12·nt + 12·(nf-1)·nv, or false on uint64 overflow. Counts must be positive.
bool ExpectedSize(std::int64_t nf, std::int64_t nv, std::int64_t nt, std::uint64_t* size) {
  std::uint64_t offsets = 0, a = 0, b = 0, sum = 0;
  if (__builtin_mul_overflow(static_cast<std::uint64_t>(nf - 1), static_cast<std::uint64_t>(nv), &offsets)) return false;
  if (__builtin_add_overflow(offsets, static_cast<std::uint64_t>(nv), &a)) return false;  // all frames' vertices
  if (__builtin_add_overflow(a, static_cast<std::uint64_t>(nt), &b)) return false;
  if (__builtin_mul_overflow(b, std::uint64_t{12}, &sum)) return false;
  if (__builtin_add_overflow(sum, kHeaderBytes, size)) return false;
  return true;
}

std::uint64_t FrameOffsetBytes(int nv, int nt, int frame) {
  // Offsets of frame i (i >= 1) are the (i-1)-th block after the faces.
  return kHeaderBytes + 12ull * static_cast<std::uint64_t>(nv) + 12ull * static_cast<std::uint64_t>(nt) +
         12ull * static_cast<std::uint64_t>(frame - 1) * static_cast<std::uint64_t>(nv);
}

// Decodes nv×3 float32 values and checks that they are finite.
MatX3d DecodeVertices(const char* data, int nv, const std::string& file, const std::string& what) {
  MatX3d v(nv, 3);
  double* out = v.data();
  for (std::int64_t k = 0; k < 3ll * nv; ++k) {
    float f = ReadFloatLe(data + 4 * k);
    if (!std::isfinite(f))
      throw FormatError(file,
                        fmt::format("{}: vertex {} coordinate {} is {} (non-finite value)", what, k / 3, "xyz"[k % 3],
                                    static_cast<double>(f)),
                        "the animation is corrupt; re-export it");
    out[k] = f;
  }
  return v;
}

}  // namespace

AnimeReader::AnimeReader(const fs::path& path) : path_(path) {
  const std::string file = path.string();
  RequireFile(path, ".anime file");
  std::error_code ec;
  std::uint64_t file_size = fs::file_size(path, ec);
  if (ec) throw IoError(file, "cannot read the file size: " + ec.message());
  if (file_size < kHeaderBytes)
    throw FormatError(file, fmt::format("file has {} bytes, fewer than the 12-byte header", file_size), kNotAnime);
  std::string header = ReadFileRange(path, 0, kHeaderBytes);
  std::int32_t nf = ReadInt32Le(header.data());
  std::int32_t nv = ReadInt32Le(header.data() + 4);
  std::int32_t nt = ReadInt32Le(header.data() + 8);
  if (nf <= 0 || nv <= 0 || nt <= 0)
    throw FormatError(file,
                      fmt::format("header counts must be positive, found nf={} nv={} nt={} (frames, vertices, "
                                  "triangles)",
                                  nf, nv, nt),
                      kNotAnime);
  CheckCeiling(Ceiling::kFrames, static_cast<std::uint64_t>(nf), file, "frame count", "frames");
  CheckCeiling(Ceiling::kMeshTriangles, static_cast<std::uint64_t>(nt), file, "triangle count", "faces");
  CheckCeiling(Ceiling::kMeshTriangles, static_cast<std::uint64_t>(nv), file, "vertex count", "vertices");
  std::uint64_t expected = 0;
  const bool fits = ExpectedSize(nf, nv, nt, &expected);
  if (!fits || expected != file_size)
    throw FormatError(file,
                      fmt::format("expected {} bytes for nf={} nv={} nt={}, file has {}",
                                  fits ? std::to_string(expected) : std::string("more than 2^64"), nf, nv, nt,
                                  file_size),
                      !fits || file_size < expected ? kNotAnime : "oversized or not a DeformingThings4D .anime file");
  num_frames_ = nf;
  num_vertices_ = nv;

  // Frame 0 and faces are contiguous after the header.
  std::string block = ReadFileRange(path, kHeaderBytes, 12ull * nv + 12ull * nt);
  frame0_ = DecodeVertices(block.data(), nv, file, "frame 0");
  faces_.resize(nt, 3);
  const char* tri = block.data() + 12ull * nv;
  for (std::int64_t k = 0; k < 3ll * nt; ++k) {
    std::int32_t index = ReadInt32Le(tri + 4 * k);
    if (index < 0 || index >= nv)
      throw FormatError(file,
                        fmt::format("triangle {} has vertex index {} outside [0, {}) (indices are 0-based)", k / 3,
                                    index, nv),
                        "the file is corrupt or uses 1-based indices");
    faces_.data()[k] = index;
  }
}

MatX3d AnimeReader::Frame(int i) const {
  if (i < 0 || i >= num_frames_)
    throw ValueError(path_.string(), fmt::format("frame {} out of range [0, {})", i, num_frames_));
  if (i == 0) return frame0_;
  std::string block = ReadFileRange(path_, FrameOffsetBytes(num_vertices_, num_faces(), i), 12ull * num_vertices_);
  MatX3d offsets = DecodeVertices(block.data(), num_vertices_, path_.string(), fmt::format("frame {} offsets", i));
  // Offsets are relative to frame 0, not cumulative.
  return frame0_ + offsets;
}

Anime ReadAnime(const fs::path& path) {
  AnimeReader reader(path);
  Anime anime;
  anime.faces = reader.faces();
  anime.frames.reserve(reader.num_frames());
  anime.frames.push_back(reader.Frame(0));
  if (reader.num_frames() > 1) {
    // One read for all offsets rather than one per frame.
    const int nv = reader.num_vertices();
    const std::uint64_t frame_bytes = 12ull * nv;
    std::string block = ReadFileRange(path, FrameOffsetBytes(nv, reader.num_faces(), 1),
                                      frame_bytes * static_cast<std::uint64_t>(reader.num_frames() - 1));
    for (int i = 1; i < reader.num_frames(); ++i) {
      MatX3d offsets = DecodeVertices(block.data() + frame_bytes * (i - 1), nv, path.string(),
                                      fmt::format("frame {} offsets", i));
      anime.frames.push_back(anime.frames[0] + offsets);
    }
  }
  return anime;
}

void WriteAnime(const fs::path& path, const Anime& anime) {
  const std::string file = path.string();
  if (anime.frames.empty()) throw ValueError(file, "cannot write an .anime file without frames");
  const std::int64_t nv = anime.frames[0].rows();
  const std::int64_t nt = anime.faces.rows();
  const std::int64_t nf = static_cast<std::int64_t>(anime.frames.size());
  constexpr std::int64_t kMax = std::numeric_limits<std::int32_t>::max();
  if (nv <= 0) throw ValueError(file, "frame 0 has no vertices");
  if (nt <= 0) throw ValueError(file, "the animation has no triangles (.anime needs nt > 0)");
  if (nv > kMax || nt > kMax || nf > kMax) throw ValueError(file, "too many frames, vertices or triangles for int32");
  std::uint64_t total = 0;
  if (!ExpectedSize(nf, nv, nt, &total)) throw ValueError(file, "animation too large");
  for (std::int64_t i = 0; i < nf; ++i)
    if (anime.frames[i].rows() != nv)
      throw ValueError(file, fmt::format("frame {} has {} vertices, frame 0 has {} (topology must be the same)", i,
                                         anime.frames[i].rows(), nv));
  for (std::int64_t k = 0; k < 3 * nt; ++k) {
    std::int32_t index = anime.faces.data()[k];
    if (index < 0 || index >= nv)
      throw ValueError(file, fmt::format("triangle {} has vertex index {} outside [0, {})", k / 3, index, nv));
  }

  std::string bytes;
  bytes.reserve(total);
  AppendInt32Le(bytes, static_cast<std::int32_t>(nf));
  AppendInt32Le(bytes, static_cast<std::int32_t>(nv));
  AppendInt32Le(bytes, static_cast<std::int32_t>(nt));
  auto append_value = [&](double value, std::int64_t frame, std::int64_t k) {
    float f = static_cast<float>(value);
    if (!std::isfinite(f))
      throw ValueError(file, fmt::format("frame {} vertex {} has a value that is not a finite float32 ({})", frame,
                                         k / 3, value));
    AppendFloatLe(bytes, f);
  };
  const MatX3d& frame0 = anime.frames[0];
  for (std::int64_t k = 0; k < 3 * nv; ++k) append_value(frame0.data()[k], 0, k);
  for (std::int64_t k = 0; k < 3 * nt; ++k) AppendInt32Le(bytes, anime.faces.data()[k]);
  for (std::int64_t i = 1; i < nf; ++i) {
    const MatX3d& frame = anime.frames[i];
    for (std::int64_t k = 0; k < 3 * nv; ++k) {
      if (!std::isfinite(frame.data()[k]))
        throw ValueError(file, fmt::format("frame {} vertex {} has a non-finite value", i, k / 3));
      // Offsets relative to frame 0 as stored (float32), so that frame0_f32 + offset ≈ frame.
      append_value(frame.data()[k] - static_cast<double>(static_cast<float>(frame0.data()[k])), i, k);
    }
  }
  PAW4D_CHECK(bytes.size() == total, "anime byte count {} != {}", bytes.size(), total);
  WriteFileAtomic(path, bytes);
}

}  // namespace paw4d
