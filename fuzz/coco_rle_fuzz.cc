// COCO RLE masks (SAM prior import): {size, counts} with counts as a list or pycocotools'
// compressed string.
#include "baselines_io/priors.h"
#include "core/json_io.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "mask.json");
  return paw4d::fuzz::Expect([&] { paw4d::io::DecodeCocoRle(paw4d::ReadJson(path), path.string()); });
}
