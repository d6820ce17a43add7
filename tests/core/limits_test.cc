// Tests of the resource ceilings (core/limits.h): each reader refuses a declared size above its
// ceiling with a ValueError naming the file and the environment variable, before allocating,
// and the variable raises (or lowers) the ceiling.
#include "core/limits.h"

#include <cstdlib>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>

#include "core/anime.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/json_io.h"
#include "core/mesh.h"
#include "core/npy.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::ExpectError;
using testing::TempDir;

// Sets an environment variable for the scope of one test.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const std::string& value) : name_(name) { ::setenv(name, value.c_str(), 1); }
  ~ScopedEnv() { ::unsetenv(name_); }

 private:
  const char* name_;
};

void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary) << bytes;
}

TEST(Ceilings, DefaultsAndVariables) {
  EXPECT_EQ(CeilingValue(Ceiling::kMeshTriangles), 50'000'000u);
  EXPECT_EQ(CeilingValue(Ceiling::kImagePixels), 268'435'456u);
  EXPECT_EQ(CeilingValue(Ceiling::kFrames), 100'000u);
  EXPECT_EQ(CeilingValue(Ceiling::kNpyBytes), std::uint64_t{8} << 30);
  {
    ScopedEnv env("PAW4D_MAX_FRAMES", "7");
    EXPECT_EQ(CeilingValue(Ceiling::kFrames), 7u);
    EXPECT_NO_THROW(CheckCeiling(Ceiling::kFrames, 7, "f", "frame count", "frames"));
    ExpectError<ValueError>([] { CheckCeiling(Ceiling::kFrames, 8, "f", "frame count", "frames"); },
                            "f: frame count = 8 frames exceeds the ceiling of 7 frames (set PAW4D_MAX_FRAMES");
  }
  for (const char* bad : {"0", "-3", "12x", "1e6"}) {
    ScopedEnv env("PAW4D_MAX_FRAMES", bad);
    ExpectError<UsageError>([] { CeilingValue(Ceiling::kFrames); }, "PAW4D_MAX_FRAMES=");
  }
}

TEST(Ceilings, NpyDataAboveTheCeilingIsRefusedAndTheVariableRaisesIt) {
  TempDir tmp;
  const fs::path path = tmp / "a.npy";
  WriteNpy(path, NpyArray::FromDoubles(std::vector<double>(100, 1.0), {10, 10}));  // 800 data bytes
  {
    ScopedEnv env("PAW4D_MAX_NPY_BYTES", "799");
    ExpectError<ValueError>([&] { ReadNpy(path); }, "array data of shape (10, 10) = 800 bytes exceeds the ceiling");
    ExpectError<ValueError>([&] { ParseNpy(ReadFileBytes(path), "ctx"); }, "PAW4D_MAX_NPY_BYTES");
  }
  {
    ScopedEnv env("PAW4D_MAX_NPY_BYTES", "800");
    EXPECT_EQ(ReadNpy(path).size(), 100);
  }
  // An .npz member is checked on its declared size before it is inflated.
  const fs::path npz = tmp / "a.npz";
  WriteNpz(npz, {{"x", NpyArray::FromDoubles(std::vector<double>(100, 0.0), {100})}});
  ScopedEnv env("PAW4D_MAX_NPY_BYTES", "500");
  ExpectError<ValueError>([&] { ReadNpz(npz); }, "a.npz:x.npy: declared member size");
}

TEST(Ceilings, MeshCountsAreCheckedOnTheHeaderBeforeAllocating) {
  TempDir tmp;
  ScopedEnv env("PAW4D_MAX_MESH_TRIANGLES", "1000");
  // Declares 10^6 vertices in a tiny file: the ceiling speaks before the truncation check
  // would, and nothing of that size is allocated.
  const fs::path off = tmp / "big.off";
  WriteBytes(off, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  EXPECT_EQ(ReadMesh(off).num_faces(), 1);
  WriteBytes(off, "OFF\n1001 1 0\n0 0 0\n");
  ExpectError<FormatError>([&] { ReadMesh(off); }, "counts exceed the file size");  // checked first
  std::string many = "OFF\n1001 1 0\n";
  for (int i = 0; i < 1001; ++i) many += "0 0 0\n";
  WriteBytes(off, many + "3 0 1 2\n");
  ExpectError<ValueError>([&] { ReadMesh(off); }, "vertex count = 1001 vertices exceeds the ceiling of 1000");
  const fs::path ply = tmp / "big.ply";
  std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                       "property float z\nelement face 1001\nproperty list uchar int vertex_indices\nend_header\n";
  WriteBytes(ply, header + std::string(3 * 12 + 1001 * 13, '\0'));
  ExpectError<ValueError>([&] { ReadMesh(ply); }, "face count = 1001 faces exceeds the ceiling of 1000 faces");
  // An OBJ polygon fan: 1003 corners make 1001 triangles.
  const fs::path obj = tmp / "fan.obj";
  std::string text, face = "f";
  for (int i = 0; i < 1003; ++i) text += fmt::format("v {} {} 0\n", std::cos(i * 0.006), std::sin(i * 0.006));
  for (int i = 1; i <= 1003; ++i) face += " " + std::to_string(i);
  WriteBytes(obj, text + face + "\n");
  ExpectError<ValueError>([&] { ReadMesh(obj); }, "face count = 1001 faces exceeds");
}

TEST(Ceilings, AnimeFramesAndCountsAreCheckedOnTheHeader) {
  TempDir tmp;
  Anime anime;
  anime.faces = MatX3i(1, 3);
  anime.faces << 0, 1, 2;
  MatX3d frame(3, 3);
  frame << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  anime.frames.assign(5, frame);
  const fs::path path = tmp / "a.anime";
  WriteAnime(path, anime);
  ScopedEnv env("PAW4D_MAX_FRAMES", "4");
  ExpectError<ValueError>([&] { AnimeReader reader(path); }, "frame count = 5 frames exceeds the ceiling of 4");
}

TEST(Ceilings, PngSizeIsReadFromTheHeaderBeforeDecoding) {
  TempDir tmp;
  const fs::path small = tmp / "small.png";
  WritePng(small, cv::Mat(4, 6, CV_8UC1, cv::Scalar(255)));
  {
    ScopedEnv env("PAW4D_MAX_IMAGE_PIXELS", "23");
    ExpectError<ValueError>([&] { ReadImage(small); }, "PNG image of 6x4 = 24 pixels exceeds the ceiling of 23");
    ExpectError<ValueError>([&] { ReadMask(small); }, "PAW4D_MAX_IMAGE_PIXELS");
  }
  EXPECT_EQ(ReadMask(small).total(), 24u);
  // A header claiming 100000 x 100000 (1e10 pixels) with no data: refused by the default
  // ceiling, without OpenCV attempting a 10 GB allocation.
  std::string png = ReadFileBytes(small);
  for (int i = 0; i < 2; ++i) {
    const uint32_t v = 100000;
    for (int b = 0; b < 4; ++b) png[16 + 4 * i + b] = static_cast<char>((v >> (8 * (3 - b))) & 0xff);
  }
  const fs::path huge = tmp / "huge.png";
  WriteBytes(huge, png);
  ExpectError<ValueError>([&] { ReadImage(huge); }, "PNG image of 100000x100000 = 10000000000 pixels exceeds");
}

TEST(Ceilings, ExrWindowsAreCheckedBeforeAllocating) {
  TempDir tmp;
  const fs::path path = tmp / "d.exr";
  WriteExrDepth(path, cv::Mat(4, 6, CV_32FC1, cv::Scalar(2.0f)));
  {
    ScopedEnv env("PAW4D_MAX_IMAGE_PIXELS", "23");
    ExpectError<ValueError>([&] { ReadExr(path); }, "EXR data window 6x4 = 24 pixels exceeds the ceiling of 23");
  }
  EXPECT_EQ(ReadExr(path).total(), 24u);
}

TEST(Ceilings, CamerasFramesAndImageSize) {
  TempDir tmp;
  CameraSequence cams;
  Intrinsics k{50, 50, 31.5, 23.5, 64, 48};
  for (int i = 0; i < 3; ++i) cams.frames.push_back(LookAt(Vec3d(3, 0, 1), Vec3d(0, 0, 0.5), k));
  const fs::path path = tmp / "cameras.json";
  WriteCameras(path, cams);
  {
    ScopedEnv env("PAW4D_MAX_FRAMES", "2");
    ExpectError<ValueError>([&] { ReadCameras(path); }, "camera count = 3 frames exceeds the ceiling of 2");
  }
  ScopedEnv env("PAW4D_MAX_IMAGE_PIXELS", "3071");
  ExpectError<ValueError>([&] { ReadCameras(path); }, "image size 64x48 = 3072 pixels exceeds the ceiling of 3071");
}

TEST(JsonGetIntegers, OutOfRangeOrFractionalNumbersAreErrorsNotWrappedValues) {
  const Json j = Json::parse(R"({"a": 1e300, "b": 2.5, "c": 4294967301, "d": -1, "e": 7, "f": 7.0,
                                 "g": 9223372036854775807, "h": 18446744073709551615})");
  ExpectError<FormatError>([&] { JsonGet<int>(j, "a", "x.json"); }, "x.json: key 'a'");
  ExpectError<FormatError>([&] { JsonGet<int>(j, "b", "x.json"); }, "must be an integer in [-2147483648, 2147483647], found 2.5");
  ExpectError<FormatError>([&] { JsonGet<int>(j, "c", "x.json"); }, "found 4294967301");
  ExpectError<FormatError>([&] { JsonGet<unsigned>(j, "d", "x.json"); }, "found -1");
  ExpectError<FormatError>([&] { JsonGet<int64_t>(j, "h", "x.json"); }, "found 18446744073709551615");
  EXPECT_EQ(JsonGet<int>(j, "e", "x.json"), 7);
  EXPECT_EQ(JsonGet<int>(j, "f", "x.json"), 7);
  EXPECT_EQ(JsonGet<int64_t>(j, "g", "x.json"), 9223372036854775807);
  EXPECT_EQ(JsonGet<uint64_t>(j, "h", "x.json"), 18446744073709551615u);
  EXPECT_EQ(JsonGet<double>(j, "a", "x.json"), 1e300);
}

}  // namespace
}  // namespace paw4d
