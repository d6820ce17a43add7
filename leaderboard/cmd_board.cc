// paw4d-board RESULTS... --out DIR (docs/leaderboard.md): options, checks and the call of RunBoard.
#include <memory>
#include <string>
#include <vector>

#include "cli/cli.h"
#include "core/errors.h"
#include "leaderboard/board.h"
#include "leaderboard/commands.h"

namespace paw4d::board {

void AddBoardCommand(CLI::App& app) {
  auto options = std::make_shared<BoardOptions>();
  auto predictions = std::make_shared<std::vector<std::string>>();  // --pred NAME=DIR
  auto overlay_format = std::make_shared<std::string>(OverlayFormatName(options->overlays.format));
  app.add_option("results", options->results, "paw4d-eval results.json files, one per method (row order)")
      ->required()
      ->check(CLI::ExistingFile);
  app.add_option("--out", options->out, "Output directory (created; replaced as a whole when the board is complete, so a failed run leaves the previous board as it was; files of an earlier board that this run does not rewrite are kept; not the working directory or a folder above it)")->required();
  app.add_option("--title", options->title, "Table title");
  app.add_flag("--ablation", options->ablation,
               "Ablation table: rows keep file order, the first file is the full method and paired tests "
               "compare every row with it; files are written as ablation.*");
  app.add_flag("--allow-mixed", options->allow_mixed,
               "Allow results of different protocol major versions or datasets in one table (marked as mixed)");
  app.add_option("--confidence", options->table.confidence, "Bootstrap interval level")->check(CLI::Range(0.5, 0.999));
  app.add_option("--bootstrap", options->table.bootstrap_resamples, "Bootstrap resamples")
      ->check(CLI::Range(100, 1000000));
  app.add_option("--alpha", options->table.alpha, "Significance level of the paired test (dagger marker)")
      ->check(CLI::Range(0.0001, 0.5));
  app.add_option("--seed", options->table.seed, "Seed of the bootstrap and permutation samples");
  AddListOption(&app, "--metrics", &options->metrics, "Only these metrics (names as in results.json), in this order");
  app.add_flag("--all-metrics", options->all_metrics,
               "Every metric of the files (default: the paper's table columns when the files mark them)");
  app.add_flag("--no-html", options->no_html, "Do not write the HTML page (nor its overlay frames)");
  auto* overlays =
      app.add_option("--overlays", options->overlays.frames,
                     "Overlay frames per sequence and method in the HTML drill-down, evenly spaced (count; "
                     "0 = none). GT frame with the GT mask contour (green) and the predicted silhouette "
                     "contour (magenta), written to OUT/overlays/. Needs the dataset and prediction "
                     "directories recorded in the results (or --dataset / --pred); when they are missing the "
                     "page has no overlays and one warning says why, unless --overlays, --dataset or --pred "
                     "was given, which makes it an error")
          ->check(CLI::Range(0, 1000));
  app.add_option("--overlay-width", options->overlays.max_width,
                 "Overlay thumbnail width cap (pixels; smaller frames keep their size)")
      ->check(CLI::Range(16, 8192));
  app.add_option("--overlay-format", *overlay_format, "Overlay thumbnail format: jpg (quality 90) | png")
      ->check(CLI::IsMember({"jpg", "png"}));
  auto* dataset = app.add_option("--dataset", options->overlays.dataset,
                                 "Dataset directory for the overlays (default: dataset.path of each results file)");
  auto* pred = AddListOption(&app, "--pred", predictions.get(),
                             "Prediction directory of one method for the overlays, as NAME=DIR (repeatable; "
                             "default: prediction.path of its results file)",
                             /*split_commas=*/false);
  app.callback([options, predictions, overlays, dataset, pred, overlay_format]() {
    options->overlays.format = ParseOverlayFormat(*overlay_format);
    for (const std::string& p : *predictions) {
      const auto eq = p.find('=');
      if (eq == std::string::npos || eq == 0 || eq + 1 == p.size())
        throw UsageError("", "--pred '" + p + "' is not NAME=DIR", "e.g. --pred orma=runs/orma");
      options->overlays.predictions[p.substr(0, eq)] = p.substr(eq + 1);
    }
    options->overlays.required = overlays->count() > 0 || dataset->count() > 0 || pred->count() > 0;
    RunBoard(*options);
  });
}

}  // namespace paw4d::board
