#pragma once
// The leaderboard table model: one row per method, one column per metric (grouped as in the
// paper: 2D Appearance, 3D Geometry, Trajectory, 3D Pose), each cell the sequence-weighted mean
// with a bootstrap 95% interval, its rank (1 best, 2 second) and the paired test against the
// best method. Exporters (export.h, html.h) only format this model.
#include <optional>
#include <string>
#include <vector>

#include "leaderboard/results.h"
#include "leaderboard/stats.h"

namespace paw4d::board {

struct Cell {
  std::optional<double> value;  // mean over the sequences that have the metric
  Interval ci;                  // bootstrap interval of that mean
  int num_sequences = 0;
  int rank = 0;                 // 1 = best, 2 = second, 0 = other or no value (ties share a rank)
  // p-value of the paired permutation test against the reference (the best method, or the
  // first row for ablations) on their shared sequences; NaN for the reference itself or when
  // there are no shared sequences.
  double p_vs_best = std::numeric_limits<double>::quiet_NaN();
};

struct Row {
  std::string method;
  std::string alignment;  // MethodResult::alignment ("" = not stated)
  double coverage = 1.0;  // frames with a prediction / frames of every sequence in the table
  std::vector<Cell> cells;
};

// Which sequences a table uses ("" = any).
struct SequenceFilter {
  std::string species, camera_mode;
  bool Accepts(const SequenceResult& s) const;
  std::string Describe() const;  // "all sequences", "species fox", "camera mode orbit"
};

struct TableOptions {
  double confidence = 0.95;
  int bootstrap_resamples = 2000;
  double alpha = 0.05;  // significance level for the "not different from best" marker
  std::uint64_t seed = 0;
  // Row the paired tests compare against: -1 = the best method per column (leaderboards),
  // 0 = the first file (ablations: the full method).
  int reference_row = -1;
  void Check() const;  // UsageError naming the option
};

struct Table {
  std::string title;
  std::string subset;       // SequenceFilter::Describe()
  std::string note;         // e.g. the --allow-mixed warning; printed with the table
  int num_sequences = 0;    // distinct sequences (union over methods) in the subset
  std::vector<MetricInfo> metrics;
  std::vector<Row> rows;
  TableOptions options;  // the options it was built with (significance level, reference row)
  // True when some row states its alignment: the exporters then print an "Alignment" column.
  bool HasAlignment() const;
};

Table BuildTable(const std::vector<MethodResult>& results, const std::vector<MetricInfo>& metrics,
                 const SequenceFilter& filter, const TableOptions& options, std::string title);

// Decimals that show ~3 significant digits of the column's largest magnitude (1..5).
int DecimalsFor(const Table& table, std::size_t column);

// Distinct species / camera modes over all results, sorted.
std::vector<std::string> DistinctSpecies(const std::vector<MethodResult>& results);
std::vector<std::string> DistinctCameraModes(const std::vector<MethodResult>& results);

}  // namespace paw4d::board
