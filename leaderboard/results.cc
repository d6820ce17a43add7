#include "leaderboard/results.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/version.h"

namespace paw4d::board {
namespace {

MetricInfo ParseMetric(const Json& j, const std::string& file) {
  MetricInfo m;
  m.name = JsonGet<std::string>(j, "name", file);
  // paw4d-eval names the paper's table column in "column" (null for extra metrics).
  if (j.contains("column") && j["column"].is_string()) {
    m.label = j["column"].get<std::string>();
    m.paper_column = true;
  } else {
    m.label = j.contains("label") ? JsonGet<std::string>(j, "label", file) : m.name;
  }
  std::string direction = JsonGet<std::string>(j, "direction", file);
  if (direction != "higher" && direction != "lower")
    throw FormatError(file, fmt::format("metric '{}': direction must be 'higher' or 'lower', got '{}'", m.name, direction));
  m.higher_is_better = direction == "higher";
  m.unit = j.contains("unit") ? JsonGet<std::string>(j, "unit", file) : "";
  m.group = j.contains("group") ? JsonGet<std::string>(j, "group", file) : "Other";
  return m;
}

SequenceResult ParseSequence(const Json& j, const std::string& file) {
  SequenceResult s;
  s.name = JsonGet<std::string>(j, "name", file);
  s.species = j.value("species", std::string("unknown"));
  s.camera_mode = j.value("camera_mode", std::string("unknown"));
  s.num_frames = j.value("num_frames", 0);
  // paw4d-eval writes {"fraction": f, ...}; a bare number is accepted too.
  if (j.contains("coverage")) {
    const Json& c = j["coverage"];
    if (c.is_number()) s.coverage = c.get<double>();
    else if (c.is_object() && c.contains("fraction") && c["fraction"].is_number()) s.coverage = c["fraction"].get<double>();
    else throw FormatError(file, fmt::format("sequence '{}': 'coverage' must be a number or an object with 'fraction'", s.name));
  }
  const Json& metrics = j.contains("metrics") ? j["metrics"] : Json::object();
  if (!metrics.is_object()) throw FormatError(file, fmt::format("sequence '{}': 'metrics' must be an object", s.name));
  for (auto it = metrics.begin(); it != metrics.end(); ++it) {
    if (it.value().is_null()) continue;  // not computed for this sequence
    if (!it.value().is_number())
      throw FormatError(file, fmt::format("sequence '{}': metric '{}' is not a number", s.name, it.key()));
    double v = it.value().get<double>();
    if (!std::isfinite(v))
      throw FormatError(file, fmt::format("sequence '{}': metric '{}' is not finite", s.name, it.key()));
    s.metrics[it.key()] = v;
  }
  for (const char* key : {"trajectory", "per_frame"})
    if (j.contains(key)) s.extra[key] = j[key];
  return s;
}

}  // namespace

std::string AlignmentLabel(const Json& j) {
  auto frame_label = [](const std::string& a) -> std::string {
    if (a == "icp") return "ICP/frame";
    if (a == "se3") return "SE(3)/frame";
    if (a == "sim3") return "Sim(3)/frame";
    return "";
  };
  std::vector<std::string> parts;
  const Json* summary = j.contains("summary") && j["summary"].is_object() ? &j["summary"] : nullptr;
  if (summary && summary->contains("alignment") && (*summary)["alignment"].is_object()) {
    const Json& a = (*summary)["alignment"];
    if (a.contains("world") && a["world"].is_object()) {
      std::vector<std::string> modes;
      for (const auto& [mode, n] : a["world"].items())
        if (mode != "none" && n.is_number_integer()) modes.push_back(a["world"].size() > 1 ? fmt::format("{} {}", mode, n.get<int>()) : mode);
      if (!modes.empty()) parts.push_back("Sim(3)/seq: " + fmt::format("{}", fmt::join(modes, ", ")));
    }
    if (a.contains("frame") && a["frame"].is_object())
      for (const auto& [mode, n] : a["frame"].items())
        if (const std::string l = frame_label(mode); !l.empty()) parts.push_back(l);
  } else if (j.contains("options") && j["options"].is_object() && j["options"].contains("align") &&
             j["options"]["align"].is_string()) {
    const std::string l = frame_label(j["options"]["align"].get<std::string>());
    parts.push_back(l.empty() ? "none" : l);
  } else {
    return "";
  }
  return parts.empty() ? "none" : fmt::format("{}", fmt::join(parts, " + "));
}

MethodResult LoadResult(const fs::path& path) {
  const std::string file = path.string();
  Json j = ReadManifest(path, kResultsFormat, kResultsFormatVersion);
  MethodResult r;
  r.file = file;
  r.method = JsonGet<std::string>(j, "method", file);
  r.protocol_version = JsonGet<std::string>(j, "protocol_version", file);
  ParseSemVer(r.protocol_version, file);
  // Optional string fields of the "dataset" / "prediction" objects ("" when absent or not a string).
  auto text = [&](const char* object, const char* key) {
    if (!j.contains(object) || !j[object].is_object() || !j[object].contains(key) || !j[object][key].is_string())
      return std::string();
    return j[object][key].get<std::string>();
  };
  r.dataset_id = text("dataset", "manifest_sha256");
  r.dataset_path = text("dataset", "path");
  r.prediction_id = text("prediction", "manifest_sha256");
  r.prediction_path = text("prediction", "path");
  const Json& metrics = j.contains("metrics") ? j["metrics"] : Json();
  if (!metrics.is_array() || metrics.empty()) throw FormatError(file, "'metrics' must be a non-empty array");
  for (const Json& m : metrics) r.metrics.push_back(ParseMetric(m, file));
  const Json& sequences = j.contains("sequences") ? j["sequences"] : Json();
  if (!sequences.is_array()) throw FormatError(file, "'sequences' must be an array");
  for (const Json& s : sequences) r.sequences.push_back(ParseSequence(s, file));
  r.alignment = AlignmentLabel(j);
  return r;
}

std::string CheckComparable(const std::vector<MethodResult>& results, bool allow_mixed) {
  if (results.empty()) return "";
  const MethodResult& first = results.front();
  std::vector<std::string> notes;
  for (const MethodResult& r : results) {
    int major_a = ParseSemVer(first.protocol_version, first.file).major;
    int major_b = ParseSemVer(r.protocol_version, r.file).major;
    if (major_a != major_b) {
      std::string problem = fmt::format("protocol version {} differs from {} in {}", r.protocol_version,
                                        first.protocol_version, first.file);
      if (!allow_mixed) throw ValueError(r.file, problem, "re-evaluate with one toolkit version, or pass --allow-mixed");
      notes.push_back(fmt::format("{}: {}", r.method, problem));
    }
    if (r.dataset_id != first.dataset_id) {
      std::string problem = fmt::format("dataset {} differs from {} in {}", r.dataset_id.substr(0, 12),
                                        first.dataset_id.substr(0, 12), first.file);
      if (!allow_mixed) throw ValueError(r.file, problem, "compare results on the same dataset, or pass --allow-mixed");
      notes.push_back(fmt::format("{}: {}", r.method, problem));
    }
  }
  if (notes.empty()) return "";
  std::string note = "MIXED RESULTS (--allow-mixed): ";
  for (size_t i = 0; i < notes.size(); ++i) note += (i ? "; " : "") + notes[i];
  return note;
}

std::vector<MetricInfo> MergeMetrics(const std::vector<MethodResult>& results) {
  std::vector<MetricInfo> merged;
  std::vector<std::string> groups = {"2D Appearance", "3D Geometry", "Trajectory", "3D Pose"};
  for (const MethodResult& r : results)
    for (const MetricInfo& m : r.metrics) {
      if (std::none_of(merged.begin(), merged.end(), [&](const MetricInfo& x) { return x.name == m.name; }))
        merged.push_back(m);
      if (std::find(groups.begin(), groups.end(), m.group) == groups.end()) groups.push_back(m.group);
    }
  std::stable_sort(merged.begin(), merged.end(), [&](const MetricInfo& a, const MetricInfo& b) {
    return std::find(groups.begin(), groups.end(), a.group) < std::find(groups.begin(), groups.end(), b.group);
  });
  return merged;
}

}  // namespace paw4d::board
