#include "core/exr_header.h"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/limits.h"

namespace paw4d {
namespace {

namespace fs = std::filesystem;

// Bytes of each fixed-size attribute type of the OpenEXR file layout (openexr.com,
// "OpenEXR File Layout", predefined attribute types).
const std::map<std::string_view, uint64_t>& FixedTypeSizes() {
  static const std::map<std::string_view, uint64_t> sizes = {
      {"box2i", 16},   {"box2f", 16},  {"compression", 1}, {"lineOrder", 1}, {"envmap", 1},   {"deepImageState", 1},
      {"tiledesc", 9}, {"float", 4},   {"double", 8},      {"int", 4},       {"v2i", 8},      {"v2f", 8},
      {"v2d", 16},     {"v3i", 12},    {"v3f", 12},        {"v3d", 24},      {"m33f", 36},    {"m33d", 72},
      {"m44f", 64},    {"m44d", 128},  {"rational", 8},    {"keycode", 28},  {"timecode", 8}, {"chromaticities", 32}};
  return sizes;
}

// Reads the file front to back, only as far as the headers go (pixel data is never read).
class HeaderWalker {
 public:
  explicit HeaderWalker(const fs::path& path) : path_(path), in_(path, std::ios::binary) {
    std::error_code ec;
    file_size_ = fs::file_size(path, ec);
    if (ec) file_size_ = 0;
  }

  void Walk() {
    if (!Have(8) || buffer_.compare(0, 4, "\x76\x2f\x31\x01", 4) != 0) return;
    const bool multipart = (static_cast<uint8_t>(buffer_[5]) & 0x10) != 0;  // version flag 0x1000
    pos_ = 8;
    for (;;) {  // one header per pass; a single-part file has one, a multi-part list ends with ""
      std::optional<std::string> name = String();
      if (!name || name->empty()) return;
      while (name && !name->empty()) {
        if (!Attribute(*name)) return;
        name = String();
      }
      if (!name || !multipart) return;
    }
  }

 private:
  // One attribute after its name; false when the file ends first (left to OpenEXR).
  bool Attribute(const std::string& name) {
    std::optional<std::string> type = String();
    std::optional<int32_t> size = Int32();
    if (!type || !size) return false;
    const uint64_t left = file_size_ - pos_;
    if (*size < 0 || static_cast<uint64_t>(*size) > left)
      Fail(name, fmt::format("declares {} bytes, but only {} bytes follow in the file", *size, left));
    RequireSizeOfType(name, *type, static_cast<uint64_t>(*size));
    if (type == "box2i" && (name == "dataWindow" || name == "displayWindow")) CheckWindow(name);
    pos_ += static_cast<uint64_t>(*size);
    return true;
  }

  // OpenEXR 3.1 reads these types by their content, not by the declared size, and allocates
  // previews and string-vector entries at the sizes they contain: both must agree with the
  // declared size (the value starts at pos_ and fits in the file).
  void RequireSizeOfType(const std::string& name, const std::string& type, uint64_t size) {
    std::optional<uint64_t> occupied;
    if (const auto fixed = FixedTypeSizes().find(type); fixed != FixedTypeSizes().end()) occupied = fixed->second;
    if (type == "chlist") occupied = ChannelListBytes();
    if (type == "preview") occupied = PreviewBytes(size);
    if (type == "stringvector") occupied = StringVectorBytes(name, size);
    if (type == "floatvector" && size % 4 != 0)
      Fail(name, fmt::format("of type 'floatvector' declares {} bytes, not a multiple of 4", size));
    if (occupied && *occupied != size)
      Fail(name, fmt::format("of type '{}' declares {} bytes, but its value occupies {}", type, size, *occupied));
  }

  // box2i: int32 xMin, yMin, xMax, yMax (the value at pos_, 16 bytes in the file).
  void CheckWindow(const std::string& name) {
    Have(pos_ + 16);
    int32_t box[4];
    std::memcpy(box, buffer_.data() + pos_, sizeof box);
    const int64_t width = int64_t{box[2]} - box[0] + 1, height = int64_t{box[3]} - box[1] + 1;
    if (width > 0 && height > 0)
      CheckExrWindowCeiling(path_.string(), name == "dataWindow" ? "data" : "display", width, height);
  }

  // chlist: (name\0, int32 pixel type, uint8 pLinear, 3 reserved, int32 x and y sampling)* \0,
  // read up to the empty name whatever the declared size; nullopt when the file ends first.
  std::optional<uint64_t> ChannelListBytes() {
    uint64_t p = pos_;
    for (;;) {
      const std::optional<uint64_t> nul = FindNul(p);
      if (!nul) return std::nullopt;
      if (*nul == p) return *nul + 1 - pos_;
      p = *nul + 1 + 16;
    }
  }

  // preview: uint32 width, uint32 height, then 4 bytes (RGBA) per pixel.
  uint64_t PreviewBytes(uint64_t size) {
    if (size < 8) return 8;
    Have(pos_ + 8);
    uint32_t wh[2];
    std::memcpy(wh, buffer_.data() + pos_, sizeof wh);
    const uint64_t pixels = uint64_t{wh[0]} * wh[1];
    return pixels > (std::numeric_limits<uint64_t>::max() - 8) / 4 ? std::numeric_limits<uint64_t>::max()
                                                                    : 8 + 4 * pixels;
  }

  // stringvector: (int32 length, bytes)* filling the declared size exactly.
  uint64_t StringVectorBytes(const std::string& name, uint64_t size) {
    Have(pos_ + size);
    uint64_t p = 0;
    while (p + 4 <= size) {
      int32_t length = 0;
      std::memcpy(&length, buffer_.data() + pos_ + p, 4);
      if (length < 0) Fail(name, fmt::format("of type 'stringvector' holds a string of {} bytes", length));
      p += 4 + static_cast<uint64_t>(length);
    }
    return p < size ? size + 1 : p;  // a tail shorter than a length field is a mismatch too
  }

  // Makes bytes [0, end) available when the file has them.
  bool Have(uint64_t end) {
    if (end > file_size_) return false;
    if (end > buffer_.size()) {
      const uint64_t want = std::min<uint64_t>(file_size_, std::max<uint64_t>(end, 2 * buffer_.size() + 4096));
      const size_t old = buffer_.size();
      buffer_.resize(want);
      in_.read(buffer_.data() + old, static_cast<std::streamsize>(want - old));
      buffer_.resize(old + static_cast<size_t>(std::max<std::streamsize>(0, in_.gcount())));
    }
    return end <= buffer_.size();
  }

  std::optional<uint64_t> FindNul(uint64_t from) {
    for (;;) {
      const size_t nul = from < buffer_.size() ? buffer_.find('\0', from) : std::string::npos;
      if (nul != std::string::npos) return nul;
      if (!Have(buffer_.size() + 1)) return std::nullopt;
    }
  }

  std::optional<std::string> String() {
    const std::optional<uint64_t> nul = FindNul(pos_);
    if (!nul) return std::nullopt;
    std::string s = buffer_.substr(pos_, *nul - pos_);
    pos_ = *nul + 1;
    return s;
  }

  std::optional<int32_t> Int32() {  // little-endian, as OpenEXR stores it (this toolkit builds for little-endian hosts)
    if (!Have(pos_ + 4)) return std::nullopt;
    int32_t v = 0;
    std::memcpy(&v, buffer_.data() + pos_, 4);
    pos_ += 4;
    return v;
  }

  [[noreturn]] void Fail(const std::string& name, const std::string& problem) const {
    throw FormatError(path_.string(), fmt::format("EXR header attribute '{}' {}", name, problem),
                      "the file is corrupt or not an OpenEXR image; re-export it");
  }

  const fs::path& path_;
  std::ifstream in_;
  uint64_t file_size_ = 0;
  std::string buffer_;
  uint64_t pos_ = 0;
};

}  // namespace

void CheckExrHeader(const fs::path& path) { HeaderWalker(path).Walk(); }

void CheckExrWindowCeiling(const std::string& file, const char* which, int64_t width, int64_t height) {
  CheckCeiling(Ceiling::kImagePixels, static_cast<uint64_t>(width) * static_cast<uint64_t>(height), file,
               fmt::format("EXR {} window {}x{}", which, width, height), "pixels");
}

}  // namespace paw4d
