// paw4d-gen stats: the paper's dataset statistics table in Markdown and LaTeX.
#include <memory>

#include <fmt/core.h>

#include "core/fs.h"
#include "dataset_gen/commands.h"
#include "dataset_gen/stats.h"

namespace paw4d::gen {

void AddStatsCommand(CLI::App& app) {
  auto dataset = std::make_shared<std::string>();
  auto md = std::make_shared<std::string>();
  auto tex = std::make_shared<std::string>();
  auto json = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "stats", "Dataset statistics: species x animations and texture variants, totals, videos/frames/durations per "
               "camera mode and split (Markdown on stdout, optional LaTeX/JSON files)");
  cmd->add_option("dataset", *dataset, "Dataset folder (with manifest.json)")->required();
  cmd->add_option("--markdown", *md, "Also write the Markdown tables to this file")->default_str("none");
  cmd->add_option("--latex", *tex, "Write the LaTeX (booktabs) table to this file; '-' prints only it to stdout (no Markdown)")
      ->default_str("none");
  cmd->add_option("--json", *json, "Write the statistics as JSON to this file")->default_str("none");
  cmd->callback([dataset, md, tex, json]() {
    DatasetStats s = ComputeStats(*dataset);
    std::string text = StatsMarkdown(s);
    // stdout carries exactly one format: the LaTeX table with --latex -, else the Markdown.
    if (*tex == "-")
      fmt::print("{}", StatsLatex(s));
    else
      fmt::print("{}", text);
    if (!md->empty()) WriteFileAtomic(*md, text);
    if (!tex->empty() && *tex != "-")
      WriteFileAtomic(*tex, StatsLatex(s));
    if (!json->empty()) WriteJson(*json, s.ToJson());
  });
}

}  // namespace paw4d::gen
