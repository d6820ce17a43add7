// The model npz (docs/formats/model.md): keys, shapes, finiteness, faces, parents, weights.
#include "fuzz/fuzz_target.h"
#include "model/model.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "model.npz");
  return paw4d::fuzz::Expect([&] { paw4d::model::LoadModel(path); });
}
