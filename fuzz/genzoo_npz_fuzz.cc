// GenZoo per-image dumps (vertices_3d, scale, tx, ty, vertices_2d, ...) through the importer,
// with faces from a fixed 4-vertex OBJ next to the npz (the seeds have 4 vertices).
#include "baselines_io/methods.h"
#include "fuzz/fuzz_target.h"

namespace {
constexpr char kFacesObj[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n";
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto npz = paw4d::fuzz::WriteInput(data, size, "genzoo/in/000000.npz");
  paw4d::fuzz::WriteInput(reinterpret_cast<const uint8_t*>(kFacesObj), sizeof(kFacesObj) - 1,
                          "genzoo/in/000000.obj");
  paw4d::io::GenzooOptions options;
  options.input = npz.parent_path();
  options.out = paw4d::fuzz::ScratchDir() / "genzoo/pred";
  options.seq = "seq";
  options.width = 64;
  options.height = 48;
  std::error_code ec;
  paw4d::fs::remove_all(options.out, ec);
  return paw4d::fuzz::Expect([&] { paw4d::io::ImportGenzoo(options); });
}
