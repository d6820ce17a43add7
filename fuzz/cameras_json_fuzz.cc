// cameras.json (paw4d.cameras): JSON syntax, manifest check, intrinsics and poses per frame.
#include "core/camera.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "cameras.json");
  return paw4d::fuzz::Expect([&] { paw4d::ReadCameras(path); });
}
