// Crash safety of `paw4d-recon run --all` (issue 18): the real executable killed with SIGKILL at
// seeded random moments, then rerun with the same command. A killed run never leaves a
// half-written sequence folder or a manifest.json that does not describe the folder, and the
// rerun redoes what is missing and gives the same prediction as an uninterrupted run (apart from
// wall-clock timings).
#include <gtest/gtest.h>

#include <chrono>
#include <random>
#include <thread>

#include <fmt/format.h>

#include "core/fs.h"
#include "core/json_io.h"
#include "tests/process_util.h"
#include "tests/reconstruct/toy_dataset.h"
#include "tests/test_util.h"

namespace paw4d::recon {
namespace {

using paw4d::testing::WaitExitCode;
using testing::FilesBelow;

const char* const kSequences[] = {"toyA1_walk_follow", "toyB1_walk_follow", "toyC1_walk_follow"};

// `paw4d-recon run --all data --out out` on the toy dataset, `iterations` epochs at 48 px (20:
// about a second per sequence). Returns the child's pid.
pid_t StartRecon(const fs::path& dir, const fs::path& out, int iterations = 20) {
  const pid_t pid = paw4d::testing::SpawnProcess(
      {paw4d::testing::ToolPath("paw4d-recon"), "--quiet", "run", "--all", (dir / "data").string(), "--out", out.string(),
       "--model", (dir / "toy.npz").string(), "--iterations", std::to_string(iterations), "--fit-size", "48"});
  EXPECT_GT(pid, 0) << "cannot start " << paw4d::testing::ToolPath("paw4d-recon");
  return pid;
}

// What a killed run may leave: complete sequence folders (the same files as the clean run's),
// hidden staging folders and the set-aside manifest; a manifest.json only when every sequence is
// complete. Returns the number of complete sequence folders.
int ExpectNothingHalfWritten(const fs::path& clean, const fs::path& out, const std::string& what) {
  int complete = 0;
  if (!fs::exists(out)) return 0;
  for (const auto& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name.front() == '.') continue;  // staging folders, .manifest.previous.json: not read by anyone
    if (name == "manifest.json") continue;
    EXPECT_TRUE(entry.is_directory()) << what << ": " << name;
    EXPECT_EQ(FilesBelow(entry.path()), FilesBelow(clean / name)) << what << ": " << name << " is half-written";
    ++complete;
  }
  if (fs::exists(out / "manifest.json")) {
    EXPECT_EQ(complete, 3) << what << ": manifest.json before every sequence was written";
  }
  return complete;
}

// Waits until `path` exists while the child `pid` runs (polling every millisecond); false when the
// child exited first or after `timeout_s`. Used to kill a run at a state rather than at a time, so
// that the test does not depend on the machine's load.
bool WaitForFileWhileRunning(const fs::path& path, pid_t pid, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (fs::exists(path)) return true;
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return false;  // exited (and reaped) before
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST(ReconKill, SigkillAtRandomMomentsThenRerunGivesTheUninterruptedPrediction) {
  paw4d::testing::TempDir dir;
  testing::WriteToyDataset(dir / "data", dir / "toy.npz");
  for (const char* name : {kSequences[1], kSequences[2]}) testing::AddToySequenceCopy(dir / "data", name);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(WaitExitCode(StartRecon(dir.path(), dir / "clean")), 0);
  const double clean_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const char* name : kSequences) ASSERT_TRUE(fs::exists(dir / "clean" / name / "fit_log.json")) << name;

  // Fixed seed: the same kill moments on every run. They fall in the first 3/4 of the clean run's
  // time, so that a run that goes faster than the clean one under a changing load is still
  // interrupted in most trials.
  std::mt19937 rng(18);
  std::uniform_real_distribution<double> moment(0.0, 0.75 * clean_s);
  constexpr int kTrials = 6;
  int interrupted = 0, partly_done = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const fs::path out = dir / fmt::format("killed{}", trial);
    const double delay_s = moment(rng);
    const std::string what = fmt::format("trial {} (killed after {:.2f} s of {:.2f} s)", trial, delay_s, clean_s);
    const pid_t pid = StartRecon(dir.path(), out);
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
    ::kill(pid, SIGKILL);
    WaitExitCode(pid);
    const int complete = ExpectNothingHalfWritten(dir / "clean", out, what);
    if (!fs::exists(out / "manifest.json")) ++interrupted;
    if (complete > 0 && complete < 3) ++partly_done;
    ASSERT_EQ(WaitExitCode(StartRecon(dir.path(), out)), 0) << "rerun of " << what;
    EXPECT_GE(testing::ExpectSamePrediction(dir / "clean", out), 3 * 7 + 1) << what;
  }
  // A second kind of interruption: a rerun that replaces sequences (another configuration) killed
  // half-way sets the old manifest aside, so no manifest.json describes the mixed folder; the
  // next run of that configuration finishes it.
  {
    const fs::path out = dir / "replaced";
    fs::copy(dir / "clean", out, fs::copy_options::recursive);
    const pid_t pid = StartRecon(dir.path(), out, 21);
    // Killed as soon as the run has set the old manifest aside (it then changes sequence folders).
    ASSERT_TRUE(WaitForFileWhileRunning(out / ".manifest.previous.json", pid, 120))
        << "the replacing run never set the old manifest aside while it ran";
    ::kill(pid, SIGKILL);
    EXPECT_EQ(WaitExitCode(pid), 128 + SIGKILL) << "the replacing run finished before it was killed";
    EXPECT_FALSE(fs::exists(out / "manifest.json")) << "killed half-way, the old manifest must be set aside";
    ASSERT_EQ(WaitExitCode(StartRecon(dir.path(), out, 21)), 0);
    const Json manifest = ReadJson(out / "manifest.json");
    EXPECT_EQ(manifest["options"]["config"]["iterations"], 21);
    EXPECT_EQ(manifest["sequences"].size(), 3u);
    EXPECT_FALSE(fs::exists(out / ".manifest.previous.json"));
    for (const char* name : kSequences)  // every sequence redone with the new configuration
      EXPECT_NE(ReadJson(out / name / "fit_log.json")["config_sha256"], ReadJson(dir / "clean" / name / "fit_log.json")["config_sha256"])
          << name;
  }
  EXPECT_GE(interrupted, kTrials / 2);  // the kills really interrupted runs (else the test proves nothing)
  RecordProperty("interrupted_runs", interrupted);
  RecordProperty("runs_killed_between_sequences", partly_done);
}

}  // namespace
}  // namespace paw4d::recon
