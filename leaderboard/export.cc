#include "leaderboard/export.h"

#include <cmath>

#include <fmt/format.h>

namespace paw4d::board {
namespace {

// Consecutive runs of columns sharing a group: (group, first column, count).
struct GroupSpan {
  std::string group;
  std::size_t first, count;
};
std::vector<GroupSpan> GroupSpans(const Table& table) {
  std::vector<GroupSpan> spans;
  for (std::size_t c = 0; c < table.metrics.size(); ++c) {
    if (spans.empty() || spans.back().group != table.metrics[c].group)
      spans.push_back({table.metrics[c].group, c, 0});
    ++spans.back().count;
  }
  return spans;
}

std::string LatexEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '_': case '%': case '&': case '#': case '$': case '{': case '}':
        out += '\\';
        out += c;
        break;
      case '~': out += "\\textasciitilde{}"; break;
      case '^': out += "\\textasciicircum{}"; break;
      case '\\': out += "\\textbackslash{}"; break;
      default: out += c;
    }
  }
  return out;
}

std::string MarkdownEscape(const std::string& text) {
  std::string out;
  for (char c : text) {
    if (c == '|' || c == '*' || c == '_') out += '\\';
    out += c;
  }
  return out;
}

std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string out = "\"";
  for (char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

std::string Footnote(const Table& table, bool latex) {
  double alpha = table.options.alpha;
  auto escape = [&](const std::string& text) { return latex ? LatexEscape(text) : text; };
  std::string text = escape(fmt::format("{} ({} sequences). Sequence-weighted means. Best in bold, second underlined; ",
                                        table.subset, table.num_sequences));
  text += latex ? "$^\\dagger$" : "†";
  text += escape(fmt::format(
      " = not significantly different from the {} (paired sign-flip permutation test over shared sequences, "
      "p >= {}).",
      table.options.reference_row >= 0 ? "first row" : "best", alpha));
  if (!table.note.empty()) text += " " + escape(table.note);
  return text;
}

}  // namespace

std::string MetricHeader(const MetricInfo& m, bool latex) {
  std::string unit = m.unit.empty() ? "" : " (" + m.unit + ")";
  if (latex) return LatexEscape(m.label + unit) + (m.higher_is_better ? " $\\uparrow$" : " $\\downarrow$");
  return m.label + unit + (m.higher_is_better ? " ↑" : " ↓");
}

bool NotDifferentFromBest(const Table& table, const Cell& cell) {
  double alpha = table.options.alpha;
  return std::isfinite(cell.p_vs_best) && cell.p_vs_best >= alpha;
}

std::string FormatValue(const Table& table, std::size_t column, const Cell& cell, bool latex) {
  if (!cell.value) return latex ? "--" : "–";
  return fmt::format("{:.{}f}", *cell.value, DecimalsFor(table, column));
}

std::string MethodLabel(const Row& row) {
  if (row.coverage >= 1.0 - 1e-12) return row.method;
  return fmt::format("{} (cov {:.0f}%)", row.method, 100.0 * row.coverage);
}

std::string ToMarkdown(const Table& table) {
  const bool alignment = table.HasAlignment();
  std::string out = fmt::format("### {}\n\n| Method |{}", table.title, alignment ? " Alignment |" : "");
  for (const MetricInfo& m : table.metrics) out += fmt::format(" {}<br>{} |", m.group, MetricHeader(m, false));
  out += alignment ? "\n|:---|:---|" : "\n|:---|";
  for (std::size_t c = 0; c < table.metrics.size(); ++c) out += "---:|";
  out += "\n";
  for (const Row& row : table.rows) {
    out += "| " + MarkdownEscape(MethodLabel(row)) + " |";
    if (alignment) out += " " + MarkdownEscape(row.alignment.empty() ? "–" : row.alignment) + " |";
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const Cell& cell = row.cells[c];
      std::string v = FormatValue(table, c, cell, false);
      if (cell.rank == 1) v = "**" + v + "**";
      if (cell.rank == 2) v = "<u>" + v + "</u>";
      if (NotDifferentFromBest(table, cell)) v += "†";
      out += " " + v + " |";
    }
    out += "\n";
  }
  return out + "\n" + Footnote(table, false) + "\n";
}

std::string ToMarkdownStatistics(const Table& table) {
  double level = table.options.confidence;
  std::string out = fmt::format("### {}: {:.0f}% bootstrap intervals and paired tests\n\n| Method | Metric | Mean | "
                                "{:.0f}% interval | sequences | p vs best |\n|:---|:---|---:|---:|---:|---:|\n",
                                table.title, 100 * level, 100 * level);
  for (const Row& row : table.rows)
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const Cell& cell = row.cells[c];
      if (!cell.value) continue;
      int d = DecimalsFor(table, c);
      std::string p = !std::isfinite(cell.p_vs_best) && cell.rank == 1 ? "best" : std::isfinite(cell.p_vs_best) ? fmt::format("{:.3f}", cell.p_vs_best) : "–";
      out += fmt::format("| {} | {} | {:.{}f} | [{:.{}f}, {:.{}f}] | {} | {} |\n", MarkdownEscape(row.method),
                         MetricHeader(table.metrics[c], false), *cell.value, d, cell.ci.low, d, cell.ci.high, d,
                         cell.num_sequences, p);
    }
  return out;
}

std::string ToLatex(const Table& table, bool standalone) {
  std::string out;
  if (standalone)
    out += "\\documentclass{article}\n\\usepackage[T1]{fontenc}\n\\usepackage[utf8]{inputenc}\n"
           "\\usepackage{booktabs}\n\\usepackage{graphicx}\n\\begin{document}\n\\begin{table}[t]\n\\centering\n"
           "\\resizebox{\\linewidth}{!}{%\n";
  const bool alignment = table.HasAlignment();
  out += alignment ? "\\begin{tabular}{ll" : "\\begin{tabular}{l";
  for (const GroupSpan& g : GroupSpans(table)) out += std::string(g.count, 'c');
  out += "}\n\\toprule\n";
  if (alignment) out += " &";  // the Alignment column has no group
  std::string cmidrules;
  for (const GroupSpan& g : GroupSpans(table)) {
    out += fmt::format(" & \\multicolumn{{{}}}{{c}}{{{}}}", g.count, LatexEscape(g.group));
    cmidrules += fmt::format("\\cmidrule(lr){{{}-{}}}", g.first + 2 + alignment, g.first + g.count + 1 + alignment);
  }
  out += " \\\\\n" + cmidrules + "\nMethod" + (alignment ? " & Alignment" : "");
  for (const MetricInfo& m : table.metrics) out += " & " + MetricHeader(m, true);
  out += " \\\\\n\\midrule\n";
  for (const Row& row : table.rows) {
    out += LatexEscape(MethodLabel(row));
    if (alignment) out += " & " + LatexEscape(row.alignment.empty() ? "--" : row.alignment);
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const Cell& cell = row.cells[c];
      std::string v = FormatValue(table, c, cell, true);
      if (cell.rank == 1) v = "\\textbf{" + v + "}";
      if (cell.rank == 2) v = "\\underline{" + v + "}";
      if (NotDifferentFromBest(table, cell)) v += "$^\\dagger$";
      out += " & " + v;
    }
    out += " \\\\\n";
  }
  out += "\\bottomrule\n\\end{tabular}\n";
  if (standalone)
    out += fmt::format("}}\n\\caption{{{}. {}}}\n\\end{{table}}\n\\end{{document}}\n", LatexEscape(table.title),
                       Footnote(table, true));
  return out;
}

std::string ToCsv(const Table& table) {
  const bool alignment = table.HasAlignment();
  std::string out = alignment ? "method,alignment,coverage" : "method,coverage";
  for (const MetricInfo& m : table.metrics)
    out += fmt::format(",{0},{0}_ci_low,{0}_ci_high,{0}_p_vs_best", CsvField(m.name));
  out += "\n";
  for (const Row& row : table.rows) {
    out += alignment ? fmt::format("{},{},{:.6g}", CsvField(row.method), CsvField(row.alignment), row.coverage)
                     : fmt::format("{},{:.6g}", CsvField(row.method), row.coverage);
    for (const Cell& cell : row.cells) {
      if (!cell.value) {
        out += ",,,,";
        continue;
      }
      out += fmt::format(",{:.9g},{:.9g},{:.9g},{}", *cell.value, cell.ci.low, cell.ci.high,
                         std::isfinite(cell.p_vs_best) ? fmt::format("{:.6g}", cell.p_vs_best) : "");
    }
    out += "\n";
  }
  return out;
}

Json ToJson(const Table& table) {
  Json j;
  j["title"] = table.title;
  j["subset"] = table.subset;
  j["num_sequences"] = table.num_sequences;
  if (!table.note.empty()) j["note"] = table.note;
  Json metrics = Json::array();
  for (const MetricInfo& m : table.metrics)
    metrics.push_back({{"name", m.name}, {"label", m.label}, {"group", m.group}, {"unit", m.unit},
                       {"direction", m.higher_is_better ? "higher" : "lower"}});
  j["metrics"] = metrics;
  Json rows = Json::array();
  for (const Row& row : table.rows) {
    Json cells = Json::object();
    for (std::size_t c = 0; c < row.cells.size(); ++c) {
      const Cell& cell = row.cells[c];
      if (!cell.value) {
        cells[table.metrics[c].name] = nullptr;
        continue;
      }
      Json jc = {{"mean", *cell.value}, {"ci", {cell.ci.low, cell.ci.high}}, {"sequences", cell.num_sequences},
                 {"rank", cell.rank}};
      jc["p_vs_best"] = std::isfinite(cell.p_vs_best) ? Json(cell.p_vs_best) : Json(nullptr);
      jc["not_different_from_best"] = NotDifferentFromBest(table, cell);
      cells[table.metrics[c].name] = jc;
    }
    rows.push_back({{"method", row.method}, {"alignment", row.alignment}, {"coverage", row.coverage}, {"metrics", cells}});
  }
  j["rows"] = rows;
  return j;
}

}  // namespace paw4d::board
