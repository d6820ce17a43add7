#include "dataset_gen/stats.h"

#include <algorithm>

#include "core/errors.h"
#include "core/fs.h"
#include "formats/dataset.h"
#include "dataset_gen/plan.h"

namespace paw4d::gen {
namespace {

std::string Capitalise(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  for (auto& c : s)
    if (c == '_') c = ' ';
  return s;
}

void Add(GroupStats& g, const std::string& animation, const std::string& texture, int frames, double fps) {
  g.animations.insert(animation);
  g.textures.insert(texture);
  ++g.videos;
  g.frames += frames;
  g.duration_s += frames / fps;
}

Json GroupJson(const GroupStats& g) {
  return Json{{"animations", g.animations.size()},
              {"textures", g.textures.size()},
              {"videos", g.videos},
              {"frames", g.frames},
              {"duration_s", g.duration_s}};
}

std::string LatexEscape(std::string s) {
  std::string out;
  for (char c : s) {
    if (c == '_' || c == '&' || c == '%' || c == '#') out += '\\';
    out += c;
  }
  return out;
}

// One row of the asset table both exports show: a label, one cell per species (in
// DatasetStats::species order) and the total. Markdown adds the duration row; LaTeX does not.
struct AssetRow {
  std::string label;
  std::vector<std::string> cells;
  std::string total;
};

std::vector<AssetRow> AssetRows(const DatasetStats& st, bool with_duration) {
  std::vector<AssetRow> rows;
  auto add = [&](const std::string& label, auto value, const std::string& total) {
    AssetRow r{label, {}, total};
    for (const auto& name : st.species) r.cells.push_back(value(st.per_species.at(name)));
    rows.push_back(std::move(r));
  };
  add("Animations", [](const GroupStats& g) { return std::to_string(g.animations.size()); },
      std::to_string(st.total.animations.size()));
  add("Textures", [](const GroupStats& g) { return std::to_string(g.textures.size()); },
      std::to_string(st.texture_variants_total));
  if (!st.textures_available.empty()) {
    int total = 0;
    for (const auto& [name, set] : st.textures_available) total += static_cast<int>(set.size());
    AssetRow r{"Textures available", {}, std::to_string(total)};
    for (const auto& name : st.species)
      r.cells.push_back(std::to_string(st.textures_available.count(name) ? st.textures_available.at(name).size() : 0));
    rows.push_back(std::move(r));
  }
  add("Videos", [](const GroupStats& g) { return std::to_string(g.videos); }, std::to_string(st.total.videos));
  add("Frames", [](const GroupStats& g) { return std::to_string(g.frames); }, std::to_string(st.total.frames));
  if (with_duration)
    add("Duration (s)", [](const GroupStats& g) { return fmt::format("{:.1f}", g.duration_s); },
        fmt::format("{:.1f}", st.total.duration_s));
  return rows;
}

}  // namespace

Json DatasetStats::ToJson() const {
  Json j{{"total", GroupJson(total)}, {"texture_variants_total", texture_variants_total}};
  Json s = Json::object(), m = Json::object(), p = Json::object();
  for (const auto& name : species) s[name] = GroupJson(per_species.at(name));
  for (const auto& [k, g] : per_camera_mode) m[k] = GroupJson(g);
  for (const auto& [k, g] : per_split) p[k] = GroupJson(g);
  j["per_species"] = s;
  j["per_camera_mode"] = m;
  j["per_split"] = p;
  Json available = Json::object();
  for (const auto& [name, set] : textures_available) available[name] = set.size();
  j["texture_variants_available"] = available;
  return j;
}

DatasetStats ComputeStats(const fs::path& dataset) {
  const formats::DatasetManifest manifest = formats::ReadDatasetManifest(dataset);
  DatasetStats stats;
  std::set<std::string> species_textures;
  for (const formats::DatasetSequence& s : manifest.sequences) {
    const formats::SequenceMeta meta = formats::ReadSequenceMeta(ResolveInside(dataset, s.name));
    const std::string f = meta.path.string();
    const std::string& species = meta.sequence.species;
    const std::string& mode = meta.sequence.camera_mode;
    const std::string& split = meta.sequence.split;
    const Json source = JsonGet<Json>(meta.records, "source", f);
    std::string animation = JsonGet<std::string>(source, "name", f);
    const Json texture_meta = JsonGet<Json>(meta.records, "texture", f);
    std::string texture = JsonGet<std::string>(texture_meta, "name", f);
    if (texture_meta.value("source", std::string()) == "appearance")  // variants belong to an identity
      texture = JsonGet<std::string>(source, "object_id", f) + "/" + texture;
    const int frames = meta.sequence.num_frames;
    const double fps = meta.sequence.fps;
    Add(stats.per_species[species], animation, texture, frames, fps);
    Add(stats.per_camera_mode[mode], animation, texture, frames, fps);
    Add(stats.per_split[split], animation, texture, frames, fps);
    Add(stats.total, animation, species + "/" + texture, frames, fps);
    species_textures.insert(species + "/" + texture);
  }
  stats.texture_variants_total = static_cast<int>(species_textures.size());
  if (fs::exists(dataset / "plan.json")) {
    const Plan plan = ReadPlan(dataset / "plan.json");
    for (const auto& source : plan.sources) {
      if (!source.included) continue;
      auto& available = stats.textures_available[source.species];
      auto variants = plan.appearance.find(source.object_id);
      if (variants != plan.appearance.end()) {
        for (const auto& v : variants->second) available.insert(source.object_id + "/" + v.name);
      } else if (const SpeciesEntry* e = plan.species_table.Find(source.species)) {
        for (const auto& t : e->textures) available.insert(t.name);
      }
    }
  }
  for (const char* s : {"dog", "fox", "puma", "bear"})
    if (stats.per_species.count(s)) stats.species.push_back(s);
  for (const auto& [name, g] : stats.per_species)
    if (std::find(stats.species.begin(), stats.species.end(), name) == stats.species.end()) stats.species.push_back(name);
  return stats;
}

std::string StatsMarkdown(const DatasetStats& st) {
  std::string s = "| Asset |";
  std::string sep = "|---|";
  for (const auto& name : st.species) {
    s += " " + Capitalise(name) + " |";
    sep += "---:|";
  }
  s += " Total |\n" + sep + "---:|\n";
  for (const AssetRow& r : AssetRows(st, /*with_duration=*/true)) {
    s += "| " + r.label + " |";
    for (const auto& cell : r.cells) s += " " + cell + " |";
    s += " **" + r.total + "** |\n";
  }
  s += "\n| Camera mode | Videos | Frames | Duration (s) |\n|---|---:|---:|---:|\n";
  for (const auto& [mode, g] : st.per_camera_mode)
    s += fmt::format("| {} | {} | {} | {:.1f} |\n", mode, g.videos, g.frames, g.duration_s);
  s += "\n| Split | Videos | Frames |\n|---|---:|---:|\n";
  for (const auto& [split, g] : st.per_split) s += fmt::format("| {} | {} | {} |\n", split, g.videos, g.frames);
  return s;
}

std::string StatsLatex(const DatasetStats& st) {
  std::string cols(st.species.size() + 1, 'c');
  std::string s = "\\begin{table}[t]\n\\centering\n\\small\n\\setlength{\\tabcolsep}{6pt}\n\\begin{tabular}{l" + cols +
                  "}\n\\toprule\n";
  s += fmt::format("& \\multicolumn{{{}}}{{c}}{{Species}} \\\\\n\\cmidrule(lr){{2-{}}}\nAsset", st.species.size() + 1,
                   st.species.size() + 2);
  for (const auto& name : st.species) s += " & " + LatexEscape(Capitalise(name));
  s += " & Total \\\\\n\\midrule\n";
  for (const AssetRow& r : AssetRows(st, /*with_duration=*/false)) {
    s += r.label;
    for (const auto& cell : r.cells) s += " & " + cell;
    s += " & \\textbf{" + r.total + "} \\\\\n";
  }
  s += "\\bottomrule\n\\end{tabular}\n";
  std::string modes;
  for (const auto& [mode, g] : st.per_camera_mode) modes += fmt::format("{}{} {}", modes.empty() ? "" : ", ", g.videos, mode);
  s += "\\caption{Statistics of the animal assets of the generated PAW4D dataset: animation sequences, texture "
       "variants, videos (" + modes + ") and frames.}\n\\label{tab:paw4d_stats}\n\\end{table}\n";
  return s;
}

}  // namespace paw4d::gen
