// .npy: header dict, versions 1.0/2.0/3.0 (big headers), every dtype incl. float16, through
// both entry points (ParseNpy on bytes, ReadNpy on a file) and the element conversions.
#include "core/npy.h"
#include "fuzz/fuzz_target.h"

namespace {
void Use(const paw4d::NpyArray& a) {
  a.ToDoubles();
  try {
    a.ToInt64();  // throws ValueError for non-integral floats: expected
  } catch (const paw4d::ValueError&) {
  }
  if (a.ndim() == 2) a.ToMatrix("input.npy");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(paw4d::fuzz::AsText(data, size));
  paw4d::fuzz::Expect([&] { Use(paw4d::ParseNpy(bytes, "input.npy")); });
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.npy");
  return paw4d::fuzz::Expect([&] { Use(paw4d::ReadNpy(path)); });
}
