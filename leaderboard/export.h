#pragma once
// Table exporters. Every exporter prints the same model (table.h) in the paper's shape:
// grouped headers, ↑/↓ per metric, best in bold, second underlined, "–" where a method has no
// value, coverage next to the method name when below 100%, and a dagger (†) on values that a
// paired test cannot tell apart from the best at the table's significance level.
#include <string>
#include <vector>

#include "leaderboard/table.h"

namespace paw4d::board {

std::string ToMarkdown(const Table& table);
// Markdown table of mean, 95% interval and p vs best per cell.
std::string ToMarkdownStatistics(const Table& table);
// A booktabs tabular (needs \usepackage{booktabs}); `standalone` wraps it in a document that
// compiles as is with pdflatex.
std::string ToLatex(const Table& table, bool standalone);
// One row per method: method, coverage, then for each metric value, ci_low, ci_high, p_vs_best.
std::string ToCsv(const Table& table);
Json ToJson(const Table& table);

// "IoU ↑" / "Chamfer (m) ↓".
std::string MetricHeader(const MetricInfo& metric, bool latex);
// "0.912" with the column's decimals, or "–" (Markdown/HTML) / "--" (LaTeX) when absent.
std::string FormatValue(const Table& table, std::size_t column, const Cell& cell, bool latex);
// "orma (cov 83%)" when coverage < 100%.
std::string MethodLabel(const Row& row);
bool NotDifferentFromBest(const Table& table, const Cell& cell);

}  // namespace paw4d::board
