// paw4d-eval check --pred DIR [--gt DATASET] [--split S]: validates a prediction directory
// (docs/formats/prediction.md); prints every problem and exits 1 if there is any.
#include <memory>

#include <fmt/core.h>

#include "core/errors.h"
#include "eval/commands.h"
#include "formats/prediction.h"

namespace paw4d::eval {

void AddCheckCommand(CLI::App& app) {
  struct Options {
    std::string pred, gt, split = "eval";
  };
  auto c = std::make_shared<Options>();
  auto* check = app.add_subcommand("check", "Validate a prediction directory (docs/formats/prediction.md)");
  check->add_option("--pred", c->pred, "Prediction directory")->required();
  check->add_option("--gt", c->gt,
                    "Dataset directory to check frame counts, image sizes and the split's sequences against");
  check->add_option("--split", c->split, "With --gt: the split whose every sequence must be present (eval | ablation | all)")
      ->capture_default_str();
  check->callback([c] {
    const formats::Split split = formats::ParseSplit(c->split);
    const auto problems = formats::CheckPrediction(c->pred, c->gt.empty() ? std::nullopt : std::optional<fs::path>(c->gt), split);
    for (const auto& p : problems) fmt::print("{}\n", p);
    if (!problems.empty())
      throw FormatError(c->pred, fmt::format("{} problem(s) found (listed above)", problems.size()),
                        "see docs/formats/prediction.md");
    fmt::print("{}: valid paw4d.prediction directory\n", c->pred);
  });
}

}  // namespace paw4d::eval
