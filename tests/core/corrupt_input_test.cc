// Robustness of every core reader against corrupted files: random byte flips, truncations and
// overwritten 32-bit words of valid .anime, .npy, .npz, PNG and EXR files. Each read must either
// succeed or throw a paw4d::Error (one-line message naming the file): never crash, hang, throw
// something else or allocate absurd amounts of memory. Deterministic (fixed seeds).
#include <cstring>
#include <fstream>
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

// Writes each corruption to a fresh file in `dir` (new files, not rewritten ones: no forced
// flushes, so the test stays fast on a busy disk) and calls `read(path)`; counts outcomes.
void ExpectOnlyToolkitErrors(const fs::path& dir, const std::string& extension, const std::string& good,
                             unsigned seed, int count, const std::function<void(const fs::path&)>& read) {
  int ok = 0, errors = 0, n = 0;
  for (const std::string& bad : Corruptions(good, seed, count)) {
    const fs::path path = dir / ("bad" + std::to_string(n++) + extension);
    {
      std::ofstream out(path, std::ios::binary);
      out.write(bad.data(), static_cast<std::streamsize>(bad.size()));
    }
    try {
      read(path);
      ++ok;
    } catch (const Error& e) {
      ++errors;
      EXPECT_NE(e.OneLine().find(path.filename().string()), std::string::npos) << e.OneLine();
      EXPECT_EQ(e.OneLine().find('\n'), std::string::npos);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "non-toolkit exception for a corrupted " << extension << " of " << bad.size()
                    << " bytes: " << e.what();
    }
    std::error_code ec;
    fs::remove(path, ec);
  }
  EXPECT_GT(errors, 0);
  ::testing::Test::RecordProperty("accepted" + extension, ok);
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
  ExpectOnlyToolkitErrors(dir.path(), ".anime", good, 1, 800, [](const fs::path& path) {
    AnimeReader reader(path);
    for (int i = 0; i < reader.num_frames(); ++i) reader.Frame(i);
    ReadAnime(path);
  });
}

TEST(CorruptInputTest, Npy) {
  TempDir dir;
  WriteNpy(dir / "valid.npy", NpyArray::FromDoubles(std::vector<double>(30, 1.25), {5, 6}, DType::kFloat32));
  std::string good = ReadFileBytes(dir / "valid.npy");
  ExpectOnlyToolkitErrors(dir.path(), ".npy", good, 2, 800, [](const fs::path& path) { ReadNpy(path).ToDoubles(); });
}

TEST(CorruptInputTest, Npz) {
  TempDir dir;
  NpzArchive archive;
  archive["a"] = NpyArray::FromDoubles(std::vector<double>(64, 2.0), {8, 8});
  archive["b"] = NpyArray::FromInt64({1, 2, 3}, {3}, DType::kInt32);
  for (bool compress : {true, false}) {
    WriteNpz(dir / "valid.npz", archive, compress);
    std::string good = ReadFileBytes(dir / "valid.npz");
    ExpectOnlyToolkitErrors(dir.path(), ".npz", good, compress ? 3 : 4, 500, [](const fs::path& path) { ReadNpz(path); });
  }
}

TEST(CorruptInputTest, Png) {
  TempDir dir;
  cv::Mat image(12, 10, CV_8UC3);
  cv::randu(image, 0, 255);
  WritePng(dir / "valid.png", image);
  std::string good = ReadFileBytes(dir / "valid.png");
  // libpng reports each broken file on stderr itself ("libpng error: IDAT: CRC error"): keep
  // those lines out of the test log.
  ::testing::internal::CaptureStderr();
  ExpectOnlyToolkitErrors(dir.path(), ".png", good, 5, 300, [](const fs::path& path) { ReadImage(path); });
  ExpectOnlyToolkitErrors(dir.path(), ".png", good, 6, 150, [](const fs::path& path) { ReadMask(path); });
  const std::string libpng_messages = ::testing::internal::GetCapturedStderr();
  EXPECT_NE(libpng_messages.find("libpng"), std::string::npos);
}

TEST(CorruptInputTest, Exr) {
  TempDir dir;
  cv::Mat depth(9, 11, CV_32FC1);
  cv::randu(depth, 0.5, 4.0);
  WriteExr(dir / "valid.exr", {{"Depth.V", depth}, {"IndexOB.V", depth * 0}});
  std::string good = ReadFileBytes(dir / "valid.exr");
  // OpenEXR allocates (without touching) buffers of the sizes a corrupt header declares, up to
  // ~2 GB, before it finds the file too short: instant normally, seconds each under ASan.
#if defined(__SANITIZE_ADDRESS__)
  const int count = 60;
#else
  const int count = 400;
#endif
  ExpectOnlyToolkitErrors(dir.path(), ".exr", good, 7, count, [](const fs::path& path) {
    ExrChannelNames(path);
    ReadExrChannel(path, "Depth.V");
  });
}

}  // namespace
}  // namespace paw4d
