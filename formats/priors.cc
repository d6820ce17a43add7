#include "formats/priors.h"

#include <set>

#include "core/errors.h"
#include "core/limits.h"
#include "core/version.h"
#include "formats/dataset_layout.h"
#include "formats/manifest_file.h"

namespace paw4d::formats {

namespace {

// The sizes of a sequence entry, in the order they are written.
constexpr const char* kSizeKeys[] = {"num_frames", "image_width", "image_height"};

bool IsSequenceKey(const std::string& key) {
  for (const char* k : kSizeKeys)
    if (key == k) return true;
  return key == "priors";
}

bool IsManifestKey(const std::string& key) {
  return key == "format" || key == "format_version" || key == "tool" || key == "options" || key == "sequences";
}

int* SizeField(PriorsSequence& s, const std::string& key) {
  if (key == "num_frames") return &s.num_frames;
  if (key == "image_width") return &s.image_width;
  return &s.image_height;
}
int SizeOf(const PriorsSequence& s, const std::string& key) {
  if (key == "num_frames") return s.num_frames;
  if (key == "image_width") return s.image_width;
  return s.image_height;
}

PriorsSequence ReadSequence(const std::string& name, const Json& json, const std::string& file) {
  const std::string where = "sequences." + name;
  if (!json.is_object()) ThrowJsonKeyError(file, where, "must be an object");
  PriorsSequence s;
  s.name = name;
  for (const char* key : kSizeKeys) {
    if (!json.contains(key)) continue;
    const int value = JsonGet<int>(json, key, file);
    if (value < 1) ThrowJsonKeyError(file, where + "." + key, fmt::format("is {}, must be >= 1", value));
    *SizeField(s, key) = value;
  }
  if (s.num_frames > 0)
    CheckCeiling(Ceiling::kFrames, static_cast<uint64_t>(s.num_frames), file,
                 fmt::format("priors of sequence '{}' frame count", name), "frames");
  if (json.contains("priors")) {
    s.priors = json["priors"];
    if (!s.priors.is_object()) ThrowJsonKeyError(file, where + ".priors", "must be an object (kind -> entry)");
    for (auto it = s.priors.begin(); it != s.priors.end(); ++it)
      if (!it->is_object()) ThrowJsonKeyError(file, where + ".priors." + it.key(), "must be an object");
  }
  for (auto it = json.begin(); it != json.end(); ++it)
    if (!IsSequenceKey(it.key())) s.records[it.key()] = it.value();
  return s;
}

}  // namespace

const PriorsSequence* PriorsManifest::Find(const std::string& name) const {
  for (const auto& s : sequences)
    if (s.name == name) return &s;
  return nullptr;
}

PriorsSequence& PriorsManifest::FindOrAdd(const std::string& name) {
  for (auto& s : sequences)
    if (s.name == name) return s;
  sequences.push_back(PriorsSequence{});
  sequences.back().name = name;
  return sequences.back();
}

PriorsManifest ReadPriorsManifest(const fs::path& priors_dir) {
  RequireDirectory(priors_dir, "priors directory");
  const ManifestFile f = ReadManifestFile(priors_dir / layout::kManifestFile,
                                          "priors manifest (is PRIORS a priors directory?)", kPriorsFormat,
                                          kPriorsFormatVersion);
  const std::string& file = f.file;
  const Json& json = f.json;
  PriorsManifest m;
  m.root = priors_dir;
  m.sha256 = f.sha256;
  m.format_version = f.format_version;
  m.tool = json.value("tool", Json::object());
  m.options = json.value("options", Json::object());
  const Json sequences = JsonGet<Json>(json, "sequences", file);
  if (!sequences.is_object()) ThrowJsonKeyError(file, "sequences", "must be an object (sequence name -> entry)");
  for (auto it = sequences.begin(); it != sequences.end(); ++it)
    m.sequences.push_back(ReadSequence(it.key(), *it, file));
  for (auto it = json.begin(); it != json.end(); ++it)
    if (!IsManifestKey(it.key())) m.records[it.key()] = it.value();
  return m;
}

Json PriorEntry(Json entry, std::string_view tool, const Json& options) {
  entry["tool"] = MakeManifest(kPriorsFormat, kPriorsFormatVersion, tool)["tool"];
  entry["options"] = options;
  return entry;
}

Json PriorsManifestJson(const PriorsManifest& manifest, std::string_view tool, const Json& options) {
  const std::string version = manifest.format_version.empty() ? kPriorsFormatVersion : manifest.format_version;
  Json json = MakeManifest(kPriorsFormat, version, tool, options);
  for (auto it = manifest.records.begin(); it != manifest.records.end(); ++it) {
    if (IsManifestKey(it.key()))
      throw InternalError("", fmt::format("priors manifest: record \"{}\" is a manifest field", it.key()));
    json[it.key()] = it.value();
  }
  Json sequences = Json::object();
  std::set<std::string> names;
  for (const PriorsSequence& s : manifest.sequences) {
    if (s.name.empty() || !names.insert(s.name).second || !s.priors.is_object() || !s.records.is_object())
      throw InternalError("", fmt::format("priors manifest: sequence '{}' is unnamed, repeated or malformed", s.name));
    Json entry = Json::object();
    for (const char* key : kSizeKeys) {
      const int value = SizeOf(s, key);
      if (value < 0) throw InternalError("", fmt::format("priors manifest: sequence '{}' has {} {}", s.name, key, value));
      if (value > 0) entry[key] = value;
    }
    for (auto it = s.records.begin(); it != s.records.end(); ++it) {
      if (IsSequenceKey(it.key()))
        throw InternalError("", fmt::format("priors manifest: record \"{}\" of '{}' is a sequence field", it.key(), s.name));
      entry[it.key()] = it.value();
    }
    entry["priors"] = s.priors;
    sequences[s.name] = entry;
  }
  json["sequences"] = sequences;
  return json;
}

void WritePriorsManifest(const fs::path& dir, const PriorsManifest& manifest, std::string_view tool,
                         const Json& options) {
  WriteJson(dir / layout::kManifestFile, PriorsManifestJson(manifest, tool, options));
}

}  // namespace paw4d::formats
