#include "formats/dataset.h"

#include <algorithm>
#include <set>

#include "core/errors.h"
#include "core/limits.h"
#include "core/version.h"
#include "formats/dataset_layout.h"
#include "formats/manifest_file.h"

namespace paw4d::formats {

namespace {

// The keys of meta.json before the producer's records, in the order the writer puts them.
const std::vector<std::string> kMetaCommonKeys = {"format", "format_version", "name",       "species", "camera_mode",
                                                  "split",  "fps",            "num_frames", "width",   "height"};

bool IsMetaCommonKey(const std::string& key) {
  return std::find(kMetaCommonKeys.begin(), kMetaCommonKeys.end(), key) != kMetaCommonKeys.end();
}

// num_frames and fps of one sequence (manifest entry or meta.json), checked as every reader needs them.
void CheckFramesAndFps(const DatasetSequence& s, const std::string& file) {
  if (s.num_frames <= 0 || !(s.fps > 0))
    throw FormatError(file, fmt::format("sequence '{}' has num_frames {} and fps {}", s.name, s.num_frames, s.fps),
                      "num_frames and fps must be positive");
  CheckCeiling(Ceiling::kFrames, static_cast<uint64_t>(s.num_frames), file,
               fmt::format("sequence '{}' frame count", s.name), "frames");
}

// The same checks for a writer: a failure is the writer's bug, not the user's input.
void RequireWritable(const DatasetSequence& s, const char* what) {
  if (s.name.empty() || s.species.empty() || s.camera_mode.empty() || s.split.empty() || s.num_frames <= 0 ||
      !(s.fps > 0))
    throw InternalError("", fmt::format("{}: sequence '{}' has an empty name, species, camera_mode or split, or "
                                        "num_frames {} / fps {} not positive",
                                        what, s.name, s.num_frames, s.fps));
}

}  // namespace

Split ParseSplit(const std::string& text) {
  if (text == "eval") return Split::kEval;
  if (text == "ablation") return Split::kAblation;
  if (text == "all") return Split::kAll;
  throw UsageError("", fmt::format("--split {} is not one of eval, ablation, all", text), "see --help");
}

const char* SplitName(Split split) {
  switch (split) {
    case Split::kEval: return "eval";
    case Split::kAblation: return "ablation";
    case Split::kAll: return "all";
  }
  return "?";
}

bool InSplit(const DatasetSequence& sequence, Split split) {
  return split == Split::kAll || sequence.split == SplitName(split);
}

// ---- manifest.json --------------------------------------------------------------------------

std::vector<DatasetSequence> DatasetManifest::InSplit(Split split) const {
  std::vector<DatasetSequence> out;
  for (const auto& s : sequences)
    if (formats::InSplit(s, split)) out.push_back(s);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

const DatasetSequence* DatasetManifest::Find(const std::string& name) const {
  for (const auto& s : sequences)
    if (s.name == name) return &s;
  return nullptr;
}

DatasetManifest ReadDatasetManifest(const fs::path& dataset_dir) {
  RequireDirectory(dataset_dir, "dataset directory");
  ManifestFile f = ReadManifestFile(dataset_dir / layout::kManifestFile, "dataset manifest (is DATASET a finished dataset?)",
                                    kDatasetFormat, kDatasetFormatVersion);
  const std::string& file = f.file;
  DatasetManifest d;
  d.root = dataset_dir;
  d.sha256 = f.sha256;
  d.format_version = f.format_version;
  d.json = std::move(f.json);
  const Json sequences = JsonGet<Json>(d.json, "sequences", file);
  if (!sequences.is_array()) ThrowJsonKeyError(file, "sequences", "must be a list");
  std::set<std::string> seen;
  for (const Json& s : sequences) {
    DatasetSequence seq;
    seq.name = JsonGet<std::string>(s, "name", file);
    seq.species = s.contains("species") ? JsonGet<std::string>(s, "species", file) : "unknown";
    seq.camera_mode = s.contains("camera_mode") ? JsonGet<std::string>(s, "camera_mode", file) : "unknown";
    seq.split = s.contains("split") ? JsonGet<std::string>(s, "split", file) : "eval";
    seq.num_frames = JsonGet<int>(s, "num_frames", file);
    seq.fps = JsonGet<double>(s, "fps", file);
    CheckFramesAndFps(seq, file);
    if (!seen.insert(seq.name).second)
      throw FormatError(file, fmt::format("sequence '{}' is listed twice", seq.name), "sequence names must be unique");
    d.sequences.push_back(seq);
  }
  return d;
}

Json DatasetManifestJson(std::string_view tool, const Json& options, const std::vector<DatasetSequence>& sequences,
                         const Json& files) {
  Json list = Json::array();
  int frames = 0;
  for (const DatasetSequence& s : sequences) {
    RequireWritable(s, "dataset manifest");
    list.push_back(Json{{"name", s.name},
                        {"species", s.species},
                        {"camera_mode", s.camera_mode},
                        {"split", s.split},
                        {"num_frames", s.num_frames},
                        {"fps", s.fps}});
    frames += s.num_frames;
  }
  Json manifest = MakeManifest(kDatasetFormat, kDatasetFormatVersion, tool, options);
  manifest["num_sequences"] = sequences.size();
  manifest["num_frames"] = frames;
  manifest["sequences"] = list;
  manifest["files"] = files;
  return manifest;
}

void WriteDatasetManifest(const fs::path& dataset_dir, std::string_view tool, const Json& options,
                          const std::vector<DatasetSequence>& sequences, const Json& files) {
  WriteJson(dataset_dir / layout::kManifestFile, DatasetManifestJson(tool, options, sequences, files));
}

// ---- <seq>/meta.json ------------------------------------------------------------------------

bool SequenceMeta::IsCaptured() const { return Record("capture").value("kind", std::string()) == "real"; }

Json SequenceMeta::Record(const char* key) const {
  auto it = records.find(key);
  return it != records.end() && it->is_object() ? *it : Json::object();
}

SequenceMeta ReadSequenceMeta(const fs::path& seq_dir) {
  const fs::path path = seq_dir / layout::kMetaFile;
  const ManifestFile f =
      ReadManifestFile(path, "sequence metadata (is the sequence finished?)", kSequenceMetaFormat, kDatasetFormatVersion);
  const std::string& file = f.file;
  const Json& json = f.json;
  SequenceMeta m;
  m.path = path;
  m.sha256 = f.sha256;
  m.format_version = f.format_version;
  DatasetSequence& s = m.sequence;
  s.name = JsonGet<std::string>(json, "name", file);
  s.species = JsonGet<std::string>(json, "species", file);
  s.camera_mode = JsonGet<std::string>(json, "camera_mode", file);
  s.split = JsonGet<std::string>(json, "split", file);
  for (const auto& [key, value] : {std::pair{"name", &s.name}, {"species", &s.species}, {"camera_mode", &s.camera_mode},
                                   {"split", &s.split}})
    if (value->empty()) ThrowJsonKeyError(file, key, "is empty");
  s.fps = JsonGet<double>(json, "fps", file);
  s.num_frames = JsonGet<int>(json, "num_frames", file);
  CheckFramesAndFps(s, file);
  m.width = JsonGet<int>(json, "width", file);
  m.height = JsonGet<int>(json, "height", file);
  if (m.width < 1 || m.height < 1)
    throw FormatError(file, fmt::format("image size {}x{}", m.width, m.height),
                      "width and height must be >= 1: regenerate the sequence");
  for (auto it = json.begin(); it != json.end(); ++it)
    if (!IsMetaCommonKey(it.key())) m.records[it.key()] = it.value();
  return m;
}

Json SequenceMetaJson(const SequenceMeta& meta) {
  const DatasetSequence& s = meta.sequence;
  RequireWritable(s, "meta.json");
  if (meta.width < 1 || meta.height < 1)
    throw InternalError("", fmt::format("meta.json of '{}': image size {}x{}", s.name, meta.width, meta.height));
  if (!meta.records.is_object()) throw InternalError("", fmt::format("meta.json of '{}': records are not an object", s.name));
  Json json{{"format", kSequenceMetaFormat},
            {"format_version", kDatasetFormatVersion},
            {"name", s.name},
            {"species", s.species},
            {"camera_mode", s.camera_mode},
            {"split", s.split},
            {"fps", s.fps},
            {"num_frames", s.num_frames},
            {"width", meta.width},
            {"height", meta.height}};
  for (auto it = meta.records.begin(); it != meta.records.end(); ++it) {
    if (IsMetaCommonKey(it.key()))
      throw InternalError("", fmt::format("meta.json of '{}': record \"{}\" is a common field", s.name, it.key()));
    json[it.key()] = it.value();
  }
  return json;
}

void WriteSequenceMeta(const fs::path& seq_dir, const SequenceMeta& meta) {
  WriteJson(seq_dir / layout::kMetaFile, SequenceMetaJson(meta));
}

Json SequenceFileHashes(const fs::path& seq_dir) {
  std::vector<std::string> relative;
  for (const auto& entry : fs::recursive_directory_iterator(seq_dir))
    if (entry.is_regular_file()) {
      std::string rel = fs::relative(entry.path(), seq_dir).generic_string();
      if (rel != layout::kMetaFile) relative.push_back(std::move(rel));
    }
  std::sort(relative.begin(), relative.end());
  Json files = Json::object();
  for (const auto& rel : relative) files[rel] = Sha256File(seq_dir / rel);
  return files;
}

}  // namespace paw4d::formats
