#include "core/image.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfInputFile.h>
#include <OpenEXR/ImfOutputFile.h>

#include <algorithm>
#include <exception>
#include <fstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/exr_header.h"
#include "core/limits.h"
#include "core/log.h"

namespace paw4d {
namespace {

std::string CvTypeName(const cv::Mat& m) {
  const char* depth = "?";
  switch (m.depth()) {
    case CV_8U: depth = "8U"; break;
    case CV_8S: depth = "8S"; break;
    case CV_16U: depth = "16U"; break;
    case CV_16S: depth = "16S"; break;
    case CV_32S: depth = "32S"; break;
    case CV_32F: depth = "32F"; break;
    case CV_64F: depth = "64F"; break;
    default: break;
  }
  return fmt::format("CV_{}C{}", depth, m.channels());
}

std::string ChannelList(const std::vector<std::string>& names) {
  return names.empty() ? std::string("none") : fmt::format("{}", fmt::join(names, ", "));
}

std::vector<std::string> NamesOf(const Imf::Header& header) {
  std::vector<std::string> names;
  for (auto it = header.channels().begin(); it != header.channels().end(); ++it) names.emplace_back(it.name());
  return names;
}

// Runs an OpenEXR call, turning its exceptions (Iex::BaseExc is a std::exception) into
// FormatError naming the file. Our own errors pass through.
template <typename F>
auto WithExrErrors(const fs::path& path, F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    std::string what = e.what();
    std::replace(what.begin(), what.end(), '\n', ' ');
    throw FormatError(path.string(), "cannot read EXR: " + what, "check that the file is a complete OpenEXR image");
  }
}

// Finds `channel` in the header: the exact name, else the unique channel whose name ends with
// "." + channel (Blender prefixes render-layer names, e.g. "ViewLayer.Depth.V" for "Depth.V").
std::string FindChannel(const Imf::Header& header, const std::string& channel, const fs::path& path) {
  if (header.channels().findChannel(channel)) return channel;
  std::vector<std::string> names = NamesOf(header);
  std::vector<std::string> matches;
  for (const auto& name : names)
    if (name.size() > channel.size() + 1 && name.compare(name.size() - channel.size(), channel.size(), channel) == 0 &&
        name[name.size() - channel.size() - 1] == '.')
      matches.push_back(name);
  if (matches.size() == 1) return matches[0];
  if (matches.size() > 1)
    throw FormatError(path.string(),
                      fmt::format("EXR channel '{}' is ambiguous: it matches {}", channel, ChannelList(matches)),
                      "pass the full channel name");
  throw FormatError(path.string(), fmt::format("EXR has no channel '{}'; channels: {}", channel, ChannelList(names)),
                    "pass one of the listed channel names");
}

cv::Mat ReadChannelFromFile(Imf::InputFile& file, const std::string& name, const fs::path& path) {
  const Imf::Header& header = file.header();
  const Imf::Channel* info = header.channels().findChannel(name);
  PAW4D_CHECK(info != nullptr, "channel {} vanished", name);
  if (info->xSampling != 1 || info->ySampling != 1)
    throw FormatError(path.string(),
                      fmt::format("EXR channel '{}' is subsampled ({}×{}); only full-resolution channels are read",
                                  name, info->xSampling, info->ySampling));
  const Imath::Box2i data = header.dataWindow();
  const Imath::Box2i display = header.displayWindow();
  // Window sizes in 64 bits: a corrupt header's corners may be any int32.
  const int64_t dw64 = int64_t{data.max.x} - data.min.x + 1, dh64 = int64_t{data.max.y} - data.min.y + 1;
  const int64_t width64 = int64_t{display.max.x} - display.min.x + 1;
  const int64_t height64 = int64_t{display.max.y} - display.min.y + 1;
  if (dw64 <= 0 || dh64 <= 0 || width64 <= 0 || height64 <= 0)
    throw FormatError(path.string(), "EXR has an empty data or display window");
  // Refuse absurd windows (corrupt headers) before allocating (the image pixel ceiling; CheckExrHeader
  // checked the windows it walked already, this covers whatever OpenEXR read).
  CheckExrWindowCeiling(path.string(), "data", dw64, dh64);
  CheckExrWindowCeiling(path.string(), "display", width64, height64);
  const int dw = static_cast<int>(dw64), dh = static_cast<int>(dh64);
  const int width = static_cast<int>(width64), height = static_cast<int>(height64);
  cv::Mat buffer(dh, dw, CV_32FC1, cv::Scalar(0));
  Imf::FrameBuffer frame_buffer;
  // The slice base points at pixel (0, 0) of the file's coordinate system.
  char* base = reinterpret_cast<char*>(buffer.ptr<float>()) -
               (static_cast<std::ptrdiff_t>(data.min.x) + static_cast<std::ptrdiff_t>(data.min.y) * dw) *
                   static_cast<std::ptrdiff_t>(sizeof(float));
  frame_buffer.insert(name, Imf::Slice(Imf::FLOAT, base, sizeof(float), sizeof(float) * dw, 1, 1, 0.0));
  file.setFrameBuffer(frame_buffer);
  file.readPixels(data.min.y, data.max.y);
  if (data == display) return buffer;
  // Data window differs from the display window: place it in a display-sized image; pixels
  // outside the data window are 0 (background).
  cv::Mat image(height, width, CV_32FC1, cv::Scalar(0));
  const int x0 = std::max(data.min.x, display.min.x), x1 = std::min(data.max.x, display.max.x);
  const int y0 = std::max(data.min.y, display.min.y), y1 = std::min(data.max.y, display.max.y);
  if (x0 <= x1 && y0 <= y1) {
    cv::Rect from(x0 - data.min.x, y0 - data.min.y, x1 - x0 + 1, y1 - y0 + 1);
    cv::Rect to(x0 - display.min.x, y0 - display.min.y, x1 - x0 + 1, y1 - y0 + 1);
    buffer(from).copyTo(image(to));
  }
  LogDebug("{}: EXR data window differs from the display window; filled the rest with 0", path.string());
  return image;
}

// A PNG's size is in its IHDR chunk (bytes 16..23, big-endian width and height): refuse one
// above the image pixel ceiling before OpenCV allocates it. Other files pass (OpenCV's own
// CV_IO_MAX_IMAGE_PIXELS applies to them).
void CheckPngPixels(const fs::path& path) {
  std::string head(24, '\0');
  std::ifstream in(path, std::ios::binary);
  in.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
  if (head.size() < 24 || head.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || head.compare(12, 4, "IHDR") != 0) return;
  auto be32 = [&](std::size_t at) {
    uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = (v << 8) | static_cast<unsigned char>(head[at + i]);
    return v;
  };
  const uint64_t width = be32(16), height = be32(20);
  CheckCeiling(Ceiling::kImagePixels, width * height, path.string(), fmt::format("PNG image of {}x{}", width, height),
               "pixels");
}

}  // namespace

cv::Mat ReadImage(const fs::path& path) {
  RequireFile(path, "image");
  CheckPngPixels(path);
  cv::Mat image;
  try {
    image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw FormatError(path.string(), std::string("cannot decode image: ") + e.what());
  }
  if (image.empty())
    throw FormatError(path.string(), "cannot decode image (not a PNG/JPEG, or truncated)",
                      "re-export the image as PNG");
  return image;
}

cv::Mat ReadMask(const fs::path& path) {
  cv::Mat image = ReadImage(path);
  if (image.depth() != CV_8U)
    throw FormatError(path.string(), fmt::format("mask must be 8-bit, found {}", CvTypeName(image)),
                      "save masks as 8-bit PNG with 0 = background, 255 = animal");
  cv::Mat gray;
  if (image.channels() == 1) {
    gray = image;
  } else if (image.channels() == 3 || image.channels() == 4) {
    // A grey mask stored as RGB(A): accept when the colour channels agree.
    std::vector<cv::Mat> planes;
    cv::split(image, planes);
    if (cv::countNonZero(planes[0] != planes[1]) != 0 || cv::countNonZero(planes[0] != planes[2]) != 0)
      throw FormatError(path.string(), "mask has colour channels that differ",
                        "save masks as single-channel 8-bit PNG with 0 = background, 255 = animal");
    gray = planes[0];
  } else {
    throw FormatError(path.string(), fmt::format("mask has {} channels", image.channels()),
                      "save masks as single-channel 8-bit PNG");
  }
  cv::Mat mask = gray >= 128;  // 255 where >= 128, else 0
  return mask;
}

void WritePng(const fs::path& path, const cv::Mat& image) {
  if (image.empty()) throw ValueError(path.string(), "cannot write an empty image");
  if (image.depth() != CV_8U && image.depth() != CV_16U)
    throw ValueError(path.string(), fmt::format("PNG needs CV_8U or CV_16U pixels, got {}", CvTypeName(image)),
                     "convert with cv::Mat::convertTo first");
  if (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)
    throw ValueError(path.string(), fmt::format("PNG needs 1, 3 or 4 channels, got {}", image.channels()));
  std::vector<uchar> encoded;
  bool ok = false;
  try {
    ok = cv::imencode(".png", image, encoded);
  } catch (const cv::Exception& e) {
    throw IoError(path.string(), std::string("PNG encoding failed: ") + e.what());
  }
  if (!ok) throw IoError(path.string(), "PNG encoding failed");
  WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(encoded.data()), encoded.size()));
}

std::vector<std::string> ExrChannelNames(const fs::path& path) {
  RequireFile(path, "EXR file");
  CheckExrHeader(path);
  return WithExrErrors(path, [&]() {
    Imf::InputFile file(path.c_str());
    return NamesOf(file.header());
  });
}

cv::Mat ReadExrChannel(const fs::path& path, const std::string& channel) {
  RequireFile(path, "EXR file");
  CheckExrHeader(path);
  return WithExrErrors(path, [&]() {
    Imf::InputFile file(path.c_str());
    std::string name = FindChannel(file.header(), channel, path);
    return ReadChannelFromFile(file, name, path);
  });
}

cv::Mat ReadExr(const fs::path& path) {
  RequireFile(path, "EXR file");
  CheckExrHeader(path);
  return WithExrErrors(path, [&]() {
    Imf::InputFile file(path.c_str());
    std::vector<std::string> names = NamesOf(file.header());
    if (names.empty()) throw FormatError(path.string(), "EXR has no channels");
    // The only channel; with several, the depth channel ("Y", or the legacy "Z"), else the first.
    std::string name = names.front();
    if (names.size() > 1) {
      if (file.header().channels().findChannel(kDepthExrChannel))
        name = kDepthExrChannel;
      else if (file.header().channels().findChannel(kLegacyDepthExrChannel))
        name = kLegacyDepthExrChannel;
    }
    if (names.size() > 1)
      LogDebug("{}: EXR has channels {}; reading '{}'", path.string(), ChannelList(names), name);
    return ReadChannelFromFile(file, name, path);
  });
}

void WriteExr(const fs::path& path, const std::map<std::string, cv::Mat>& channels) {
  const std::string file = path.string();
  if (channels.empty()) throw ValueError(file, "cannot write an EXR without channels");
  const cv::Size size = channels.begin()->second.size();
  std::map<std::string, cv::Mat> pixels;  // continuous float32 copies
  for (const auto& [name, mat] : channels) {
    if (name.empty()) throw ValueError(file, "EXR channel names must not be empty");
    if (mat.empty()) throw ValueError(file, fmt::format("EXR channel '{}' is empty", name));
    if (mat.size() != size)
      throw ValueError(file, fmt::format("EXR channel '{}' is {}×{}, channel '{}' is {}×{} (all must match)", name,
                                         mat.cols, mat.rows, channels.begin()->first, size.width, size.height));
    if (mat.channels() != 1 || (mat.depth() != CV_32F && mat.depth() != CV_64F))
      throw ValueError(file, fmt::format("EXR channel '{}' must be CV_32FC1, got {}", name, CvTypeName(mat)));
    cv::Mat f;
    mat.convertTo(f, CV_32F);  // copies: always continuous
    if (!f.isContinuous()) f = f.clone();
    pixels.emplace(name, f);
  }
  WriteAtomicWith(path, [&](const fs::path& tmp) {
    try {
      Imf::Header header(size.width, size.height);
      header.compression() = Imf::ZIP_COMPRESSION;
      for (const auto& [name, mat] : pixels) header.channels().insert(name, Imf::Channel(Imf::FLOAT));
      Imf::FrameBuffer frame_buffer;
      for (auto& [name, mat] : pixels)
        frame_buffer.insert(name, Imf::Slice(Imf::FLOAT, reinterpret_cast<char*>(mat.ptr<float>()), sizeof(float),
                                             sizeof(float) * static_cast<std::size_t>(size.width)));
      Imf::OutputFile out(tmp.c_str(), header);
      out.setFrameBuffer(frame_buffer);
      out.writePixels(size.height);
    } catch (const Error&) {
      throw;
    } catch (const std::exception& e) {
      throw IoError(file, std::string("cannot write EXR: ") + e.what(), "check free space and permissions");
    }
  });
}

void WriteExrDepth(const fs::path& path, const cv::Mat& depth) { WriteExr(path, {{kDepthExrChannel, depth}}); }

}  // namespace paw4d
