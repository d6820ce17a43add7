// Tests of what every paw4d-* command shares (core/cli.h, core/log.h, core/progress.h): exit
// codes, --version/--help, one-line errors, log levels, progress lines.
#include "cli/cli.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "core/format_versions.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/version.h"

namespace paw4d {
namespace {

using ::testing::internal::CaptureStderr;
using ::testing::internal::CaptureStdout;
using ::testing::internal::GetCapturedStderr;
using ::testing::internal::GetCapturedStdout;

const ToolSpec kSpec{"paw4d-test", "A tool for the tests.", true};

struct Output {
  int code;
  std::string out, err;
};

// Runs RunTool with a subcommand "run" whose callback calls `action`, capturing stdout/stderr.
Output RunCli(const std::vector<std::string>& args, const std::function<void()>& action = [] {},
           const ToolSpec& spec = kSpec) {
  LogLevel saved = GetLogLevel();
  int count = 3;
  CaptureStdout();
  CaptureStderr();
  int code = RunTool(spec, args, [&](CLI::App& app) {
    CLI::App* run = app.add_subcommand("run", "Runs the action");
    run->add_option("--count", count, "A count");
    run->callback(action);
  });
  Output o{code, GetCapturedStdout(), GetCapturedStderr()};
  SetLogLevel(saved);
  return o;
}

int Lines(const std::string& text) { return static_cast<int>(std::count(text.begin(), text.end(), '\n')); }

TEST(CliTest, VersionPrintsVersionGitHashAndFormats) {
  Output o = RunCli({"--version"});
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find(std::string("paw4d-test ") + ToolkitVersion() + " (git " + GitHash() + ")"), std::string::npos)
      << o.out;
  EXPECT_NE(o.out.find(std::string("cameras ") + kCamerasFormatVersion), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(std::string("evaluation protocol ") + kProtocolVersion), std::string::npos) << o.out;
  // Every versioned format of core/version.h, the generator's included.
  for (const std::string& part :
       {std::string("plan ") + kPlanFormatVersion, std::string("species table ") + kSpeciesTableFormatVersion,
        std::string("animals ") + kAnimalsFormatVersion, std::string("animal generator ") + kAnimalsGeneratorVersion,
        std::string("Blender job ") + kBlenderJobFormatVersion, std::string("dataset ") + kDatasetFormatVersion,
        std::string("prediction ") + kPredictionFormatVersion, std::string("priors ") + kPriorsFormatVersion,
        std::string("results ") + kResultsFormatVersion, std::string("model ") + kModelFormatVersion,
        std::string("shape report ") + kShapeReportFormatVersion, std::string("leaderboard ") + kLeaderboardFormatVersion})
    EXPECT_NE(o.out.find(part), std::string::npos) << part << " missing from: " << o.out;
  EXPECT_EQ(FormatVersions().size(), 15u);
  EXPECT_EQ(Lines(o.out), 2);
  EXPECT_STRNE(GitHash(), "");
  EXPECT_EQ(o.out, VersionText("paw4d-test"));
}

TEST(CliTest, HelpExitsZeroAndListsOptions) {
  Output o = RunCli({"--help"});
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("A tool for the tests."), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("--log-level"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("--version"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("run"), std::string::npos) << o.out;
  Output sub = RunCli({"run", "--help"});
  EXPECT_EQ(sub.code, 0);
  EXPECT_NE(sub.out.find("--count"), std::string::npos) << sub.out;
  EXPECT_NE(sub.out.find("3"), std::string::npos) << sub.out;  // the default is shown
}

TEST(CliTest, UsageErrorsExitTwo) {
  Output unknown = RunCli({"--no-such-option"});
  EXPECT_EQ(unknown.code, 2);
  EXPECT_NE(unknown.err.find("paw4d-test: usage error:"), std::string::npos) << unknown.err;
  EXPECT_EQ(Lines(unknown.err), 1) << unknown.err;
  EXPECT_EQ(RunCli({"run", "--count", "not-a-number"}).code, 2);
  EXPECT_EQ(RunCli({"--log-level", "loud", "run"}).code, 2);
  // A tool made of subcommands, called without one: help on stderr, exit 2.
  Output none = RunCli({});
  EXPECT_EQ(none.code, 2);
  EXPECT_NE(none.err.find("run"), std::string::npos);
  // A UsageError thrown by a command is a usage error too.
  Output thrown = RunCli({"run"}, [] { throw UsageError("", "--pred is required"); });
  EXPECT_EQ(thrown.code, 2);
  EXPECT_EQ(thrown.err, "paw4d-test: usage error: --pred is required (see paw4d-test --help)\n");
}

TEST(CliTest, FailuresExitOneWithOneLine) {
  Output ok = RunCli({"run"});
  EXPECT_EQ(ok.code, 0);
  EXPECT_EQ(ok.err, "");

  Output format = RunCli({"run"}, [] {
    throw FormatError("data/x.anime", "expected 1234 bytes,\nfile has 1200", "re-export the file");
  });
  EXPECT_EQ(format.code, 1);
  EXPECT_EQ(format.err, "paw4d-test: error: data/x.anime: expected 1234 bytes, file has 1200 (re-export the file)\n");

  Output io = RunCli({"run"}, [] { throw IoError("out.png", "cannot open for writing"); });
  EXPECT_EQ(io.code, 1);
  EXPECT_EQ(Lines(io.err), 1);

  Output std_error = RunCli({"run"}, [] { throw std::runtime_error("plain\nexception"); });
  EXPECT_EQ(std_error.code, 1);
  EXPECT_EQ(std_error.err, "paw4d-test: error: plain exception\n");

  Output bad_alloc = RunCli({"run"}, [] { throw std::bad_alloc(); });
  EXPECT_EQ(bad_alloc.code, 1);
  EXPECT_NE(bad_alloc.err.find("out of memory"), std::string::npos);

  Output unknown = RunCli({"run"}, [] { throw 42; });
  EXPECT_EQ(unknown.code, 1);
  EXPECT_NE(unknown.err.find("unknown exception"), std::string::npos);
  EXPECT_EQ(Lines(unknown.err), 1);

  // PAW4D_CHECK failures carry [file:line].
  Output check = RunCli({"run"}, [] { PAW4D_CHECK(1 + 1 == 3, "arithmetic is {}", "broken"); });
  EXPECT_EQ(check.code, 1);
  EXPECT_NE(check.err.find("[core/cli_test.cc:"), std::string::npos) << check.err;
  EXPECT_NE(check.err.find("arithmetic is broken"), std::string::npos) << check.err;
}

TEST(CliTest, ConfigureThrowingIsReported) {
  CaptureStderr();
  int code = RunTool(kSpec, std::vector<std::string>{}, [](CLI::App&) { throw ValueError("", "bad setup"); });
  std::string err = GetCapturedStderr();
  EXPECT_EQ(code, 1);
  EXPECT_EQ(err, "paw4d-test: error: bad setup\n");
}

TEST(CliTest, TopLevelToolWithoutSubcommands) {
  ToolSpec spec{"paw4d-top", "Runs at the top level.", false};
  int runs = 0;
  CaptureStderr();
  int code = RunTool(spec, std::vector<std::string>{"--in", "x"}, [&](CLI::App& app) {
    app.add_option("--in", "Input")->required();
    app.callback([&] { ++runs; });
  });
  GetCapturedStderr();
  EXPECT_EQ(code, 0);
  EXPECT_EQ(runs, 1);
  CaptureStderr();
  code = RunTool(spec, std::vector<std::string>{}, [&](CLI::App& app) { app.add_option("--in", "Input")->required(); });
  std::string err = GetCapturedStderr();
  EXPECT_EQ(code, 2);
  EXPECT_NE(err.find("--in"), std::string::npos) << err;
}

// The list convention of every tool (AddListOption): commas and repeated flags both work, in
// any mix, and the option takes one value per flag, so positionals after it stay positionals.
TEST(CliTest, ListOptionsTakeCommasAndRepeatsAndLeavePositionals) {
  ToolSpec spec{"paw4d-list", "Lists.", false};
  auto parse = [&](const std::vector<std::string>& args, bool split_commas = true) {
    std::vector<std::string> values, files;
    CaptureStderr();
    const int code = RunTool(spec, args, [&](CLI::App& app) {
      app.add_option("files", files, "Input files")->required();
      AddListOption(&app, "--metrics", &values, "Metric names", split_commas);
    });
    const std::string err = GetCapturedStderr();
    EXPECT_EQ(code, 0) << err;
    return std::make_pair(values, files);
  };
  using Strings = std::vector<std::string>;
  const Strings both = {"iou", "chamfer"}, files = {"a.json", "b.json"};
  EXPECT_EQ(parse({"--metrics", "iou,chamfer", "a.json", "b.json"}), std::make_pair(both, files));
  EXPECT_EQ(parse({"--metrics", "iou", "--metrics", "chamfer", "a.json", "b.json"}), std::make_pair(both, files));
  EXPECT_EQ(parse({"a.json", "--metrics", "iou,chamfer", "b.json"}), std::make_pair(both, files));
  EXPECT_EQ(parse({"--metrics", "iou,chamfer", "--metrics", "psnr", "a.json", "b.json"}),
            std::make_pair(Strings{"iou", "chamfer", "psnr"}, files));
  // Values that may hold a comma (paths) are only repeated.
  EXPECT_EQ(parse({"--metrics", "orma=runs/a,b", "a.json", "b.json"}, false),
            std::make_pair(Strings{"orma=runs/a,b"}, files));
}

TEST(CliTest, LogLevelOptions) {
  LogLevel seen = LogLevel::kOff;
  auto record = [&] { seen = GetLogLevel(); };
  EXPECT_EQ(RunCli({"--log-level", "debug", "run"}, record).code, 0);
  EXPECT_EQ(seen, LogLevel::kDebug);
  EXPECT_EQ(RunCli({"--log-level", "error", "run"}, record).code, 0);
  EXPECT_EQ(seen, LogLevel::kError);
  EXPECT_EQ(RunCli({"--quiet", "run"}, record).code, 0);
  EXPECT_EQ(seen, LogLevel::kWarning);
  EXPECT_EQ(RunCli({"run", "-q"}, record).code, 0);  // common options fall through to subcommands
  EXPECT_EQ(seen, LogLevel::kWarning);
}

TEST(LogTest, ParseAndFilter) {
  EXPECT_EQ(ParseLogLevel("debug"), LogLevel::kDebug);
  EXPECT_EQ(ParseLogLevel("info"), LogLevel::kInfo);
  EXPECT_EQ(ParseLogLevel("warning"), LogLevel::kWarning);
  EXPECT_EQ(ParseLogLevel("error"), LogLevel::kError);
  EXPECT_EQ(ParseLogLevel("off"), LogLevel::kOff);
  EXPECT_THROW(ParseLogLevel("verbose"), UsageError);
  EXPECT_THROW(ParseLogLevel("INFO"), UsageError);
  LogLevel saved = GetLogLevel();
  SetLogLevel(LogLevel::kWarning);
  CaptureStderr();
  LogInfo("hidden {}", 1);
  LogWarning("shown {}", 2);
  LogError("also {}", 3);
  std::string err = GetCapturedStderr();
  SetLogLevel(saved);
  EXPECT_EQ(err, "[warning] shown 2\n[error] also 3\n");
}

TEST(ProgressTest, FormatLine) {
  // 12 of 40 in 8 s: 1.5 job/s, 28 left -> 18.7 s -> "00:19".
  std::string line = Progress::FormatLine("render", 12, 40, "job", 8.0, 0);
  EXPECT_NE(line.find("render"), std::string::npos) << line;
  EXPECT_NE(line.find("12/40 job"), std::string::npos) << line;
  EXPECT_NE(line.find(" 30%"), std::string::npos) << line;
  EXPECT_NE(line.find("1.50 job/s"), std::string::npos) << line;
  EXPECT_NE(line.find("elapsed 00:08"), std::string::npos) << line;
  EXPECT_NE(line.find("ETA 00:19"), std::string::npos) << line;
  EXPECT_EQ(line.find('['), std::string::npos) << line;  // no bar when bar_width = 0
  std::string bar = Progress::FormatLine("render", 12, 40, "job", 8.0, 10);
  EXPECT_NE(bar.find("[###.......]"), std::string::npos) << bar;
  // Nothing done yet: no rate, unknown ETA. Hours once past 3600 s.
  std::string start = Progress::FormatLine("x", 0, 5, "it", 0.0, 0);
  EXPECT_NE(start.find("ETA --:--"), std::string::npos) << start;
  EXPECT_NE(Progress::FormatLine("x", 1, 2, "it", 3725.0, 0).find("elapsed 1:02:05"), std::string::npos);
  // Done (and overshoot, and an empty total) is 100 %.
  EXPECT_NE(Progress::FormatLine("x", 5, 5, "it", 2.0, 4).find("[####] 5/5 it 100%"), std::string::npos);
  EXPECT_NE(Progress::FormatLine("x", 7, 5, "it", 2.0, 0).find("100%"), std::string::npos);
  EXPECT_NE(Progress::FormatLine("x", 0, 0, "it", 2.0, 0).find("100%"), std::string::npos);
}

TEST(ProgressTest, PlainLinesAndQuiet) {
  LogLevel saved = GetLogLevel();
  SetLogLevel(LogLevel::kInfo);
  CaptureStderr();  // stderr is a file now: plain lines, not a bar
  {
    Progress progress("work", 4, "item", 1000.0);
    for (int i = 0; i < 4; ++i) progress.Advance();
    EXPECT_EQ(progress.done(), 4u);
  }  // the destructor prints the final line
  std::string err = GetCapturedStderr();
  EXPECT_EQ(Lines(err), 1) << err;
  EXPECT_EQ(err.rfind("[info] work 4/4 item 100%", 0), 0u) << err;
  SetLogLevel(LogLevel::kWarning);
  CaptureStderr();
  {
    Progress progress("quiet", 3);
    progress.Advance(3);
    progress.Finish();
    progress.Finish();
  }
  EXPECT_EQ(GetCapturedStderr(), "");
  SetLogLevel(saved);
}

}  // namespace
}  // namespace paw4d
