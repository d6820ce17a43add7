// results.json (paw4d.results) as paw4d-board reads it.
#include "fuzz/fuzz_target.h"
#include "leaderboard/results.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "results.json");
  return paw4d::fuzz::Expect([&] { paw4d::board::LoadResult(path); });
}
