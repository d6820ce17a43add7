// Tests of PNG and EXR I/O (core/image.h). EXR files that core's writer never produces (half
// and uint channels, Blender-style layer names, offset data windows) are written here with
// OpenEXR directly.
#include "core/image.h"

#include <ImfChannelList.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfOutputFile.h>
#include <half.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/fs.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

bool SameMat(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  cv::Mat diff = a != b;  // per element; multi-channel gives multi-channel masks
  return cv::countNonZero(diff.reshape(1)) == 0;
}

// A deterministic test pattern of the given type.
cv::Mat Pattern(int rows, int cols, int type) {
  cv::Mat m(rows, cols, type);
  const int channels = m.channels();
  const int depth = m.depth();
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      for (int c = 0; c < channels; ++c) {
        int v = (y * 31 + x * 17 + c * 101) * 37;
        if (depth == CV_8U) m.ptr<uchar>(y)[x * channels + c] = static_cast<uchar>(v % 256);
        if (depth == CV_16U) m.ptr<uint16_t>(y)[x * channels + c] = static_cast<uint16_t>(v * 13 % 65536);
        if (depth == CV_32F) m.ptr<float>(y)[x * channels + c] = 0.001f * static_cast<float>(v % 10007) - 3.0f;
      }
  return m;
}

using paw4d::testing::ExpectError;

int RegularFiles(const fs::path& dir) {
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) n += entry.is_regular_file();
  return n;
}

TEST(PngTest, RoundTrip8And16Bit) {
  TempDir dir;
  for (int type : {CV_8UC1, CV_8UC3, CV_8UC4, CV_16UC1, CV_16UC3, CV_16UC4}) {
    cv::Mat image = Pattern(23, 37, type);
    fs::path path = dir / ("img" + std::to_string(type) + ".png");
    WritePng(path, image);
    cv::Mat back = ReadImage(path);
    EXPECT_TRUE(SameMat(image, back)) << "type " << type;
  }
  EXPECT_EQ(RegularFiles(dir.path()), 6);  // no temporary files left
  // A view into a larger image (not continuous) writes the view only.
  cv::Mat big = Pattern(40, 40, CV_8UC3);
  cv::Mat roi = big(cv::Rect(5, 7, 10, 12));
  WritePng(dir / "roi.png", roi);
  EXPECT_TRUE(SameMat(roi.clone(), ReadImage(dir / "roi.png")));
}

TEST(PngTest, WriterRefusesOtherTypes) {
  TempDir dir;
  ExpectError<ValueError>([&] { WritePng(dir / "f.png", cv::Mat(4, 4, CV_32FC1, cv::Scalar(1))); }, "CV_32FC1");
  ExpectError<ValueError>([&] { WritePng(dir / "e.png", cv::Mat()); }, "empty image");
  ExpectError<ValueError>([&] { WritePng(dir / "c2.png", cv::Mat(4, 4, CV_8UC2, cv::Scalar(1))); }, "2");
  EXPECT_EQ(RegularFiles(dir.path()), 0);
}

TEST(PngTest, MaskThresholdsAt128) {
  TempDir dir;
  cv::Mat gray(1, 6, CV_8UC1);
  const uchar values[] = {0, 1, 127, 128, 200, 255};
  for (int i = 0; i < 6; ++i) gray.at<uchar>(0, i) = values[i];
  WritePng(dir / "m.png", gray);
  cv::Mat mask = ReadMask(dir / "m.png");
  ASSERT_EQ(mask.type(), CV_8UC1);
  const uchar expected[] = {0, 0, 0, 255, 255, 255};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(mask.at<uchar>(0, i), expected[i]) << "value " << int(values[i]);
  // A grey mask stored as RGB is accepted; a colour image is not; nor a 16-bit one.
  cv::Mat rgb;
  cv::Mat planes[] = {gray, gray, gray};
  cv::merge(planes, 3, rgb);
  WritePng(dir / "rgb.png", rgb);
  EXPECT_TRUE(SameMat(ReadMask(dir / "rgb.png"), mask));
  WritePng(dir / "colour.png", Pattern(4, 4, CV_8UC3));
  ExpectError<FormatError>([&] { ReadMask(dir / "colour.png"); }, "colour channels");
  WritePng(dir / "m16.png", Pattern(4, 4, CV_16UC1));
  ExpectError<FormatError>([&] { ReadMask(dir / "m16.png"); }, "must be 8-bit");
}

TEST(PngTest, BadFiles) {
  TempDir dir;
  EXPECT_THROW(ReadImage(dir / "missing.png"), IoError);
  std::ofstream(dir / "junk.png") << "not a png";
  ExpectError<FormatError>([&] { ReadImage(dir / "junk.png"); }, "junk.png: cannot decode image");
  WritePng(dir / "good.png", Pattern(64, 64, CV_8UC3));
  std::string bytes = ReadFileBytes(dir / "good.png");
  WriteFileAtomic(dir / "short.png", bytes.substr(0, 40));
  EXPECT_THROW(ReadImage(dir / "short.png"), FormatError);
}

TEST(ExrTest, SingleChannelDepthRoundTrip) {
  TempDir dir;
  cv::Mat depth = Pattern(31, 45, CV_32FC1);
  depth.at<float>(0, 0) = 0.0f;  // background
  depth.at<float>(1, 1) = std::numeric_limits<float>::infinity();
  WriteExrDepth(dir / "d.exr", depth);
  EXPECT_EQ(ExrChannelNames(dir / "d.exr"), std::vector<std::string>{"Y"});
  cv::Mat back = ReadExr(dir / "d.exr");
  EXPECT_TRUE(SameMat(depth, back));  // float32 stored losslessly (ZIP)
  EXPECT_TRUE(SameMat(depth, ReadExrChannel(dir / "d.exr", "Y")));
  EXPECT_EQ(RegularFiles(dir.path()), 1);
  // Files written before dataset format 1.1 name the channel "Z": still read, alone or beside
  // other channels.
  WriteExr(dir / "legacy.exr", {{"Z", depth}});
  EXPECT_TRUE(SameMat(depth, ReadExr(dir / "legacy.exr")));
  WriteExr(dir / "legacy_rgb.exr", {{"B", depth * 2}, {"Z", depth}});
  EXPECT_TRUE(SameMat(depth, ReadExr(dir / "legacy_rgb.exr")));
  WriteExr(dir / "both.exr", {{"Y", depth}, {"Z", depth * 3}});
  EXPECT_TRUE(SameMat(depth, ReadExr(dir / "both.exr")));
  // Double input is converted to float32.
  cv::Mat d64;
  depth.convertTo(d64, CV_64F);
  WriteExrDepth(dir / "d64.exr", d64);
  EXPECT_TRUE(SameMat(depth, ReadExr(dir / "d64.exr")));
}

TEST(ExrTest, MultiChannelBlenderNames) {
  TempDir dir;
  // The names Blender's multilayer EXR uses for a File Output node: "<layer>.<channel>".
  std::map<std::string, cv::Mat> channels;
  channels["Depth.V"] = Pattern(16, 20, CV_32FC1);
  channels["IndexOB.V"] = cv::Mat(16, 20, CV_32FC1, cv::Scalar(3));
  channels["Image.R"] = Pattern(16, 20, CV_32FC1) * 0.5;
  channels["Image.G"] = Pattern(16, 20, CV_32FC1) * 0.25;
  channels["Image.B"] = Pattern(16, 20, CV_32FC1) * 2;
  WriteExr(dir / "multi.exr", channels);
  std::vector<std::string> names = ExrChannelNames(dir / "multi.exr");
  EXPECT_EQ(names, (std::vector<std::string>{"Depth.V", "Image.B", "Image.G", "Image.R", "IndexOB.V"}));
  for (const auto& [name, mat] : channels)
    EXPECT_TRUE(SameMat(mat, ReadExrChannel(dir / "multi.exr", name))) << name;
  ExpectError<FormatError>([&] { ReadExrChannel(dir / "multi.exr", "Normal.X"); },
                           "no channel 'Normal.X'; channels: Depth.V, Image.B, Image.G, Image.R, IndexOB.V");
  ExpectError<FormatError>([&] { ReadExrChannel(dir / "multi.exr", "V"); }, "ambiguous");
}

TEST(ExrTest, RenderLayerPrefixIsFoundByUniqueSuffix) {
  TempDir dir;
  WriteExr(dir / "layer.exr", {{"ViewLayer.Depth.Z", Pattern(8, 8, CV_32FC1)},
                               {"ViewLayer.Combined.R", cv::Mat(8, 8, CV_32FC1, cv::Scalar(0.5))}});
  EXPECT_TRUE(SameMat(ReadExrChannel(dir / "layer.exr", "Depth.Z"), Pattern(8, 8, CV_32FC1)));
  EXPECT_TRUE(SameMat(ReadExrChannel(dir / "layer.exr", "ViewLayer.Depth.Z"), Pattern(8, 8, CV_32FC1)));
  // "pth.Z" is not a whole name component.
  EXPECT_THROW(ReadExrChannel(dir / "layer.exr", "pth.Z"), FormatError);
}

TEST(ExrTest, WriterRefusesBadChannels) {
  TempDir dir;
  ExpectError<ValueError>([&] { WriteExr(dir / "x.exr", {}); }, "without channels");
  ExpectError<ValueError>(
      [&] {
        WriteExr(dir / "x.exr", {{"A", cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))}, {"B", cv::Mat(4, 5, CV_32FC1)}});
      },
      "all must match");
  ExpectError<ValueError>([&] { WriteExr(dir / "x.exr", {{"A", cv::Mat(4, 4, CV_8UC1)}}); }, "CV_32FC1");
  ExpectError<ValueError>([&] { WriteExr(dir / "x.exr", {{"A", cv::Mat(4, 4, CV_32FC3)}}); }, "CV_32FC3");
  EXPECT_EQ(RegularFiles(dir.path()), 0);
}

// Writes an EXR with OpenEXR directly: one channel per name with the given pixel type, the
// given data window and display window.
void WriteRawExr(const fs::path& path, const std::vector<std::pair<std::string, Imf::PixelType>>& channels,
                 const Imath::Box2i& display, const Imath::Box2i& data, const cv::Mat& values) {
  Imf::Header header(display, data);
  const int w = data.max.x - data.min.x + 1, h = data.max.y - data.min.y + 1;
  EXPECT_EQ(values.cols, w);
  EXPECT_EQ(values.rows, h);
  std::vector<std::vector<char>> storage;
  Imf::FrameBuffer fb;
  for (const auto& [name, type] : channels) {
    header.channels().insert(name, Imf::Channel(type));
    const std::size_t xs = type == Imf::HALF ? sizeof(half) : 4;
    std::vector<char> buf(static_cast<std::size_t>(w) * h * xs);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        float v = values.at<float>(y, x);
        char* p = buf.data() + xs * (y * w + x);
        if (type == Imf::HALF) *reinterpret_cast<half*>(p) = half(v);
        if (type == Imf::FLOAT) *reinterpret_cast<float*>(p) = v;
        if (type == Imf::UINT) *reinterpret_cast<unsigned*>(p) = static_cast<unsigned>(v);
      }
    storage.push_back(std::move(buf));
    char* base = storage.back().data() - (data.min.x + static_cast<std::ptrdiff_t>(data.min.y) * w) * xs;
    fb.insert(name, Imf::Slice(type, base, xs, xs * w));
  }
  Imf::OutputFile out(path.c_str(), header);
  out.setFrameBuffer(fb);
  out.writePixels(h);
}

TEST(ExrTest, HalfAndUintChannelsAreConvertedToFloat) {
  TempDir dir;
  cv::Mat values(3, 4, CV_32FC1);
  for (int k = 0; k < 12; ++k) values.at<float>(k / 4, k % 4) = static_cast<float>(k) * 0.5f;  // exact in half
  Imath::Box2i window(Imath::V2i(0, 0), Imath::V2i(3, 2));
  WriteRawExr(dir / "half.exr", {{"Depth.V", Imf::HALF}, {"IndexOB.V", Imf::UINT}}, window, window, values);
  cv::Mat depth = ReadExrChannel(dir / "half.exr", "Depth.V");
  ASSERT_EQ(depth.type(), CV_32FC1);
  EXPECT_TRUE(SameMat(depth, values));
  cv::Mat index = ReadExrChannel(dir / "half.exr", "IndexOB.V");
  ASSERT_EQ(index.type(), CV_32FC1);
  for (int k = 0; k < 12; ++k) EXPECT_EQ(index.at<float>(k / 4, k % 4), std::floor(values.at<float>(k / 4, k % 4)));
}

TEST(ExrTest, DataWindowOffsetIsPlacedInTheDisplayWindow) {
  TempDir dir;
  // Display 6×5 at the origin, data 3×2 starting at pixel (2, 1).
  Imath::Box2i display(Imath::V2i(0, 0), Imath::V2i(5, 4));
  Imath::Box2i data(Imath::V2i(2, 1), Imath::V2i(4, 2));
  cv::Mat values = (cv::Mat_<float>(2, 3) << 1, 2, 3, 4, 5, 6);
  WriteRawExr(dir / "window.exr", {{"Z", Imf::FLOAT}}, display, data, values);
  cv::Mat depth = ReadExr(dir / "window.exr");
  ASSERT_EQ(depth.size(), cv::Size(6, 5));
  cv::Mat expected(5, 6, CV_32FC1, cv::Scalar(0));
  values.copyTo(expected(cv::Rect(2, 1, 3, 2)));
  EXPECT_TRUE(SameMat(depth, expected));
  // A data window larger than the display window is cropped to it.
  Imath::Box2i wide(Imath::V2i(-1, -1), Imath::V2i(6, 5));
  cv::Mat wide_values = Pattern(7, 8, CV_32FC1);
  WriteRawExr(dir / "wide.exr", {{"Z", Imf::FLOAT}}, display, wide, wide_values);
  EXPECT_TRUE(SameMat(ReadExr(dir / "wide.exr"), wide_values(cv::Rect(1, 1, 6, 5)).clone()));
}

TEST(ExrTest, BadFiles) {
  TempDir dir;
  EXPECT_THROW(ReadExr(dir / "missing.exr"), IoError);
  std::ofstream(dir / "junk.exr") << "not an exr file";
  ExpectError<FormatError>([&] { ReadExr(dir / "junk.exr"); }, "junk.exr: cannot read EXR");
  ExpectError<FormatError>([&] { ExrChannelNames(dir / "junk.exr"); }, "cannot read EXR");
  WriteExrDepth(dir / "good.exr", Pattern(64, 64, CV_32FC1));
  std::string bytes = ReadFileBytes(dir / "good.exr");
  WriteFileAtomic(dir / "short.exr", bytes.substr(0, bytes.size() / 2));
  ExpectError<FormatError>([&] { ReadExr(dir / "short.exr"); }, "short.exr");
}

// Inconsistent header attributes are refused before OpenEXR allocates anything: a size beyond
// the file (a 69-byte file made OpenEXR allocate 1.7 GB: fuzz/corpus/exr/regress_attribute_beyond_file.exr),
// a fixed-size type with another size (OpenEXR then parses the rest of the header from the wrong
// place: regress_attribute_type_size.exr), a preview whose width × height disagrees with its size.
std::string ExrHeaderWithAttribute(const std::string& name, const std::string& type, int32_t declared_size,
                                   const std::string& value) {
  std::string bytes("\x76\x2f\x31\x01\x02\x00\x00\x00", 8);  // magic, version 2, single part
  bytes += name + '\0' + type + '\0';
  bytes.append(reinterpret_cast<const char*>(&declared_size), 4);
  return bytes + value;
}

TEST(ExrTest, InconsistentHeaderAttributesAreRefusedBeforeAllocating) {
  TempDir dir;
  WriteFileAtomic(dir / "huge.exr", ExrHeaderWithAttribute("comments", "string", 1'700'000'000, "a short value"));
  ExpectError<FormatError>([&] { ReadExr(dir / "huge.exr"); },
                           "huge.exr: EXR header attribute 'comments' declares 1700000000 bytes, but only 13 bytes follow");
  ExpectError<FormatError>([&] { ExrChannelNames(dir / "huge.exr"); }, "declares 1700000000 bytes");
  WriteFileAtomic(dir / "negative.exr", ExrHeaderWithAttribute("comments", "string", -5, "a short value"));
  ExpectError<FormatError>([&] { ReadExrChannel(dir / "negative.exr", "Y"); }, "declares -5 bytes");
  WriteFileAtomic(dir / "tiles.exr", ExrHeaderWithAttribute("tiles", "tiledesc", 12, std::string(12, '\1')));
  ExpectError<FormatError>([&] { ReadExr(dir / "tiles.exr"); },
                           "attribute 'tiles' of type 'tiledesc' declares 12 bytes, but its value occupies 9");
  const uint32_t preview_wh[2] = {60000, 60000};
  std::string preview(reinterpret_cast<const char*>(preview_wh), 8);
  WriteFileAtomic(dir / "preview.exr", ExrHeaderWithAttribute("preview", "preview", 16, preview + std::string(8, 'x')));
  ExpectError<FormatError>([&] { ReadExr(dir / "preview.exr"); }, "declares 16 bytes, but its value occupies 14400000008");
  // A data window above the pixel ceiling is refused before OpenEXR sizes its line-offset table by it.
  const int32_t tall_window[4] = {0, -50'331'648, 7, 5};
  WriteFileAtomic(dir / "tall.exr", ExrHeaderWithAttribute("dataWindow", "box2i", 16,
                                                           std::string(reinterpret_cast<const char*>(tall_window), 16)));
  ExpectError<ValueError>([&] { ExrChannelNames(dir / "tall.exr"); }, "EXR data window 8x50331654");
  // A consistent attribute is left to OpenEXR (here: a header cut short, reported as unreadable).
  WriteFileAtomic(dir / "fits.exr", ExrHeaderWithAttribute("comments", "string", 13, "a short value"));
  ExpectError<FormatError>([&] { ReadExr(dir / "fits.exr"); }, "fits.exr: cannot read EXR");
}

}  // namespace
}  // namespace paw4d
