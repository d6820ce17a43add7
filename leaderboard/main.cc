// paw4d-board: leaderboard tables (Markdown, LaTeX, CSV, JSON, HTML) from paw4d-eval results.
#include <vector>

#include "core/cli.h"
#include "core/errors.h"
#include "core/log.h"
#include "leaderboard/board.h"

int main(int argc, char** argv) {
  paw4d::board::BoardOptions options;
  return paw4d::RunTool(
      {"paw4d-board", "Leaderboard tables and a static HTML page from paw4d-eval result files.", false}, argc, argv,
      [&](CLI::App& app) {
        app.add_option("results", options.results, "paw4d-eval results.json files, one per method (row order)")
            ->required()
            ->check(CLI::ExistingFile);
        app.add_option("--out", options.out, "Output directory (created)")->required();
        app.add_option("--title", options.title, "Table title");
        app.add_flag("--ablation", options.ablation,
                     "Ablation table: rows keep file order, the first file is the full method and paired tests "
                     "compare every row with it; files are written as ablation.*");
        app.add_flag("--allow-mixed", options.allow_mixed,
                     "Allow results of different protocol major versions or datasets in one table (marked as mixed)");
        app.add_option("--confidence", options.table.confidence, "Bootstrap interval level")->check(CLI::Range(0.5, 0.999));
        app.add_option("--bootstrap", options.table.bootstrap_resamples, "Bootstrap resamples")
            ->check(CLI::Range(100, 1000000));
        app.add_option("--alpha", options.table.alpha, "Significance level of the paired test (dagger marker)")
            ->check(CLI::Range(0.0001, 0.5));
        app.add_option("--seed", options.table.seed, "Seed of the bootstrap and permutation samples");
        app.add_option("--metrics", options.metrics, "Only these metrics (names as in results.json), in this order");
        app.add_flag("--all-metrics", options.all_metrics,
                     "Every metric of the files (default: the paper's table columns when the files mark them)");
        app.add_flag("--no-html", options.no_html, "Do not write the HTML page");
        app.callback([&]() { paw4d::board::RunBoard(options); });
      });
}
