#pragma once
// A static, self-contained HTML leaderboard (no network needed to view it): the data is
// embedded as JSON and rendered by inline JavaScript into a sortable table (click a header, or
// open page.html#sort=<metric>), per-species bar charts (SVG), and a per-sequence drill-down
// with every method's values and, when the results carry them, top-view trajectory plots (GT vs
// prediction).
#include <string>
#include <vector>

#include "leaderboard/results.h"
#include "leaderboard/table.h"

namespace paw4d::board {

std::string ToHtml(const std::vector<MethodResult>& results, const Table& overall,
                   const std::vector<Table>& per_species, const std::vector<Table>& per_camera_mode);

}  // namespace paw4d::board
