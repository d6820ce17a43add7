#pragma once
// Images: PNG 8/16-bit through OpenCV, float EXR through OpenEXR (single- and multi-channel,
// reading one channel by name from a Blender multilayer EXR, e.g. "Depth.V", "IndexOB.V").
// All writers are atomic. Colour images are cv::Mat in OpenCV's BGR channel order.
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/fs.h"

namespace paw4d {

// Reads a PNG/JPEG as stored (8- or 16-bit, 1/3/4 channels; IMREAD_UNCHANGED).
// Throws IoError / FormatError naming the file.
cv::Mat ReadImage(const fs::path& path);
// Reads an 8-bit mask PNG (0 background, 255 animal); values other than 0/255 are accepted and
// thresholded at 128. Returns CV_8UC1 with values {0, 255}.
cv::Mat ReadMask(const fs::path& path);
// Writes CV_8U or CV_16U, 1/3/4 channels, as PNG. Throws ValueError for other types.
void WritePng(const fs::path& path, const cv::Mat& image);

// Channel names of an EXR file, in file order.
std::vector<std::string> ExrChannelNames(const fs::path& path);
// One channel as CV_32FC1 (half and uint channels are converted). Throws FormatError naming
// the channels present when `channel` is missing. `channel` is the full name in the header
// ("Depth.V"); when no channel has that exact name, the unique channel ending in "." + channel
// is used (Blender's render-layer prefix: "ViewLayer.Depth.Z" for "Depth.Z"). The result has the
// display window's size; pixels outside the data window are 0.
cv::Mat ReadExrChannel(const fs::path& path, const std::string& channel);
// Depth EXR channel names (docs/conventions.md "Depth"). Depth files hold one float32 channel
// named "Y", the name OpenCV, imageio (FreeImage) and OpenImageIO read as a grey image; files
// written before dataset format 1.1 / priors format 1.1 name it "Z", which OpenCV's EXR decoder
// silently reads as all zeros. Readers accept both.
inline constexpr const char* kDepthExrChannel = "Y";
inline constexpr const char* kLegacyDepthExrChannel = "Z";

// A single-channel EXR as CV_32FC1: the only channel whatever its name; with several, "Y", else
// "Z", else the first.
cv::Mat ReadExr(const fs::path& path);
// Writes float32 channels (all the same size, CV_32FC1), ZIP-compressed, atomically.
void WriteExr(const fs::path& path, const std::map<std::string, cv::Mat>& channels);
// Single-channel depth file: one float32 channel named kDepthExrChannel ("Y").
void WriteExrDepth(const fs::path& path, const cv::Mat& depth);

}  // namespace paw4d
