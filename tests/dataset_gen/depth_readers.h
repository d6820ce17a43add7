#pragma once
// Checks that common Python readers (OpenCV, imageio) see a PAW4D depth EXR exactly as core
// ReadExr does: runs tests/dataset_gen/depth_readers.py with the system's /usr/bin/python3 and
// compares every pixel. Skips (GTEST_SKIP in the caller's test) when that Python lacks cv2 or
// imageio; install them with scripts/install-deps.sh.
#include <gtest/gtest.h>

#include <string>

#include "core/fs.h"
#include "core/image.h"
#include "tests/test_util.h"

namespace paw4d::gen::testing {

// Returns "" when the readers agree with ReadExr, else what differs; "skip" when /usr/bin/python3
// has no cv2/imageio.
inline std::string CompareDepthWithPythonReaders(const fs::path& depth_exr, const fs::path& scratch) {
  const std::string python = paw4d::testing::SystemPythonWith("cv2, imageio");
  if (python.empty()) return "skip";
  const std::string script = paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".") + "/tests/dataset_gen/depth_readers.py";
  const fs::path prefix = scratch / "python_depth";
  const std::string cmd = python + " " + script + " " + depth_exr.string() + " " + prefix.string() + " >" +
                          (scratch / "python_depth.log").string() + " 2>&1";
  if (paw4d::testing::RunCommand(cmd) != 0) return "python readers failed: " + ReadFileBytes(scratch / "python_depth.log");
  const cv::Mat ours = ReadExr(depth_exr);
  if (cv::countNonZero(ours) == 0) return "ReadExr sees no depth at all (nothing to compare)";
  for (const char* reader : {"cv2", "imageio"}) {
    const std::string bytes = ReadFileBytes(prefix.string() + "." + reader + ".f32");
    if (bytes.size() != ours.total() * sizeof(float))
      return std::string(reader) + ": returned " + std::to_string(bytes.size() / 4) + " values, expected " +
             std::to_string(ours.total());
    const cv::Mat theirs(ours.rows, ours.cols, CV_32FC1, const_cast<char*>(bytes.data()));
    const int differing = cv::countNonZero(theirs != ours);
    if (differing != 0) return std::string(reader) + ": " + std::to_string(differing) + " pixels differ from ReadExr";
  }
  return {};
}

}  // namespace paw4d::gen::testing
