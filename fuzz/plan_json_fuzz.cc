// plan.json (paw4d.plan) as paw4d-gen render reads it.
#include "dataset_gen/plan.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "plan.json");
  return paw4d::fuzz::Expect([&] { paw4d::gen::ReadPlan(path); });
}
