// .ply meshes through ReadMesh (the toolkit's own PLY parser, then CheckMesh).
#include "core/mesh.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "input.ply");
  return paw4d::fuzz::Expect([&] { paw4d::ReadMesh(path); });
}
