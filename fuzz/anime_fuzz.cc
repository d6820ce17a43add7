// .anime (DeformingThings4D): header, exact size, faces, frame offsets (core/anime.h).
#include "core/anime.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.anime");
  return paw4d::fuzz::Expect([&] {
    paw4d::AnimeReader reader(path);
    for (int i = 0; i < reader.num_frames(); ++i) reader.Frame(i);
  });
}
