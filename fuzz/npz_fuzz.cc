// .npz: zip directory (libzip), member names, declared sizes, deflate, then each .npy member.
#include "core/npy.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.npz");
  return paw4d::fuzz::Expect([&] {
    for (const auto& [name, array] : paw4d::ReadNpz(path)) array.ToDoubles();
  });
}
