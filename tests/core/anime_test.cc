// Tests of the DeformingThings4D .anime reader/writer (core/anime.h): round trip, frame
// indexing against a file written byte by byte, and one clear error per kind of bad input.
#include "core/anime.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

void PutInt(std::string& out, int32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); }
void PutFloat(std::string& out, float v) { out.append(reinterpret_cast<const char*>(&v), 4); }

void WriteRaw(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A hand-made file: nf=3, nv=4, nt=2. Frame 0 vertex k = (k, 10k, 100k); offsets of frame 1 are
// all +1 in x, offsets of frame 2 all +2 in y: relative to frame 0, NOT cumulative, so frame 2
// must have x = k (not k + 1).
std::string HandMadeAnime() {
  std::string b;
  PutInt(b, 3);
  PutInt(b, 4);
  PutInt(b, 2);
  for (int k = 0; k < 4; ++k) {
    PutFloat(b, static_cast<float>(k));
    PutFloat(b, 10.0f * k);
    PutFloat(b, 100.0f * k);
  }
  for (int32_t i : {0, 1, 2, 0, 2, 3}) PutInt(b, i);
  for (int k = 0; k < 4; ++k) {  // frame 1 offsets
    PutFloat(b, 1.0f);
    PutFloat(b, 0.0f);
    PutFloat(b, 0.0f);
  }
  for (int k = 0; k < 4; ++k) {  // frame 2 offsets
    PutFloat(b, 0.0f);
    PutFloat(b, 2.0f);
    PutFloat(b, 0.0f);
  }
  return b;
}

// Byte offset of frame-0 vertex k coordinate c, of face index j, of offset (frame i, vertex k, c).
constexpr int kNv = 4, kNt = 2;
std::size_t Frame0At(int k, int c) { return 12 + 4 * (3 * k + c); }
std::size_t FaceAt(int j) { return 12 + 12 * kNv + 4 * j; }
std::size_t OffsetAt(int i, int k, int c) { return 12 + 12 * kNv + 12 * kNt + 12 * kNv * (i - 1) + 4 * (3 * k + c); }

template <typename T>
void Patch(std::string& bytes, std::size_t at, T v) {
  std::memcpy(bytes.data() + at, &v, sizeof(T));
}

// Expects `fn` to throw E whose message names the file and contains `needle`.
template <typename E, typename F>
void ExpectError(F&& fn, const fs::path& path, const std::string& needle) {
  try {
    fn();
    FAIL() << "expected an error containing '" << needle << "'";
  } catch (const E& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(e.OneLine().find('\n'), std::string::npos);
  } catch (const std::exception& e) {
    FAIL() << "wrong exception type: " << e.what();
  }
}

TEST(AnimeTest, HandMadeFileFramesAreFrame0PlusOffsetNotCumulative) {
  TempDir dir;
  fs::path path = dir / "hand.anime";
  WriteRaw(path, HandMadeAnime());
  AnimeReader reader(path);
  EXPECT_EQ(reader.num_frames(), 3);
  EXPECT_EQ(reader.num_vertices(), 4);
  EXPECT_EQ(reader.num_faces(), 2);
  EXPECT_EQ(reader.faces()(1, 0), 0);
  EXPECT_EQ(reader.faces()(1, 2), 3);
  for (int k = 0; k < 4; ++k) {
    MatX3d f0 = reader.Frame(0), f1 = reader.Frame(1), f2 = reader.Frame(2);
    EXPECT_EQ(f0.row(k), Eigen::RowVector3d(k, 10 * k, 100 * k));
    EXPECT_EQ(f1.row(k), Eigen::RowVector3d(k + 1, 10 * k, 100 * k));
    EXPECT_EQ(f2.row(k), Eigen::RowVector3d(k, 10 * k + 2, 100 * k));  // not k + 1: offsets not cumulative
  }
  Anime all = ReadAnime(path);
  ASSERT_EQ(all.frames.size(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(all.frames[i], reader.Frame(i)) << "frame " << i;
  EXPECT_EQ(all.faces, reader.faces());
}

TEST(AnimeTest, FrameOutOfRangeIsValueError) {
  TempDir dir;
  fs::path path = dir / "hand.anime";
  WriteRaw(path, HandMadeAnime());
  AnimeReader reader(path);
  EXPECT_THROW(reader.Frame(3), ValueError);
  EXPECT_THROW(reader.Frame(-1), ValueError);
}

TEST(AnimeTest, WriterProducesTheDocumentedBytes) {
  TempDir dir;
  fs::path path = dir / "written.anime";
  Anime anime = ReadAnime([&] {
    fs::path hand = dir / "hand.anime";
    WriteRaw(hand, HandMadeAnime());
    return hand;
  }());
  WriteAnime(path, anime);
  EXPECT_EQ(ReadFileBytes(path), HandMadeAnime());
  // No temporary file left behind.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) files += entry.is_regular_file();
  EXPECT_EQ(files, 2);
}

TEST(AnimeTest, RoundTripRandomAnimation) {
  TempDir dir;
  fs::path path = dir / "random.anime";
  Anime anime;
  const int nv = 57, nt = 40, nf = 6;
  anime.faces.resize(nt, 3);
  for (int j = 0; j < nt; ++j) anime.faces.row(j) << j % nv, (7 * j + 1) % nv, (13 * j + 5) % nv;
  for (int i = 0; i < nf; ++i) {
    MatX3d v(nv, 3);
    for (int k = 0; k < nv; ++k)
      v.row(k) << std::sin(0.3 * k + i), std::cos(0.7 * k) * (1 + 0.1 * i), 0.01 * k * i - 2.5;
    anime.frames.push_back(v);
  }
  WriteAnime(path, anime);
  EXPECT_EQ(fs::file_size(path), 12u + 12u * nv + 12u * nt + 12u * (nf - 1) * nv);
  Anime back = ReadAnime(path);
  EXPECT_EQ(back.faces, anime.faces);
  ASSERT_EQ(back.frames.size(), anime.frames.size());
  for (int i = 0; i < nf; ++i) EXPECT_LT((back.frames[i] - anime.frames[i]).cwiseAbs().maxCoeff(), 1e-6) << i;
  AnimeReader reader(path);
  EXPECT_EQ(reader.Frame(4), back.frames[4]);
}

TEST(AnimeTest, SingleFrameFileHasNoOffsets) {
  TempDir dir;
  fs::path path = dir / "one.anime";
  Anime anime;
  anime.faces = MatX3i(1, 3);
  anime.faces << 0, 1, 2;
  anime.frames.push_back(MatX3d::Identity(3, 3));
  WriteAnime(path, anime);
  EXPECT_EQ(fs::file_size(path), 12u + 36u + 12u);
  AnimeReader reader(path);
  EXPECT_EQ(reader.num_frames(), 1);
  EXPECT_EQ(reader.Frame(0), anime.frames[0]);
}

TEST(AnimeTest, TruncatedFile) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  std::string b = HandMadeAnime();
  WriteRaw(path, b.substr(0, b.size() - 4));
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "expected 180 bytes for nf=3 nv=4 nt=2, file has 176");
  WriteRaw(path, b.substr(0, 7));
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "fewer than the 12-byte header");
}

TEST(AnimeTest, OversizedFile) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  WriteRaw(path, HandMadeAnime() + std::string(12, '\0'));
  ExpectError<FormatError>([&] { ReadAnime(path); }, path, "file has 192");
}

TEST(AnimeTest, ZeroAndNegativeCounts) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  std::string b = HandMadeAnime();
  Patch<int32_t>(b, 0, 0);
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "nf=0");
  b = HandMadeAnime();
  Patch<int32_t>(b, 4, -4);
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "nv=-4");
  b = HandMadeAnime();
  Patch<int32_t>(b, 8, 0);
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "nt=0");
}

TEST(AnimeTest, HugeCountsAreRefusedWithoutAllocating) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  std::string b = HandMadeAnime();
  // 2^31-1 frames × 2^31-1 vertices overflows 64-bit byte counts; must not allocate.
  Patch<int32_t>(b, 0, std::numeric_limits<int32_t>::max());
  Patch<int32_t>(b, 4, std::numeric_limits<int32_t>::max());
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "more than 2^64");
  // Large but representable: still a size mismatch, not an allocation.
  b = HandMadeAnime();
  Patch<int32_t>(b, 4, 100000000);
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "nv=100000000");
}

TEST(AnimeTest, IndexOutOfRange) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  std::string b = HandMadeAnime();
  Patch<int32_t>(b, FaceAt(4), 4);  // nv = 4: valid indices are 0..3
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "triangle 1 has vertex index 4 outside [0, 4)");
  b = HandMadeAnime();
  Patch<int32_t>(b, FaceAt(0), -1);
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "vertex index -1");
}

TEST(AnimeTest, NonFiniteValues) {
  TempDir dir;
  fs::path path = dir / "bad.anime";
  std::string b = HandMadeAnime();
  Patch<float>(b, Frame0At(2, 1), std::numeric_limits<float>::quiet_NaN());
  WriteRaw(path, b);
  ExpectError<FormatError>([&] { AnimeReader r(path); }, path, "frame 0: vertex 2 coordinate y is nan");
  // A NaN in frame 2's offsets: the reader opens (header, frame 0, faces are fine) and the frame
  // itself fails; frame 1 still reads.
  b = HandMadeAnime();
  Patch<float>(b, OffsetAt(2, 3, 2), std::numeric_limits<float>::infinity());
  WriteRaw(path, b);
  AnimeReader reader(path);
  EXPECT_NO_THROW(reader.Frame(1));
  ExpectError<FormatError>([&] { reader.Frame(2); }, path, "frame 2 offsets: vertex 3 coordinate z is inf");
  ExpectError<FormatError>([&] { ReadAnime(path); }, path, "frame 2 offsets");
}

TEST(AnimeTest, MissingFileIsIoError) {
  TempDir dir;
  EXPECT_THROW(AnimeReader r(dir / "none.anime"), IoError);
}

TEST(AnimeTest, WriterRefusesBadInput) {
  TempDir dir;
  fs::path path = dir / "out.anime";
  Anime anime;
  EXPECT_THROW(WriteAnime(path, anime), ValueError);  // no frames
  anime.frames.push_back(MatX3d::Zero(3, 3));
  EXPECT_THROW(WriteAnime(path, anime), ValueError);  // no faces
  anime.faces = MatX3i(1, 3);
  anime.faces << 0, 1, 3;
  EXPECT_THROW(WriteAnime(path, anime), ValueError);  // index out of range
  anime.faces << 0, 1, 2;
  anime.frames.push_back(MatX3d::Zero(4, 3));
  EXPECT_THROW(WriteAnime(path, anime), ValueError);  // vertex count differs
  anime.frames[1] = MatX3d::Zero(3, 3);
  anime.frames[1](2, 1) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(WriteAnime(path, anime), ValueError);  // NaN
  anime.frames[1](2, 1) = 1e300;                      // not a finite float32
  EXPECT_THROW(WriteAnime(path, anime), ValueError);
  EXPECT_FALSE(fs::exists(path));
  anime.frames[1](2, 1) = 1.0;
  WriteAnime(path, anime);
  EXPECT_TRUE(fs::exists(path));
}

}  // namespace
}  // namespace paw4d
