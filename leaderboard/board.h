#pragma once
// The paw4d-board command as a function, so tests can call it.
#include <string>
#include <vector>

#include "leaderboard/overlay.h"
#include "leaderboard/table.h"

namespace paw4d::board {

struct BoardOptions {
  std::vector<std::string> results;  // results.json files (row order)
  std::string out;                   // output directory
  std::string title;                 // default: "PAW4D leaderboard" / "Ablation"
  bool ablation = false;
  bool allow_mixed = false;
  bool no_html = false;
  bool all_metrics = false;          // every metric, not only the paper's columns
  std::vector<std::string> metrics;  // subset and order of metric names (empty = all)
  TableOptions table;
  OverlayOptions overlays;           // overlay frames of the HTML drill-down (not with no_html)
  void Check() const;                // UsageError naming the option (also the table's and overlays')
};

// Writes <out>/{leaderboard|ablation}.{md,tex,csv,json}, <name>_table.tex (the tabular alone)
// and index.html / ablation.html (unless no_html) with its overlay thumbnails under
// <out>/overlays/ (leaderboard/overlay.h). Returns the files written.
std::vector<std::string> RunBoard(const BoardOptions& options);

}  // namespace paw4d::board
