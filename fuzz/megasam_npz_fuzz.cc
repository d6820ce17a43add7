// MegaSaM npz (images, depths float16/32, intrinsic, cam_c2w) through the whole prior import
// (cameras.json and depth EXRs written into a scratch priors folder).
#include "baselines_io/priors.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "megasam/seq_sgd_cvd_hr.npz");
  paw4d::io::PriorOptions options;
  options.input = path;
  options.out = paw4d::fuzz::ScratchDir() / "megasam_priors";
  options.seq = "seq";
  std::error_code ec;
  paw4d::fs::remove_all(options.out, ec);
  return paw4d::fuzz::Expect([&] { paw4d::io::ImportMegasamPrior(options); });
}
