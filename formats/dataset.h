#pragma once
// The dataset directory's two documented files (docs/formats/dataset.md): DATASET/manifest.json
// and DATASET/<seq>/meta.json, each with its one reader and its one writer. The generator
// (paw4d-gen render) and the PFERD importer (paw4d-import dataset pferd) write through these;
// paw4d-recon, paw4d-gen priors/validate/stats, paw4d-import, paw4d-eval, the board and the
// Python package read through them.
#include <string>
#include <string_view>
#include <vector>

#include "core/fs.h"
#include "core/json_io.h"

namespace paw4d::formats {

// Which of the dataset's sequences a command takes (the sequences' "split" field).
enum class Split { kEval, kAblation, kAll };
Split ParseSplit(const std::string& text);  // "eval" | "ablation" | "all"; UsageError otherwise
const char* SplitName(Split split);

// ---- DATASET/manifest.json -----------------------------------------------------------------

// One entry of the manifest's "sequences" list (also the common fields of its meta.json).
struct DatasetSequence {
  std::string name, species, camera_mode, split;
  int num_frames = 0;
  double fps = 0;
};
// Whether `sequence` belongs to `split` (every sequence belongs to Split::kAll).
bool InSplit(const DatasetSequence& sequence, Split split);

struct DatasetManifest {
  fs::path root;                           // DATASET
  std::string sha256, format_version;      // of DATASET/manifest.json; its "format_version"
  std::vector<DatasetSequence> sequences;  // in manifest (= plan) order
  Json json;                               // the whole file ("options", "num_sequences", "files", ...)
  // The sequences of `split`, sorted by name.
  std::vector<DatasetSequence> InSplit(Split split) const;
  // The entry named `name`; nullptr when the manifest does not list it.
  const DatasetSequence* Find(const std::string& name) const;
};

// Reads and checks DATASET/manifest.json: format "paw4d.dataset", the major version of
// kDatasetFormatVersion, every sequence with a unique "name", a positive "num_frames" (within
// the frame ceiling) and "fps"; "species" / "camera_mode" default to "unknown", "split" to
// "eval". Throws IoError / FormatError / ValueError with one line naming the file.
DatasetManifest ReadDatasetManifest(const fs::path& dataset_dir);

// The manifest paw4d-gen render and paw4d-import dataset pferd write: MakeManifest(
// kDatasetFormat, kDatasetFormatVersion, tool, options), then "num_sequences", "num_frames"
// (the sum), "sequences" (name, species, camera_mode, split, num_frames, fps, in the given
// order) and "files" (relative path -> SHA-256). Throws InternalError on a sequence the
// reader would refuse (a writer's bug).
Json DatasetManifestJson(std::string_view tool, const Json& options, const std::vector<DatasetSequence>& sequences,
                         const Json& files);
// Writes DatasetManifestJson to DATASET/manifest.json atomically.
void WriteDatasetManifest(const fs::path& dataset_dir, std::string_view tool, const Json& options,
                          const std::vector<DatasetSequence>& sequences, const Json& files);

// ---- DATASET/<seq>/meta.json ---------------------------------------------------------------

struct SequenceMeta {
  // The common fields (the first ones of the file, in this order after format/format_version).
  DatasetSequence sequence;  // name, species, camera_mode, split, fps, num_frames
  int width = 0, height = 0;  // image size in pixels
  // The producer's records after the common fields, in file order: the generator writes
  // source, texture, scene, camera, seeds, render, blender_version; the PFERD importer source,
  // capture, gt; both end with "files" (relative path -> SHA-256 of every other file).
  Json records = Json::object();
  // Set by the reader.
  fs::path path;               // DATASET/<seq>/meta.json
  std::string sha256, format_version;

  // A captured (real) sequence: records.capture.kind == "real" (no depth, docs/formats/dataset.md).
  bool IsCaptured() const;
  // records[key] when it is an object, else an empty object.
  Json Record(const char* key) const;
};

// Reads and checks DATASET/<seq>/meta.json: format "paw4d.sequence", the major version of
// kDatasetFormatVersion, string name/species/camera_mode/split, positive fps, num_frames
// (within the frame ceiling), width and height. Throws one line naming the file.
SequenceMeta ReadSequenceMeta(const fs::path& seq_dir);

// The meta.json of `meta`: format, format_version (kDatasetFormatVersion), name, species,
// camera_mode, split, fps, num_frames, width, height, then meta.records in their order.
// Throws InternalError on fields the reader would refuse (a writer's bug).
Json SequenceMetaJson(const SequenceMeta& meta);
// Writes SequenceMetaJson to SEQ_DIR/meta.json atomically (the file that marks a sequence finished).
void WriteSequenceMeta(const fs::path& seq_dir, const SequenceMeta& meta);

// meta.json's "files" record: relative path (generic, sorted) -> SHA-256 of every file under
// `seq_dir` except meta.json itself.
Json SequenceFileHashes(const fs::path& seq_dir);

}  // namespace paw4d::formats
