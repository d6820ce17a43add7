// PNG wrappers: ReadImage (8/16-bit, 1/3/4 channels as stored) and ReadMask (thresholded).
#include "core/image.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.png");
  paw4d::fuzz::Expect([&] { paw4d::ReadImage(path); });
  return paw4d::fuzz::Expect([&] { paw4d::ReadMask(path); });
}
