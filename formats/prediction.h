#pragma once
// Reading, writing and validating prediction directories (docs/formats/prediction.md); the
// dataset's manifest and meta.json are in formats/dataset.h.
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "formats/dataset.h"

namespace paw4d::formats {

struct PredictionManifest {
  fs::path root;            // PRED directory
  std::string sha256;       // of PRED/manifest.json
  std::string format_version;
  std::string method, method_version;
  std::string mesh_frame;   // "world" | "camera"
  bool uses_gt_cameras = false;
  // Format 1.1.0 fields (all optional; absent = the 1.0.0 meaning, docs/formats/prediction.md).
  std::optional<bool> places_in_world;  // the method places the animal in a world
  std::optional<bool> uses_gt_masks, uses_gt_depth;  // null = not stated
  fs::path dataset_path;                // "dataset": {"path", "manifest_sha256"}; empty = absent
  std::string dataset_sha256;
  std::string appearance;   // "renders" | "vertex_colors" | "none"
  bool scale_free = false;
  std::string vertex_correspondence = "none";  // "none" | "gt"
  std::string joint_layout;                    // "" | "smal35" | "custom"
  std::vector<std::pair<int, int>> joint_map;  // (pred index, gt index)
  std::string trajectory_point = "root_joint";  // "root_joint" | "centroid"
  Json json;
};

// Reads and checks PRED/manifest.json (format, major version, keys, allowed values). Throws
// IoError / FormatError / ValueError naming the file, the key and what to do.
PredictionManifest ReadPredictionManifest(const fs::path& pred_dir);
// The same for a manifest kept under another name inside PRED (paw4d-recon sets the previous
// manifest aside as .manifest.previous.json while a run changes the folder).
PredictionManifest ReadPredictionManifest(const fs::path& pred_dir, const std::string& manifest_name);

// ---- Writing PRED/manifest.json: the one writer (paw4d-recon, paw4d-import, paw4d.PredictionWriter)

// What a producer states after the four common fields (format, format_version, tool, options;
// docs/formats/manifest.md). Unset or empty fields are not written: absent means the default
// docs/formats/prediction.md gives. Keys are written in the order of its annotated example.
struct PredictionManifestFields {
  std::string method, method_version;
  std::string mesh_frame;                          // "world" | "camera"
  bool uses_gt_cameras = false;
  std::optional<bool> uses_gt_masks, uses_gt_depth;  // unset = not stated
  std::optional<bool> places_in_world;
  fs::path dataset_path;                           // "dataset": {"path", "manifest_sha256"}; empty = absent
  std::string dataset_sha256;                      // empty = no "manifest_sha256"
  std::string appearance;                          // "renders" | "vertex_colors" | "none"
  std::optional<bool> scale_free;
  std::string vertex_correspondence;               // "" | "none" | "gt"
  std::string joint_layout;                        // "" | "smal35" | "custom"
  std::vector<std::string> joint_names;            // empty = absent
  std::vector<std::pair<int, int>> joint_map;      // (pred index, gt index); empty = absent
  std::string trajectory_point;                    // "" | "root_joint" | "centroid"
  std::vector<std::string> sequences;              // always written (may be [])
  // Further fields written after these, verbatim; a key named above gets this value instead
  // (the ORMA identity import carries its source's fields this way).
  Json extra = Json::object();
};

// The "dataset" record of dataset directory `dataset_dir`: its absolute, normalised path and
// the SHA-256 of its manifest.json (left empty when it has none).
void RecordDataset(const fs::path& dataset_dir, PredictionManifestFields* fields);

// MakeManifest(kPredictionFormat, kPredictionFormatVersion, tool, options) plus `fields`.
// Throws InternalError when a field has a value the format does not allow (a writer's bug).
Json PredictionManifestJson(std::string_view tool, const Json& options, const PredictionManifestFields& fields);
// Writes PredictionManifestJson to PRED/manifest.json atomically (core WriteJson).
void WritePredictionManifest(const fs::path& pred_dir, std::string_view tool, const Json& options,
                             const PredictionManifestFields& fields);


// Per-frame mesh of a predicted sequence: PRED/<seq>/mesh/<frame>.<ext> for the mesh
// extensions the core reads; std::nullopt when absent. Throws ValueError when the path leaves
// PRED (symlink, ".."), FormatError when several extensions exist for one frame.
std::optional<fs::path> FindPredictionMesh(const fs::path& pred_dir, const std::string& sequence, int frame);

// Optional per-sequence file inside PRED (ResolveInside); std::nullopt when absent.
std::optional<fs::path> FindPredictionFile(const fs::path& pred_dir, const std::string& relative);

// Protocol 1.1 cameras rule (docs/formats/prediction.md "Frames of the meshes"): a world-frame
// prediction that did not use the GT cameras lives in its own world and must ship, per
// sequence, the cameras.json it used; rendering it with the GT cameras would score it in a
// world it never saw. Throws the one FormatError (naming PRED/<sequence>/cameras.json) that both
// the evaluator and `paw4d-eval check` report; returns quietly when the rule is met.
void RequireOwnCamerasWhereNeeded(const PredictionManifest& manifest, const std::string& sequence);

// The camera a predicted mesh of frame t is rendered with for the 2D metrics, by the evaluator and
// by the board's overlays (docs/formats/prediction.md "Frames of the meshes"). `own_camera` is
// frame t of PRED/<seq>/cameras.json, null when the prediction ships none:
//   mesh_frame "camera": the GT camera's image size, the own intrinsics (else the GT's) and an
//                        identity pose (the vertices are already in the camera frame);
//   mesh_frame "world":  the own camera (its own world, protocol 1.1), else the GT camera.
Camera EvaluationCamera(const Camera& gt_camera, const std::string& mesh_frame, const Camera* own_camera);

// `paw4d-eval check`: every problem found, one line each (empty = valid). With a dataset, also
// frame counts, image sizes and every sequence of `split` ("eval" | "ablation" | "all") present.
std::vector<std::string> CheckPrediction(const fs::path& pred_dir, const std::optional<fs::path>& dataset_dir,
                                         Split split = Split::kEval);

}  // namespace paw4d::formats
