// Robustness of every core reader against corrupted files: random byte flips, truncations and
// overwritten 32-bit words of valid .anime, .npy, .npz, PNG and EXR files. Each read must either
// succeed or throw a paw4d::Error (one-line message naming the file): never crash, hang, throw
// something else or allocate absurd amounts of memory. Deterministic (fixed seeds).
#include <cstring>
#include <functional>
#include <random>

#include <gtest/gtest.h>

#include "core/anime.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/npy.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

// Variants of `good`: truncations at every length near the start and at random lengths, random
// single-byte flips, and random 32-bit words overwritten with extreme or random values.
std::vector<std::string> Corruptions(const std::string& good, unsigned seed, int count) {
  std::mt19937 rng(seed);
  std::vector<std::string> out;
  for (std::size_t n = 0; n < std::min<std::size_t>(good.size(), 80); ++n) out.push_back(good.substr(0, n));
  const uint32_t extremes[] = {0, 1, 0x7fffffffu, 0x80000000u, 0xffffffffu, 0x7fc00000u /* NaN */, 0x10000u};
  for (int i = 0; i < count; ++i) {
    std::string bad = good;
    switch (i % 3) {
      case 0: bad.resize(std::uniform_int_distribution<std::size_t>(0, good.size() - 1)(rng)); break;
      case 1: {
        int flips = 1 + static_cast<int>(rng() % 4);
        for (int f = 0; f < flips; ++f) bad[rng() % bad.size()] ^= static_cast<char>(1u << (rng() % 8));
        break;
      }
      default: {
        std::size_t at = (rng() % (bad.size() / 4)) * 4;
        uint32_t v = (rng() % 2) ? extremes[rng() % std::size(extremes)] : static_cast<uint32_t>(rng());
        std::memcpy(bad.data() + at, &v, std::min<std::size_t>(4, bad.size() - at));
        break;
      }
    }
    out.push_back(std::move(bad));
  }
  return out;
}

// Writes each corruption to `path` and calls `read`; counts outcomes.
void ExpectOnlyToolkitErrors(const fs::path& path, const std::string& good, unsigned seed, int count,
                             const std::function<void()>& read) {
  int ok = 0, errors = 0;
  for (const std::string& bad : Corruptions(good, seed, count)) {
    WriteFileAtomic(path, bad);
    try {
      read();
      ++ok;
    } catch (const Error& e) {
      ++errors;
      EXPECT_NE(e.OneLine().find(path.filename().string()), std::string::npos) << e.OneLine();
      EXPECT_EQ(e.OneLine().find('\n'), std::string::npos);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "non-toolkit exception for a corrupted " << path.extension() << " of " << bad.size()
                    << " bytes: " << e.what();
    }
  }
  EXPECT_GT(errors, 0);
  ::testing::Test::RecordProperty("accepted", ok);
}

std::string ValidAnime(const fs::path& dir) {
  Anime anime;
  anime.faces.resize(6, 3);
  for (int j = 0; j < 6; ++j) anime.faces.row(j) << j, (j + 1) % 8, (j + 3) % 8;
  for (int i = 0; i < 3; ++i) anime.frames.push_back(MatX3d::Constant(8, 3, 0.5 * i));
  WriteAnime(dir / "valid.anime", anime);
  return ReadFileBytes(dir / "valid.anime");
}

TEST(CorruptInputTest, Anime) {
  TempDir dir;
  std::string good = ValidAnime(dir.path());
  fs::path path = dir / "bad.anime";
  ExpectOnlyToolkitErrors(path, good, 1, 600, [&] {
    AnimeReader reader(path);
    for (int i = 0; i < reader.num_frames(); ++i) reader.Frame(i);
    ReadAnime(path);
  });
}

TEST(CorruptInputTest, Npy) {
  TempDir dir;
  WriteNpy(dir / "valid.npy", NpyArray::FromDoubles(std::vector<double>(30, 1.25), {5, 6}, DType::kFloat32));
  std::string good = ReadFileBytes(dir / "valid.npy");
  fs::path path = dir / "bad.npy";
  ExpectOnlyToolkitErrors(path, good, 2, 600, [&] { ReadNpy(path).ToDoubles(); });
}

TEST(CorruptInputTest, Npz) {
  TempDir dir;
  NpzArchive archive;
  archive["a"] = NpyArray::FromDoubles(std::vector<double>(64, 2.0), {8, 8});
  archive["b"] = NpyArray::FromInt64({1, 2, 3}, {3}, DType::kInt32);
  for (bool compress : {true, false}) {
    WriteNpz(dir / "valid.npz", archive, compress);
    std::string good = ReadFileBytes(dir / "valid.npz");
    fs::path path = dir / "bad.npz";
    ExpectOnlyToolkitErrors(path, good, compress ? 3 : 4, 400, [&] { ReadNpz(path); });
  }
}

TEST(CorruptInputTest, Png) {
  TempDir dir;
  cv::Mat image(12, 10, CV_8UC3);
  cv::randu(image, 0, 255);
  WritePng(dir / "valid.png", image);
  std::string good = ReadFileBytes(dir / "valid.png");
  fs::path path = dir / "bad.png";
  ExpectOnlyToolkitErrors(path, good, 5, 200, [&] { ReadImage(path); });
  ExpectOnlyToolkitErrors(path, good, 6, 100, [&] { ReadMask(path); });
}

TEST(CorruptInputTest, Exr) {
  TempDir dir;
  cv::Mat depth(9, 11, CV_32FC1);
  cv::randu(depth, 0.5, 4.0);
  WriteExr(dir / "valid.exr", {{"Depth.V", depth}, {"IndexOB.V", depth * 0}});
  std::string good = ReadFileBytes(dir / "valid.exr");
  fs::path path = dir / "bad.exr";
  ExpectOnlyToolkitErrors(path, good, 7, 200, [&] {
    ExrChannelNames(path);
    ReadExrChannel(path, "Depth.V");
  });
}

}  // namespace
}  // namespace paw4d
