// EXR wrappers (OpenEXR): the channel list, every listed channel by name (up to 4), Blender's
// render-layer suffix lookup ("Depth.V" matches "ViewLayer.Depth.V"), the single-channel reader.
#include <algorithm>
#include <string>
#include <vector>

#include "core/image.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.exr");
  std::vector<std::string> names;
  paw4d::fuzz::Expect([&] { names = paw4d::ExrChannelNames(path); });
  for (std::size_t i = 0; i < std::min<std::size_t>(names.size(), 4); ++i)
    paw4d::fuzz::Expect([&] { paw4d::ReadExrChannel(path, names[i]); });
  paw4d::fuzz::Expect([&] { paw4d::ReadExrChannel(path, "Depth.V"); });
  return paw4d::fuzz::Expect([&] { paw4d::ReadExr(path); });
}
