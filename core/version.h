#pragma once
// Version of the toolkit and of every file format it reads and writes.

namespace paw4d {

// Toolkit version (semver) and the git commit it was built from ("unknown" outside git).
const char* ToolkitVersion();
const char* GitHash();

// Format versions (semver strings). A reader accepts files whose major version equals the
// one below and refuses others with a message saying what to do (see core/manifest.h).
inline constexpr const char* kAnimeFormat = "DeformingThings4D .anime (no version field)";
inline constexpr const char* kCamerasFormatVersion = "1.0.0";
inline constexpr const char* kModelFormatVersion = "1.0.0";
inline constexpr const char* kDatasetFormatVersion = "1.1.0";  // 1.1: depth EXR channel "Y" (docs/formats/dataset.md)
inline constexpr const char* kPredictionFormatVersion = "1.1.0";  // 1.1: world placement, GT-use flags, dataset
inline constexpr const char* kPriorsFormatVersion = "1.2.0";  // 1.1: simulated priors; 1.2: depth channel "Y"
inline constexpr const char* kResultsFormatVersion = "1.1.0";  // 1.1: world alignment and world metrics
inline constexpr const char* kProtocolVersion = "1.2.0";       // docs/metrics.md, "Changes from 1.1.0"

}  // namespace paw4d
