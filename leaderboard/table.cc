#include "leaderboard/table.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/errors.h"

namespace paw4d::board {

bool SequenceFilter::Accepts(const SequenceResult& s) const {
  return (species.empty() || s.species == species) && (camera_mode.empty() || s.camera_mode == camera_mode);
}

std::string SequenceFilter::Describe() const {
  if (species.empty() && camera_mode.empty()) return "all sequences";
  std::string text;
  if (!species.empty()) text += "species " + species;
  if (!camera_mode.empty()) text += std::string(text.empty() ? "" : ", ") + "camera mode " + camera_mode;
  return text;
}

namespace {

// Per-sequence values of one metric for one method: sequence name -> value.
std::map<std::string, double> SequenceValues(const MethodResult& r, const std::string& metric,
                                             const SequenceFilter& filter) {
  std::map<std::string, double> values;
  for (const SequenceResult& s : r.sequences) {
    if (!filter.Accepts(s)) continue;
    auto it = s.metrics.find(metric);
    if (it != s.metrics.end()) values[s.name] = it->second;
  }
  return values;
}

std::vector<double> Values(const std::map<std::string, double>& m) {
  std::vector<double> v;
  for (const auto& [name, value] : m) v.push_back(value);
  return v;
}

// Ranks 1 and 2 by direction; equal values share a rank.
void AssignRanks(std::vector<Row>& rows, std::size_t column, bool higher_is_better) {
  std::vector<double> distinct;
  for (const Row& row : rows)
    if (row.cells[column].value) distinct.push_back(*row.cells[column].value);
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  if (higher_is_better) std::reverse(distinct.begin(), distinct.end());
  for (Row& row : rows) {
    Cell& cell = row.cells[column];
    if (!cell.value) continue;
    auto position = std::find(distinct.begin(), distinct.end(), *cell.value) - distinct.begin();
    cell.rank = position < 2 ? static_cast<int>(position) + 1 : 0;
  }
}

// Paired test of every method against the reference row (default: the best) on shared sequences.
void AssignPValues(std::vector<Row>& rows, const std::vector<std::map<std::string, double>>& per_method,
                   std::size_t column, const TableOptions& options) {
  auto best = options.reference_row >= 0 && options.reference_row < static_cast<int>(rows.size())
                  ? rows.begin() + options.reference_row
                  : std::find_if(rows.begin(), rows.end(), [&](const Row& r) { return r.cells[column].rank == 1; });
  if (best == rows.end() || !best->cells[column].value) return;
  const auto& best_values = per_method[best - rows.begin()];
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (static_cast<long>(i) == best - rows.begin() || !rows[i].cells[column].value) continue;
    std::vector<double> a, b;
    for (const auto& [name, value] : per_method[i]) {
      auto it = best_values.find(name);
      if (it == best_values.end()) continue;
      a.push_back(value);
      b.push_back(it->second);
    }
    if (!a.empty()) rows[i].cells[column].p_vs_best = PairedPermutationPValue(a, b, 20000, options.seed);
  }
}

}  // namespace

void TableOptions::Check() const {
  if (!(confidence > 0 && confidence < 1)) throw UsageError("--confidence", "must be in (0, 1)", "");
  if (bootstrap_resamples < 1) throw UsageError("--bootstrap", "must be >= 1", "");
  if (!(alpha > 0 && alpha < 1)) throw UsageError("--alpha", "must be in (0, 1)", "");
  if (reference_row < -1) throw UsageError("", "reference row must be -1 (the best) or a row index", "");
}

Table BuildTable(const std::vector<MethodResult>& results, const std::vector<MetricInfo>& metrics,
                 const SequenceFilter& filter, const TableOptions& options, std::string title) {
  Table table;
  table.title = std::move(title);
  table.subset = filter.Describe();
  table.metrics = metrics;
  table.options = options;

  // Frames of every sequence in the subset (union over methods), for coverage.
  std::map<std::string, int> frames_of;
  for (const MethodResult& r : results)
    for (const SequenceResult& s : r.sequences)
      if (filter.Accepts(s)) frames_of[s.name] = std::max(frames_of[s.name], std::max(1, s.num_frames));
  table.num_sequences = static_cast<int>(frames_of.size());
  double total_frames = 0;
  for (const auto& [name, frames] : frames_of) total_frames += frames;

  for (const MethodResult& r : results) {
    Row row;
    row.method = r.method;
    row.alignment = r.alignment;
    double covered = 0;
    for (const SequenceResult& s : r.sequences)
      if (filter.Accepts(s)) covered += s.coverage * frames_of[s.name];
    row.coverage = total_frames > 0 ? covered / total_frames : 0.0;
    row.cells.resize(metrics.size());
    table.rows.push_back(std::move(row));
  }

  for (std::size_t c = 0; c < metrics.size(); ++c) {
    std::vector<std::map<std::string, double>> per_method;
    for (std::size_t i = 0; i < results.size(); ++i) {
      per_method.push_back(SequenceValues(results[i], metrics[c].name, filter));
      std::vector<double> values = Values(per_method.back());
      Cell& cell = table.rows[i].cells[c];
      cell.num_sequences = static_cast<int>(values.size());
      if (values.empty()) continue;
      cell.value = Mean(values);
      cell.ci = BootstrapMeanInterval(values, options.confidence, options.bootstrap_resamples, options.seed);
    }
    AssignRanks(table.rows, c, metrics[c].higher_is_better);
    AssignPValues(table.rows, per_method, c, options);
  }
  return table;
}

bool Table::HasAlignment() const {
  return std::any_of(rows.begin(), rows.end(), [](const Row& r) { return !r.alignment.empty(); });
}

int DecimalsFor(const Table& table, std::size_t column) {
  double largest = 0;
  for (const Row& row : table.rows)
    if (row.cells[column].value) largest = std::max(largest, std::abs(*row.cells[column].value));
  if (largest == 0) return 3;
  int decimals = 2 - static_cast<int>(std::floor(std::log10(largest)));
  return std::clamp(decimals, 1, 5);
}

namespace {
std::vector<std::string> Distinct(const std::vector<MethodResult>& results, std::string SequenceResult::*field) {
  std::set<std::string> values;
  for (const MethodResult& r : results)
    for (const SequenceResult& s : r.sequences) values.insert(s.*field);
  return {values.begin(), values.end()};
}
}  // namespace

std::vector<std::string> DistinctSpecies(const std::vector<MethodResult>& results) {
  return Distinct(results, &SequenceResult::species);
}
std::vector<std::string> DistinctCameraModes(const std::vector<MethodResult>& results) {
  return Distinct(results, &SequenceResult::camera_mode);
}

}  // namespace paw4d::board
