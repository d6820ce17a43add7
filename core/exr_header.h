// Structural check of an OpenEXR file's headers before OpenEXR parses them (used by core/image.cc).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

namespace paw4d {

// Walks every header's attributes (name\0 type\0 int32 size, value) and throws FormatError,
// naming the file and the attribute, when a declared size is negative, runs past the end of
// the file, or disagrees with what the attribute's type occupies (fixed-size types, channel
// lists, previews, string vectors). OpenEXR 3.1 trusts these sizes: it allocates an attribute
// of unknown type, a string, or a preview image at the declared size before reading it, and
// reads fixed-size types without checking the size, so an inconsistent header can make it
// allocate gigabytes for a tiny file. A file that passes is parsed by OpenEXR exactly as walked
// here. The data and display windows are checked against the image pixel ceiling here too, since
// OpenEXR sizes its line-offset table by the data window when it opens the file. Files without
// the EXR magic number are left to OpenEXR, which reports them.
void CheckExrHeader(const std::filesystem::path& path);

// Refuses a `which` window ("data", "display") of width × height pixels (box corners in 64 bits,
// so that a corrupt header's int32 corners cannot overflow) above the image pixel ceiling
// (core/limits.h), naming the file. Empty windows are left to the caller.
void CheckExrWindowCeiling(const std::string& file, const char* which, int64_t width, int64_t height);

}  // namespace paw4d
