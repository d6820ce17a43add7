// Structural check of an OpenEXR file's headers before OpenEXR parses them (used by core/image.cc).
#pragma once

#include <filesystem>

namespace paw4d {

// Walks every header's attributes (name\0 type\0 int32 size, value) and throws FormatError,
// naming the file and the attribute, when a declared size is negative, runs past the end of
// the file, or disagrees with what the attribute's type occupies (fixed-size types, channel
// lists, previews, string vectors). OpenEXR 3.1 trusts these sizes: it allocates an attribute
// of unknown type, a string, or a preview image at the declared size before reading it, and
// reads fixed-size types without checking the size, so an inconsistent header can make it
// allocate gigabytes for a tiny file. A file that passes is parsed by OpenEXR exactly as walked
// here. Files without the EXR magic number are left to OpenEXR, which reports them.
void CheckExrHeader(const std::filesystem::path& path);

}  // namespace paw4d
