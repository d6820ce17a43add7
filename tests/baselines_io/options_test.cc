// Check() of the importers' shared frame matching (FrameMatchOptions) and of the Hunyuan3D
// prior's own options: defaults pass, a bad value names the flag, and the importers check
// before they read or write (the source-option check turns the ValueError into a UsageError).
#include <gtest/gtest.h>

#include "baselines_io/common.h"
#include "baselines_io/priors.h"
#include "core/errors.h"
#include "core/fs.h"
#include "tests/test_util.h"

namespace paw4d::io {
namespace {

using paw4d::testing::ExpectError;

TEST(IoOptionChecks, FrameMatchOptions) {
  EXPECT_NO_THROW(FrameMatchOptions{}.Check());
  FrameMatchOptions o;
  o.first_frame = -1;
  ExpectError<ValueError>([&] { o.Check(); }, "--first-frame must be >= 0 (got -1)");
  o = {};
  o.num_frames = -2;
  ExpectError<ValueError>([&] { o.Check(); }, "--num-frames must be >= -1 (got -2) (-1 = as many as found)");
  o = {};
  o.allow_missing = true;
  ExpectError<ValueError>([&] { o.Check(); }, "--allow-missing needs --pattern");
  o.pattern = "frame_(\\d+)\\.obj";
  EXPECT_NO_THROW(o.Check());
  // MatchFrameFiles checks before it looks at the directory.
  o.first_frame = -3;
  ExpectError<ValueError>([&] { MatchFrameFiles("/nonexistent", ".*", o, "OBJ"); }, "--first-frame");
}

TEST(IoOptionChecks, HunyuanOptionsAndNestedFrameMatching) {
  paw4d::testing::TempDir dir;
  HunyuanOptions o;
  o.input = dir / "mesh.glb";
  o.out = dir / "priors";
  o.seq = "s";
  EXPECT_NO_THROW(o.Check());
  o.texture = dir / "missing.png";
  ExpectError<UsageError>([&] { o.Check(); }, "--texture is not a file");
  o.texture.clear();
  o.frames.num_frames = -5;  // the importer's frame matching, through PriorOptions::Check
  ExpectError<UsageError>([&] { o.Check(); }, "--num-frames must be >= -1 (got -5)");
  ExpectError<UsageError>([&] { ImportHunyuanPrior(o); }, "--num-frames");
  EXPECT_FALSE(fs::exists(o.out));
}

}  // namespace
}  // namespace paw4d::io
