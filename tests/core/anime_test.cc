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
#include "core/npy.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::RunCommand;
using testing::SystemPythonWith;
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
  // 2^31-1 frames × 2^31-1 vertices: refused by the frame ceiling (core/limits.h) before any
  // byte count is formed or anything is allocated.
  Patch<int32_t>(b, 0, std::numeric_limits<int32_t>::max());
  Patch<int32_t>(b, 4, std::numeric_limits<int32_t>::max());
  WriteRaw(path, b);
  ExpectError<ValueError>([&] { AnimeReader r(path); }, path, "frame count = 2147483647 frames exceeds the ceiling");
  // 10^8 vertices: above the mesh ceiling, refused before allocation.
  b = HandMadeAnime();
  Patch<int32_t>(b, 4, 100000000);
  WriteRaw(path, b);
  ExpectError<ValueError>([&] { AnimeReader r(path); }, path, "vertex count = 100000000 vertices exceeds the ceiling");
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

// Independent implementation: DeformingThings4D's own reader (anime_read of
// code/anime_renderer.py, numpy.fromfile) on a file we wrote, and our reader on a file numpy
// wrote with that layout. Skipped without /usr/bin/python3 + numpy.
TEST(AnimeTest, AgreesWithTheReferenceNumpyReader) {
  std::string python = SystemPythonWith("numpy");
  if (python.empty()) GTEST_SKIP() << "system python3 with numpy not available";
  TempDir dir;
  Anime ours;
  const int nv = 23, nt = 11, nf = 4;
  ours.faces.resize(nt, 3);
  for (int j = 0; j < nt; ++j) ours.faces.row(j) << j, (j + 5) % nv, (2 * j + 1) % nv;
  for (int i = 0; i < nf; ++i) {
    MatX3d v(nv, 3);
    for (int k = 0; k < nv; ++k) v.row(k) << 0.1 * k + i, std::sin(k + 0.5 * i), -0.25 * k * i;
    ours.frames.push_back(v);
  }
  WriteAnime(dir / "ours.anime", ours);
  const std::string script = R"PY(
import sys
import numpy as np
d = sys.argv[1]
def anime_read(filename):  # as in DeformingThings4D code/anime_renderer.py
    f = open(filename, 'rb')
    nf = np.fromfile(f, dtype=np.int32, count=1)[0]
    nv = np.fromfile(f, dtype=np.int32, count=1)[0]
    nt = np.fromfile(f, dtype=np.int32, count=1)[0]
    vert_data = np.fromfile(f, dtype=np.float32, count=nv * 3)
    face_data = np.fromfile(f, dtype=np.int32, count=nt * 3)
    offset_data = np.fromfile(f, dtype=np.float32, count=-1)
    vert_data = vert_data.reshape((-1, 3))
    face_data = face_data.reshape((-1, 3))
    offset_data = offset_data.reshape((nf - 1, nv, 3))
    return nf, nv, nt, vert_data, face_data, offset_data
nf, nv, nt, v, f, off = anime_read(f'{d}/ours.anime')
frames = np.concatenate([v[None], v[None] + off], 0)
np.save(f'{d}/frames.npy', frames)
np.save(f'{d}/faces.npy', f)
rng = np.random.default_rng(3)
nf, nv, nt = 5, 17, 9
v0 = rng.normal(size=(nv, 3)).astype(np.float32)
off = rng.normal(size=(nf - 1, nv, 3)).astype(np.float32)
faces = rng.integers(0, nv, size=(nt, 3)).astype(np.int32)
with open(f'{d}/theirs.anime', 'wb') as out:
    np.array([nf, nv, nt], np.int32).tofile(out)
    v0.tofile(out); faces.tofile(out); off.tofile(out)
np.save(f'{d}/theirs_frames.npy', np.concatenate([v0[None], v0[None] + off], 0))
np.save(f'{d}/theirs_faces.npy', faces)
)PY";
  std::ofstream(dir / "ref.py") << script;
  ASSERT_EQ(RunCommand(python + " " + (dir / "ref.py").string() + " " + dir.path().string()), 0);

  // Their reader on our file: same faces, frames equal to float32 precision of the input.
  std::vector<double> frames = ReadNpy(dir / "frames.npy").ToDoubles();
  ASSERT_EQ(frames.size(), static_cast<std::size_t>(nf * nv * 3));
  AnimeReader reader(dir / "ours.anime");
  for (int i = 0; i < nf; ++i) {
    MatX3d frame = reader.Frame(i);
    for (int k = 0; k < 3 * nv; ++k) {
      EXPECT_FLOAT_EQ(static_cast<float>(frames[(i * nv * 3) + k]), static_cast<float>(frame.data()[k]));
      EXPECT_NEAR(frame.data()[k], ours.frames[i].data()[k], 1e-6);
    }
  }
  EXPECT_EQ(ReadNpy(dir / "faces.npy").ToInt64(),
            std::vector<int64_t>(ours.faces.data(), ours.faces.data() + ours.faces.size()));

  // Our reader on their file.
  AnimeReader theirs(dir / "theirs.anime");
  ASSERT_EQ(theirs.num_frames(), 5);
  ASSERT_EQ(theirs.num_vertices(), 17);
  std::vector<double> expected = ReadNpy(dir / "theirs_frames.npy").ToDoubles();
  for (int i = 0; i < 5; ++i) {
    MatX3d frame = theirs.Frame(i);
    for (int k = 0; k < 3 * 17; ++k)
      EXPECT_FLOAT_EQ(static_cast<float>(frame.data()[k]), static_cast<float>(expected[i * 17 * 3 + k])) << i;
  }
  std::vector<int64_t> faces = ReadNpy(dir / "theirs_faces.npy").ToInt64();
  EXPECT_EQ(std::vector<int64_t>(theirs.faces().data(), theirs.faces().data() + theirs.faces().size()), faces);
}

}  // namespace
}  // namespace paw4d
