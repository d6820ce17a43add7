#pragma once
// Version of the toolkit and the name and version of every file format it reads and writes:
// the one place for them (docs/architecture.md "Formats: one reader, one writer" says why core
// and not formats/: core itself reads and writes cameras.json and the manifest skeleton).

namespace paw4d {

// Toolkit version (semver) and the git commit it was built from ("unknown" outside git).
const char* ToolkitVersion();
const char* GitHash();

// Format names: the "format" field of each file or directory manifest (docs/formats/).
inline constexpr const char* kDatasetFormat = "paw4d.dataset";
inline constexpr const char* kSequenceMetaFormat = "paw4d.sequence";  // DATASET/<seq>/meta.json
inline constexpr const char* kCamerasFormat = "paw4d.cameras";
inline constexpr const char* kModelFormat = "paw4d.model";
inline constexpr const char* kPredictionFormat = "paw4d.prediction";
inline constexpr const char* kPriorsFormat = "paw4d.priors";
inline constexpr const char* kResultsFormat = "paw4d.results";
inline constexpr const char* kPlanFormat = "paw4d.plan";
inline constexpr const char* kSpeciesTableFormat = "paw4d.species_table";
inline constexpr const char* kAnimalsFormat = "paw4d.animals";
inline constexpr const char* kAnimalSequenceFormat = "paw4d.animal_sequence";
inline constexpr const char* kBlenderJobFormat = "paw4d.blender_job";
inline constexpr const char* kShapeReportFormat = "paw4d.shape_report";
inline constexpr const char* kLeaderboardFormat = "paw4d.leaderboard";
inline constexpr const char* kJointRegressorFormat = "paw4d.joint_regressor";  // model/joint_regressor.h

// Format versions (semver strings). A reader accepts files whose major version equals the
// one below (a warning when the file's minor is newer) and refuses others with a message
// saying what to do (core/json_io.h CheckManifest, docs/formats/manifest.md).
inline constexpr const char* kAnimeFormat = "DeformingThings4D .anime (no version field)";
inline constexpr const char* kCamerasFormatVersion = "1.0.0";
inline constexpr const char* kModelFormatVersion = "1.0.0";
// Also the version of every DATASET/<seq>/meta.json (part of the dataset format).
inline constexpr const char* kDatasetFormatVersion = "1.1.0";  // 1.1: depth EXR channel "Y" (docs/formats/dataset.md)
inline constexpr const char* kPredictionFormatVersion = "1.1.0";  // 1.1: world placement, GT-use flags, dataset
inline constexpr const char* kPriorsFormatVersion = "1.3.0";  // 1.1: simulated priors; 1.2: depth channel "Y"; 1.3: simulated pose_init
inline constexpr const char* kResultsFormatVersion = "1.1.0";  // 1.1: world alignment and world metrics
inline constexpr const char* kProtocolVersion = "1.3.0";       // docs/metrics.md, "Changes from 1.2.0"
// 1.1.0: options record list contents (deny/allow/ablation) instead of machine paths, plus the
// preset, species targets and camera-mode policy; "source_dir" may be absent (dataset copy).
inline constexpr const char* kPlanFormatVersion = "1.1.0";
inline constexpr const char* kSpeciesTableFormatVersion = "1.0.0";
inline constexpr const char* kAnimalsFormatVersion = "1.0.0";
// Version of the procedural animal generator (not a format): changes whenever the generated
// geometry changes; recorded in every animals manifest (docs/animals.md).
inline constexpr const char* kAnimalsGeneratorVersion = "1.2.0";
// PLAN_DIR/jobs/<seq>.json read by blender_scripts/render_job.py (JOB_MAJOR there).
inline constexpr const char* kBlenderJobFormatVersion = "1.0.0";
inline constexpr const char* kShapeReportFormatVersion = "1.0.0";  // PRED/<seq>/shape_report.json (docs/formats/shape.md)
inline constexpr const char* kLeaderboardFormatVersion = "1.0.0";  // BOARD/leaderboard.json (docs/leaderboard.md)
// Mesh vertices -> rig joints regressor (docs/formats/joint_regressor.md).
inline constexpr const char* kJointRegressorFormatVersion = "1.0.0";

}  // namespace paw4d
