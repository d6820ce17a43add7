// PRED/manifest.json (paw4d.prediction) as paw4d-eval reads it.
#include "formats/prediction.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "pred/manifest.json");
  return paw4d::fuzz::Expect([&] { paw4d::formats::ReadPredictionManifest(path.parent_path()); });
}
