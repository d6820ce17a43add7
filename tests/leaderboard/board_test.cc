// Tests of paw4d-board: statistics against exact values, table ranks and formatting, golden
// files, LaTeX compiled with pdflatex and the HTML page rendered by headless Chromium.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <sstream>
#include <tuple>

#include "core/errors.h"
#include "core/fs.h"
#include "core/json_io.h"
#include "leaderboard/board.h"
#include "leaderboard/export.h"
#include "leaderboard/stats.h"
#include "tests/test_util.h"

namespace paw4d::board {
namespace {

using paw4d::testing::TempDir;

Json Metric(const char* name, const char* label, const char* direction, const char* unit, const char* group) {
  return {{"name", name}, {"label", label}, {"direction", direction}, {"unit", unit}, {"group", group}};
}

// A results file in docs/formats/results.md layout with per-sequence IoU and Chamfer.
// `iou` / `chamfer` hold one value per sequence (NaN = metric absent for that sequence).
Json ResultsFile(const std::string& method, const std::vector<double>& iou, const std::vector<double>& chamfer,
                 const std::string& protocol = "1.0.0", const std::string& dataset = "abc") {
  Json j = MakeManifest("paw4d.results", "1.0.0", "paw4d-eval");
  j["protocol_version"] = protocol;
  j["method"] = method;
  j["dataset"] = {{"manifest_sha256", dataset}};
  j["metrics"] = {Metric("iou", "IoU", "higher", "", "2D Appearance"),
                  Metric("chamfer", "Chamfer", "lower", "m", "3D Geometry")};
  const char* species[] = {"dog", "dog", "fox", "fox"};
  const char* modes[] = {"follow", "orbit", "follow", "orbit"};
  Json sequences = Json::array();
  for (std::size_t i = 0; i < iou.size(); ++i) {
    Json metrics = Json::object();
    if (!std::isnan(iou[i])) metrics["iou"] = iou[i];
    if (!std::isnan(chamfer[i])) metrics["chamfer"] = chamfer[i];
    sequences.push_back({{"name", "seq" + std::to_string(i)}, {"species", species[i % 4]}, {"camera_mode", modes[i % 4]},
                         {"num_frames", 10}, {"coverage", 1.0}, {"metrics", metrics}});
  }
  j["sequences"] = sequences;
  return j;
}

std::string Read(const fs::path& p) { return ReadFileBytes(p); }

TEST(BoardStats, BootstrapOfConstantIsPoint) {
  Interval ci = BootstrapMeanInterval({2.5, 2.5, 2.5, 2.5});
  EXPECT_DOUBLE_EQ(ci.low, 2.5);
  EXPECT_DOUBLE_EQ(ci.high, 2.5);
  Interval one = BootstrapMeanInterval({7.0});
  EXPECT_DOUBLE_EQ(one.low, 7.0);
}

TEST(BoardStats, BootstrapIntervalBracketsTheMeanAndIsDeterministic) {
  std::vector<double> v = {0.1, 0.5, 0.9, 0.3, 0.7, 0.2, 0.8};
  Interval a = BootstrapMeanInterval(v, 0.95, 4000, 3), b = BootstrapMeanInterval(v, 0.95, 4000, 3);
  EXPECT_EQ(a.low, b.low);
  EXPECT_EQ(a.high, b.high);
  EXPECT_LT(a.low, Mean(v));
  EXPECT_GT(a.high, Mean(v));
  // Against the exact bootstrap distribution of the mean: every composition (c_1..c_7) of 7
  // draws has probability 7! / Π c_i! / 7⁷ (1716 of them). A Monte-Carlo percentile from 4000
  // draws is the exact quantile at a level within 4 binomial σ = 4 √(p(1 − p)/4000) ≈ 0.0099 of
  // p (failure odds ~1e-4, and the seed is fixed), so each end must lie between the exact
  // quantiles at p ∓ 0.0099.
  std::vector<std::pair<double, double>> dist;  // (mean, probability)
  std::vector<int> counts(v.size(), 0);
  const double n = static_cast<double>(v.size());
  std::function<void(size_t, int)> compose = [&](size_t i, int left) {
    if (i + 1 == v.size()) {
      counts[i] = left;
      double mean = 0, log_p = std::lgamma(n + 1) - n * std::log(n);
      for (size_t k = 0; k < v.size(); ++k) mean += counts[k] * v[k] / n, log_p -= std::lgamma(counts[k] + 1.0);
      dist.emplace_back(mean, std::exp(log_p));
      return;
    }
    for (int c = 0; c <= left; ++c) counts[i] = c, compose(i + 1, left - c);
  };
  compose(0, static_cast<int>(v.size()));
  ASSERT_EQ(dist.size(), 1716u);
  std::sort(dist.begin(), dist.end());
  auto quantile = [&](double p) {
    double cdf = 0;
    for (const auto& [mean, prob] : dist)
      if ((cdf += prob) >= p) return mean;
    return dist.back().first;
  };
  const double band = 4 * std::sqrt(0.025 * 0.975 / 4000);
  EXPECT_GE(a.low, quantile(0.025 - band) - 1e-12);
  EXPECT_LE(a.low, quantile(0.025 + band) + 1e-12);
  EXPECT_GE(a.high, quantile(0.975 - band) - 1e-12);
  EXPECT_LE(a.high, quantile(0.975 + band) + 1e-12);
}

TEST(BoardStats, ExactPermutationPValue) {
  // Five equal positive differences: only the all-plus and all-minus patterns are as extreme.
  EXPECT_DOUBLE_EQ(PairedPermutationPValue({1, 2, 3, 4, 5}, {0, 1, 2, 3, 4}), 2.0 / 32.0);
  // Differences +1, -1: every pattern has |sum| 0 or 2; observed 0 -> p = 1.
  EXPECT_DOUBLE_EQ(PairedPermutationPValue({1, 0}, {0, 1}), 1.0);
  // Differences (3, 1): patterns sums 4, 2, -2, -4 -> |sum| >= 4 in 2 of 4.
  EXPECT_DOUBLE_EQ(PairedPermutationPValue({3, 1}, {0, 0}), 0.5);
  // Large n: Monte Carlo p of a huge consistent shift is tiny but never 0.
  std::vector<double> a(40, 1.0), b(40, 0.0);
  double p = PairedPermutationPValue(a, b, 5000, 1);
  EXPECT_GT(p, 0.0);
  EXPECT_LT(p, 0.001);
}

class BoardFiles : public ::testing::Test {
 protected:
  // Per-sequence values: orma is best on IoU, genzoo best on Chamfer, animer lacks Chamfer.
  struct Input {
    std::string method;
    std::vector<double> iou, chamfer;
  };
  static const std::vector<Input>& Inputs() {
    static const std::vector<Input> in = {{"orma", {0.9, 0.8, 0.85, 0.95}, {0.02, 0.03, 0.025, 0.02}},
                                          {"genzoo", {0.7, 0.6, 0.65, 0.75}, {0.01, 0.015, 0.012, 0.013}},
                                          {"animer", {0.8, 0.7, 0.75, 0.85}, {NAN, NAN, NAN, NAN}}};
    return in;
  }
  void SetUp() override {
    for (const auto& [method, iou, chamfer] : Inputs()) {
      WriteJson(dir_ / (method + ".json"), ResultsFile(method, iou, chamfer));
      options_.results.push_back((dir_ / (method + ".json")).string());
    }
    options_.out = (dir_ / "board").string();
  }
  TempDir dir_;
  BoardOptions options_;
};

TEST_F(BoardFiles, MeansRanksAndMarkers) {
  std::vector<MethodResult> results;
  for (const auto& f : options_.results) results.push_back(LoadResult(f));
  TableOptions opts;
  Table t = BuildTable(results, MergeMetrics(results), {}, opts, "T");
  ASSERT_EQ(t.rows.size(), 3u);
  ASSERT_EQ(t.metrics.size(), 2u);
  EXPECT_NEAR(*t.rows[0].cells[0].value, 0.875, 1e-12);
  EXPECT_NEAR(*t.rows[1].cells[1].value, 0.0125, 1e-12);
  EXPECT_EQ(t.rows[0].cells[0].rank, 1);  // orma best IoU
  EXPECT_EQ(t.rows[2].cells[0].rank, 2);  // animer second IoU
  EXPECT_EQ(t.rows[1].cells[1].rank, 1);  // genzoo best Chamfer (lower is better)
  EXPECT_EQ(t.rows[0].cells[1].rank, 2);
  EXPECT_FALSE(t.rows[2].cells[1].value.has_value());
  // Four sequences, consistent differences: exact p = 2/16 >= 0.05 -> dagger.
  EXPECT_DOUBLE_EQ(t.rows[2].cells[0].p_vs_best, 2.0 / 16.0);
  std::string md = ToMarkdown(t);
  EXPECT_NE(md.find("**0.875**"), std::string::npos) << md;
  EXPECT_NE(md.find("<u>0.775</u>†"), std::string::npos) << md;
  EXPECT_NE(md.find("| animer | <u>0.775</u>† | – |"), std::string::npos) << md;
  EXPECT_NE(md.find("2D Appearance<br>IoU ↑"), std::string::npos);
  EXPECT_NE(md.find("3D Geometry<br>Chamfer (m) ↓"), std::string::npos);
  // Per-species subset: dog sequences are 0 and 1.
  Table dog = BuildTable(results, MergeMetrics(results), {"dog", ""}, opts, "dog");
  EXPECT_EQ(dog.num_sequences, 2);
  EXPECT_NEAR(*dog.rows[0].cells[0].value, 0.85, 1e-12);
}

TEST_F(BoardFiles, GoldenFiles) {
  RunBoard(options_);
  const fs::path golden = fs::path(paw4d::testing::EnvOr("PAW4D_SOURCE_DIR", ".")) / "tests/data/leaderboard";
  for (const char* name : {"leaderboard.md", "leaderboard.csv", "leaderboard_table.tex"}) {
    std::string produced = Read(fs::path(options_.out) / name);
    if (paw4d::testing::EnvOr("PAW4D_UPDATE_GOLDEN", "") == "1") WriteFileAtomic(golden / name, produced);
    EXPECT_EQ(produced, Read(golden / name)) << name << " differs from " << (golden / name)
                                             << " (rerun with PAW4D_UPDATE_GOLDEN=1 after checking the change)";
  }
  // The golden files come from the code; their numbers are also checked against values computed
  // here from the inputs: means, and the exact paired-permutation p of 4 sequences whose
  // differences to the best all have one sign (only the two all-equal sign patterns are as
  // extreme: 2/16), empty for the best method and for a missing metric; CI low ≤ mean ≤ high.
  std::istringstream csv(Read(fs::path(options_.out) / "leaderboard.csv"));
  std::string line;
  std::getline(csv, line);
  ASSERT_EQ(line, "method,coverage,iou,iou_ci_low,iou_ci_high,iou_p_vs_best,chamfer,chamfer_ci_low,chamfer_ci_high,chamfer_p_vs_best");
  int rows = 0;
  while (std::getline(csv, line)) {
    std::vector<std::string> cell;
    std::stringstream row(line);
    for (std::string c; std::getline(row, c, ',');) cell.push_back(c);
    cell.resize(10);
    const auto input = std::find_if(Inputs().begin(), Inputs().end(), [&](const Input& i) { return i.method == cell[0]; });
    ASSERT_NE(input, Inputs().end()) << line;
    ++rows;
    for (const auto& [column, values, best] : {std::tuple{2, input->iou, std::string("orma")},
                                               std::tuple{6, input->chamfer, std::string("genzoo")}}) {
      if (std::isnan(values[0])) {
        EXPECT_TRUE(cell[column].empty() && cell[column + 3].empty()) << line;
        continue;
      }
      double mean = 0;
      for (double v : values) mean += v / static_cast<double>(values.size());
      EXPECT_NEAR(std::stod(cell[column]), mean, 1e-12) << line;
      EXPECT_LE(std::stod(cell[column + 1]), mean + 1e-12) << line;
      EXPECT_GE(std::stod(cell[column + 2]), mean - 1e-12) << line;
      if (cell[0] == best) EXPECT_TRUE(cell[column + 3].empty()) << line;
      else EXPECT_DOUBLE_EQ(std::stod(cell[column + 3]), 2.0 / 16.0) << line;
    }
  }
  EXPECT_EQ(rows, 3);
}

TEST_F(BoardFiles, DeterministicOutput) {
  RunBoard(options_);
  std::string first = Read(fs::path(options_.out) / "leaderboard.json");
  RunBoard(options_);
  EXPECT_EQ(first, Read(fs::path(options_.out) / "leaderboard.json"));
}

// Every file the board writes (tables, JSON, HTML, overlays) is byte-identical across runs, also
// into a different output folder.
TEST_F(BoardFiles, EveryOutputFileIsByteIdenticalAcrossRuns) {
  const auto first = RunBoard(options_);
  BoardOptions again = options_;
  again.out = (dir_ / "board_again").string();
  RunBoard(again);
  int compared = 0;
  for (const auto& entry : fs::recursive_directory_iterator(options_.out)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), options_.out);
    ASSERT_TRUE(fs::exists(fs::path(again.out) / rel)) << rel;
    EXPECT_EQ(Read(entry.path()), Read(fs::path(again.out) / rel)) << rel << " differs between two runs";
    ++compared;
  }
  EXPECT_GE(compared, static_cast<int>(first.size()));
}

TEST_F(BoardFiles, LatexCompiles) {
  if (paw4d::testing::RunCommand("command -v pdflatex >/dev/null") != 0) GTEST_SKIP() << "pdflatex not installed";
  RunBoard(options_);
  std::string cmd = "cd " + options_.out + " && pdflatex -interaction=nonstopmode -halt-on-error leaderboard.tex >latex.log 2>&1";
  EXPECT_EQ(paw4d::testing::RunCommand(cmd), 0) << Read(fs::path(options_.out) / "latex.log");
  EXPECT_TRUE(fs::exists(fs::path(options_.out) / "leaderboard.pdf"));
}

TEST_F(BoardFiles, HtmlRendersSortedTableInChromium) {
  std::string chromium;
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(c)) chromium = c;
  if (chromium.empty()) GTEST_SKIP() << "chromium not installed";
  RunBoard(options_);
  fs::path html = fs::absolute(fs::path(options_.out) / "index.html");
  fs::path dom = dir_ / "dom.html";
  std::string profile = (dir_ / "profile").string();
  std::string cmd = chromium +
                    " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                    "--disable-background-networking --disable-component-update --disable-sync --user-data-dir=" +
                    profile + " --virtual-time-budget=3000 --dump-dom 'file://" + html.string() +
                    "#sort=chamfer' > " + dom.string() + " 2>/dev/null";
  ASSERT_EQ(paw4d::testing::RunCommand(cmd), 0);
  std::string text = Read(dom);
  // The table exists only after the page's script ran: rows come from the embedded JSON.
  ASSERT_NE(text.find("data-rendered=\"yes\""), std::string::npos) << text.substr(0, 2000);
  ASSERT_NE(text.find("data-sorted=\"chamfer\""), std::string::npos);
  // Sorted by Chamfer ascending: genzoo (0.0125), orma (0.02375), then animer (no value).
  auto g = text.find("data-method=\"genzoo\""), o = text.find("data-method=\"orma\""),
       a = text.find("data-method=\"animer\"");
  ASSERT_NE(g, std::string::npos);
  EXPECT_LT(g, o);
  EXPECT_LT(o, a);
  EXPECT_NE(text.find("<td class=\"best\" title=\"CI"), std::string::npos);
  EXPECT_NE(text.find("class=\"sequence\" data-sequence=\"seq3\""), std::string::npos);
  EXPECT_NE(text.find("<svg class=\"chart\""), std::string::npos);
  // The same † markers as the other outputs (animer's IoU), and value axes on the charts.
  EXPECT_NE(text.find("0.775\u2020"), std::string::npos);
  EXPECT_NE(text.find("class=\"axis\""), std::string::npos);
  EXPECT_NE(text.find("class=\"tick\""), std::string::npos);
}

TEST_F(BoardFiles, AlignmentColumnSaysWhichAlignmentEachRowGot) {
  Json world = ResultsFile("orma-own-cameras", {0.9, 0.8, 0.85, 0.95}, {0.02, 0.03, 0.025, 0.02});
  world["summary"]["alignment"] = {{"frame", {{"none", 3}}}, {"world", {{"cameras", 2}, {"camera_pose", 1}}}};
  Json icp = ResultsFile("animer", {0.8, 0.7, 0.75, 0.85}, {0.01, 0.015, 0.012, 0.013});
  icp["options"] = {{"align", "icp"}};  // a 1.0 file: the per-frame alignment of its options
  WriteJson(dir_ / "world.json", world);
  WriteJson(dir_ / "icp.json", icp);
  EXPECT_EQ(AlignmentLabel(world), "Sim(3)/seq: cameras 2, camera_pose 1");  // the file's order
  EXPECT_EQ(AlignmentLabel(icp), "ICP/frame");
  EXPECT_EQ(AlignmentLabel(ResultsFile("x", {0.5}, {0.1})), "");
  std::vector<MethodResult> results = {LoadResult(dir_ / "world.json"), LoadResult(dir_ / "icp.json"),
                                       LoadResult(dir_ / "orma.json")};
  const Table t = BuildTable(results, MergeMetrics(results), {}, TableOptions{}, "T");
  const std::string md = ToMarkdown(t);
  EXPECT_NE(md.find("| Method | Alignment |"), std::string::npos) << md;
  EXPECT_NE(md.find("| animer | ICP/frame |"), std::string::npos) << md;
  EXPECT_NE(md.find("| orma | – |"), std::string::npos) << md;
  EXPECT_EQ(ToCsv(t).rfind("method,alignment,coverage", 0), 0u);
  EXPECT_NE(ToLatex(t, false).find("Method & Alignment"), std::string::npos);
}

TEST_F(BoardFiles, RefusesMixedProtocolsUnlessAllowed) {
  WriteJson(dir_ / "old.json", ResultsFile("old", {0.5, 0.5, 0.5, 0.5}, {0.1, 0.1, 0.1, 0.1}, "2.0.0"));
  options_.results.push_back((dir_ / "old.json").string());
  try {
    RunBoard(options_);
    FAIL() << "mixed protocols accepted";
  } catch (const ValueError& e) {
    EXPECT_NE(e.OneLine().find("old.json"), std::string::npos);
    EXPECT_NE(e.OneLine().find("protocol version 2.0.0"), std::string::npos);
  }
  options_.allow_mixed = true;
  RunBoard(options_);
  EXPECT_NE(Read(fs::path(options_.out) / "leaderboard.md").find("MIXED RESULTS"), std::string::npos);
}

TEST_F(BoardFiles, RefusesDifferentDatasets) {
  WriteJson(dir_ / "other.json", ResultsFile("other", {0.5, 0.5, 0.5, 0.5}, {0.1, 0.1, 0.1, 0.1}, "1.0.0", "zzz"));
  options_.results.push_back((dir_ / "other.json").string());
  EXPECT_THROW(RunBoard(options_), ValueError);
}

TEST_F(BoardFiles, BadFilesGiveClearErrors) {
  WriteFileAtomic(dir_ / "broken.json", "{ not json");
  EXPECT_THROW(LoadResult(dir_ / "broken.json"), FormatError);
  Json wrong = ResultsFile("x", {0.5}, {0.1});
  wrong["format_version"] = "9.0.0";
  WriteJson(dir_ / "future.json", wrong);
  EXPECT_THROW(LoadResult(dir_ / "future.json"), FormatError);
  Json bad_metric = ResultsFile("x", {0.5}, {0.1});
  bad_metric["metrics"][0]["direction"] = "up";
  WriteJson(dir_ / "bad_metric.json", bad_metric);
  EXPECT_THROW(LoadResult(dir_ / "bad_metric.json"), FormatError);
  Json text_value = ResultsFile("x", {0.5}, {0.1});
  text_value["sequences"][0]["metrics"]["iou"] = "high";
  WriteJson(dir_ / "text_value.json", text_value);
  EXPECT_THROW(LoadResult(dir_ / "text_value.json"), FormatError);
  // Two files with the same method name.
  options_.results.push_back(options_.results.front());
  EXPECT_THROW(RunBoard(options_), ValueError);
}

TEST_F(BoardFiles, AblationComparesWithFirstRow) {
  options_.ablation = true;
  auto files = RunBoard(options_);
  std::string md = Read(fs::path(options_.out) / "ablation.md");
  EXPECT_NE(md.find("first row"), std::string::npos);
  std::vector<MethodResult> results;
  for (const auto& f : options_.results) results.push_back(LoadResult(f));
  TableOptions opts;
  opts.reference_row = 0;
  Table t = BuildTable(results, MergeMetrics(results), {}, opts, "A");
  EXPECT_TRUE(std::isnan(t.rows[0].cells[0].p_vs_best));
  EXPECT_DOUBLE_EQ(t.rows[1].cells[1].p_vs_best, 2.0 / 16.0);  // genzoo vs orma on Chamfer
}

}  // namespace
}  // namespace paw4d::board
