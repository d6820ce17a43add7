#include "leaderboard/board.h"

#include <algorithm>

#include <fmt/format.h>

#include "core/errors.h"
#include "core/fs.h"
#include "core/log.h"
#include "core/staged_dir.h"
#include "core/version.h"
#include "leaderboard/export.h"
#include "leaderboard/html.h"

namespace paw4d::board {
namespace {

std::vector<MetricInfo> SelectMetrics(const std::vector<MethodResult>& results, const std::vector<std::string>& names,
                                      bool all_metrics) {
  std::vector<MetricInfo> all = MergeMetrics(results);
  if (names.empty()) {
    // Default: the paper's table shape, when the files say which metrics those are.
    std::vector<MetricInfo> paper;
    for (const MetricInfo& m : all)
      if (m.paper_column) paper.push_back(m);
    return paper.empty() || all_metrics ? all : paper;
  }
  std::vector<MetricInfo> selected;
  for (const std::string& name : names) {
    auto it = std::find_if(all.begin(), all.end(), [&](const MetricInfo& m) { return m.name == name; });
    if (it == all.end()) {
      std::string known;
      for (const MetricInfo& m : all) known += (known.empty() ? "" : ", ") + m.name;
      throw UsageError("", fmt::format("--metrics: no result file has metric '{}'", name), "known: " + known);
    }
    selected.push_back(*it);
  }
  return selected;
}

// The output folder as an absolute path without a trailing separator. It is replaced as a whole
// (core/staged_dir.h), so it may not be the working directory or one that contains it.
fs::path BoardFolder(const std::string& out) {
  fs::path folder = fs::absolute(out).lexically_normal();
  if (folder.filename().empty()) folder = folder.parent_path();
  const fs::path cwd = fs::current_path().lexically_normal();
  const fs::path rel = cwd.lexically_relative(folder);
  if (!rel.empty() && *rel.begin() != "..")
    throw UsageError("--out", fmt::format("{} is the working directory or contains it", out),
                     "give a folder of its own, e.g. --out board (the board folder is replaced as a whole)");
  return folder;
}

}  // namespace

void BoardOptions::Check() const {
  if (results.empty()) throw UsageError("", "no results files given");
  if (out.empty()) throw UsageError("--out", "is required", "give the output directory");
  table.Check();
  overlays.Check();
}

std::vector<std::string> RunBoard(const BoardOptions& options) {
  options.Check();
  std::vector<MethodResult> results;
  for (const std::string& file : options.results) results.push_back(LoadResult(file));
  for (std::size_t i = 0; i < results.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (results[i].method == results[j].method)
        throw ValueError(results[i].file, fmt::format("method '{}' also in {}", results[i].method, results[j].file),
                         "give each result file a distinct method name");
  std::string note = CheckComparable(results, options.allow_mixed);
  if (!note.empty()) LogWarning("{}", note);

  TableOptions table_options = options.table;
  if (options.ablation) table_options.reference_row = 0;
  const std::vector<MetricInfo> metrics = SelectMetrics(results, options.metrics, options.all_metrics);
  const std::string base = options.ablation ? "ablation" : "leaderboard";
  const std::string title = !options.title.empty() ? options.title : options.ablation ? "Ablation" : "PAW4D leaderboard";

  Table overall = BuildTable(results, metrics, {}, table_options, title);
  overall.note = note;
  std::vector<Table> per_species, per_mode;
  for (const std::string& species : DistinctSpecies(results))
    per_species.push_back(BuildTable(results, metrics, {species, ""}, table_options, title + ": " + species));
  for (const std::string& mode : DistinctCameraModes(results))
    per_mode.push_back(BuildTable(results, metrics, {"", mode}, table_options, title + ": " + mode));

  std::string markdown = "# " + title + "\n\n" + ToMarkdown(overall) + "\n## Per species\n\n";
  for (const Table& t : per_species) markdown += ToMarkdown(t) + "\n";
  markdown += "## Per camera mode\n\n";
  for (const Table& t : per_mode) markdown += ToMarkdown(t) + "\n";
  markdown += "## Statistics\n\n" + ToMarkdownStatistics(overall);

  Json json = {{"format", kLeaderboardFormat}, {"format_version", kLeaderboardFormatVersion}, {"overall", ToJson(overall)}};
  json["per_species"] = Json::array();
  for (const Table& t : per_species) json["per_species"].push_back(ToJson(t));
  json["per_camera_mode"] = Json::array();
  for (const Table& t : per_mode) json["per_camera_mode"].push_back(ToJson(t));
  Json sources = Json::array();
  for (const MethodResult& r : results) sources.push_back({{"method", r.method}, {"file", r.file}, {"sha256", Sha256File(r.file)}});
  json["sources"] = sources;

  const fs::path out = BoardFolder(options.out);
  std::vector<std::string> written;
  // The folder appears whole or not at all (a failed overlay or a full disk leaves the previous
  // board as it was); files of an earlier board that this one does not rewrite are kept.
  WriteDirectoryAtomic(out, /*start_from_target=*/true, [&](const fs::path& staging) {
    auto write = [&](const std::string& name, const std::string& content) {
      WriteFileAtomic(staging / name, content);
      written.push_back((fs::path(options.out) / name).string());
    };
    write(base + ".md", markdown);
    write(base + ".tex", ToLatex(overall, true));
    write(base + "_table.tex", ToLatex(overall, false));
    write(base + ".csv", ToCsv(overall));
    write(base + ".json", json.dump(2) + "\n");
    if (!options.no_html) {
      std::vector<std::string> overlay_files;
      const OverlayIndex overlays = WriteOverlays(results, options.overlays, staging, &overlay_files);
      for (const std::string& file : overlay_files) written.push_back((fs::path(options.out) / fs::relative(file, staging)).string());
      write(options.ablation ? "ablation.html" : "index.html", ToHtml(results, overall, per_species, per_mode, overlays));
    }
  });
  LogInfo("{} table of {} methods over {} sequences written to {}", base, results.size(), overall.num_sequences,
          out.string());
  return written;
}

}  // namespace paw4d::board
