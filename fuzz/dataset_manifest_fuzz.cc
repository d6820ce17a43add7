// DATASET/manifest.json (paw4d.dataset) as paw4d-eval reads it, and as the importers read it
// with a sequence's cameras.json (ReadSequenceInfo: frame count, image size).
#include "baselines_io/common.h"
#include "formats/prediction.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "dataset/manifest.json");
  paw4d::fuzz::Expect([&] { paw4d::formats::ReadDatasetManifest(path.parent_path()); });
  return paw4d::fuzz::Expect([&] { paw4d::io::ReadSequenceInfo(path.parent_path(), "seq"); });
}
