#pragma once
// A static HTML leaderboard (no network needed to view it; the only files it links are the
// overlay thumbnails under overlays/ next to it, by relative paths): the data is
// embedded as JSON and rendered by inline JavaScript into a sortable table (click a header, or
// open page.html#sort=<metric>), per-species bar charts (SVG), and a per-sequence drill-down
// with every method's values and, when the results carry them, top-view trajectory plots (GT vs
// prediction) and overlay frames (GT frame, GT mask contour, predicted silhouette contour).
// Open page.html#open=<sequence> to show one sequence's drill-down expanded.
#include <string>
#include <vector>

#include "leaderboard/overlay.h"
#include "leaderboard/results.h"
#include "leaderboard/table.h"

namespace paw4d::board {

std::string ToHtml(const std::vector<MethodResult>& results, const Table& overall,
                   const std::vector<Table>& per_species, const std::vector<Table>& per_camera_mode,
                   const OverlayIndex& overlays = {});

}  // namespace paw4d::board
