// shape.npz of the shape stage (docs/formats/shape.md) read against a small model.
#include "fuzz/fuzz_target.h"
#include "model/model.h"
#include "reconstruct/shape_stage.h"
#include "tests/baselines_io/fixtures.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const paw4d::model::ArticulatedModel model = paw4d::io::testing::TinySmalModel();
  const auto path = paw4d::fuzz::WriteInput(data, size, "shape.npz");
  return paw4d::fuzz::Expect([&] { paw4d::recon::ReadShapeFile(path, model); });
}
