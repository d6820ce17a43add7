// AniMer per-frame parameter dumps (global_orient, pose, betas, pred_cam, box_center, box_size).
#include "baselines_io/methods.h"
#include "fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const auto path = paw4d::fuzz::WriteInput(data, size, "animer.npz");
  return paw4d::fuzz::Expect([&] {
    const paw4d::io::AnimerFrame frame = paw4d::io::ReadAnimerFrame(path);
    paw4d::Intrinsics intrinsics;
    paw4d::io::AnimerFullCameraTranslation(frame, 64, 48, 5000, 256, &intrinsics);
  });
}
