// The render pipeline and the validator without Blender: this test binary doubles as a fake
// Blender (when started as "<self> -b ... -P render_job.py -- JOB.json" it renders the job with
// the core rasteriser and writes the same files Blender's compositor would: rgb/000000.png and a
// multilayer exr/000000.exr with Depth.V and IndexOB.V). RenderDataset then runs exactly as with
// Blender: cameras go through the Blender matrix_world/lens conversion and back, the EXR is
// converted, hashes, meta.json, manifest. Tests: a clean render validates; resuming after an
// interrupted run gives identical bytes, also after SIGKILLs of `paw4d-gen render --workers 2`
// at random moments; the validator catches wrong masks, depth, hashes and missing files; stats
// count what was rendered.
#include "dataset_gen/validate.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <thread>

#include "core/camera.h"
#include "core/errors.h"
#include "core/image.h"
#include "core/raster.h"
#include "dataset_gen/render.h"
#include "dataset_gen/stats.h"
#include "tests/dataset_gen/depth_readers.h"
#include "tests/dataset_gen/gen_test_util.h"
#include "tests/process_util.h"
#include "tests/test_util.h"

namespace paw4d::gen {
namespace {

using paw4d::testing::ExpectError;
using paw4d::testing::TempDir;
using paw4d::testing::WaitExitCode;

std::vector<std::string> SelfArgs() {
  std::ifstream f("/proc/self/cmdline", std::ios::binary);
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::vector<std::string> args;
  std::string cur;
  for (char c : all) {
    if (c == '\0') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  return args;
}

// Fake Blender: reads the job exactly like render_job.py and writes its outputs.
int FakeBlender(const fs::path& job_path) {
  Json job = ReadJson(job_path);
  fs::path base = job_path.parent_path();
  const int nv = job["num_vertices"], nf = job["num_faces"], nt = job["num_frames"];
  const int w = job["width"], h = job["height"];
  std::string vbytes = ReadFileBytes(base / job["vertices_file"].get<std::string>());
  std::string fbytes = ReadFileBytes(base / job["faces_file"].get<std::string>());
  if (vbytes.size() != size_t(nt) * nv * 3 * 4 || fbytes.size() != size_t(nf) * 3 * 4) return 3;
  const float* v = reinterpret_cast<const float*>(vbytes.data());
  MatX3i faces = Eigen::Map<const MatX3i>(reinterpret_cast<const int32_t*>(fbytes.data()), nf, 3);
  fs::path out = base / job["output_dir"].get<std::string>();
  // $PAW4D_FAKE_BLENDER_FRAME_MS: time per frame, so that a kill can land inside "Blender".
  const char* frame_ms = std::getenv("PAW4D_FAKE_BLENDER_FRAME_MS");
  for (int f = 0; f < nt; ++f) {
    if (frame_ms) std::this_thread::sleep_for(std::chrono::milliseconds(std::atoi(frame_ms)));
    MatX3d x = Eigen::Map<const MatX3f>(v + size_t(f) * nv * 3, nv, 3).cast<double>();
    const Json& c = job["cameras"][f];
    Mat4d m;
    for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = c["matrix_world"][i];
    Camera cam;
    double fx = c["lens_mm"].get<double>() / c["sensor_width_mm"].get<double>() * w;
    cam.intrinsics = Intrinsics::FromFocal(fx, w, h);
    cam.world_from_camera = WorldFromOpenCvCameraFromBlender(m);
    RasterResult r = Rasterize(cam, x, faces);
    cv::Mat depth = r.depth.clone(), index;
    depth.setTo(1e10f, r.Mask() == 0);
    r.Mask().convertTo(index, CV_32F, 1.0 / 255.0);
    WriteExr(out / "exr" / FrameFileName(f, ".exr"), {{"Depth.V", depth}, {"IndexOB.V", index}});
    WritePng(out / "rgb" / FrameFileName(f, ".png"), ShadeMesh(cam, x, faces));
  }
  WriteJson(base / "blender_info.json", Json{{"blender_version", "fake"}, {"render_s", 0.0}});
  return 0;
}

// Runs before main: act as Blender when called like Blender.
const bool kFakeBlender = [] {
  auto args = SelfArgs();
  if (args.size() >= 2 && args[1] == "-b") {
    if (std::find(args.begin(), args.end(), "--version") != args.end()) std::_Exit(0);
    auto dash = std::find(args.begin(), args.end(), "--");
    if (dash == args.end() || dash + 1 == args.end()) std::_Exit(2);
    int rc = 4;
    try {
      rc = FakeBlender(*(dash + 1));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fake blender: %s\n", e.what());
    }
    std::_Exit(rc);
  }
  return false;
}();

std::string SelfPath() { return fs::read_symlink("/proc/self/exe").string(); }

// Every file under `dir` with its bytes, except provenance.json (it records the dataset's own
// absolute path, so two folders never share it; it is not part of the dataset's identity).
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files[fs::relative(e.path(), dir).generic_string()] = ReadFileBytes(e.path());
  files.erase(kProvenanceFile);
  return files;
}

// The fixture's plan: the sources in `src` at 64x48 and 10 fps, two camera modes, one ablation job.
void WriteTinyPlan(const fs::path& src, const fs::path& plan) {
  PlanOptions po;
  po.source_dir = src;
  po.fps = 10;
  po.width = 64;
  po.height = 48;
  po.camera_modes = {CameraMode::kFollow, CameraMode::kOrbit};
  po.num_ablation = 1;
  WritePlan(plan, MakePlan(po));
}

class FakeRender : public ::testing::Test {
 protected:
  void SetUp() override {
    testing::WriteSource(dir_ / "src", "doggieT1_walk", testing::BoxAnimal(12, 10, 1.0));
    testing::WriteSource(dir_ / "src", "foxT2_trot", testing::BoxAnimal(12, 10, 2.0));
    WriteTinyPlan(dir_ / "src", dir_ / "plan.json");
    options_.plan = dir_ / "plan.json";
    options_.blender = SelfPath();
    options_.scripts_dir = dir_.path();  // render_job.py must exist; the fake ignores it
    WriteFileAtomic(dir_ / "render_job.py", "# fake\n");
  }
  RenderSummary Render(const fs::path& out, int max_jobs = 0) {
    RenderOptions o = options_;
    o.out = out;
    o.max_jobs = max_jobs;
    return RenderDataset(o);
  }
  TempDir dir_;
  RenderOptions options_;
};

TEST_F(FakeRender, CleanRenderValidates) {
  RenderSummary s = Render(dir_ / "ds");
  EXPECT_EQ(s.rendered, 4);
  EXPECT_TRUE(s.manifest_written);
  ValidateOptions vo;
  vo.dataset = dir_ / "ds";
  ValidateReport r = ValidateDataset(vo);
  EXPECT_TRUE(r.ok()) << r.Text();
  EXPECT_EQ(r.frames_checked, 48);
  EXPECT_GT(r.min_iou, 0.999);
  EXPECT_LT(r.max_depth_median_rel, 1e-5);
  // CGAL checks of the GT meshes: the box animal's legs and head overlap its body (closed,
  // outward boxes that cut each other): every frame reports self-intersections, none fails.
  EXPECT_EQ(r.gt_meshes_self_intersecting, r.frames_checked);
  EXPECT_GT(r.gt_mesh_self_intersections, r.frames_checked);
  EXPECT_NE(r.Text().find("GT meshes (CGAL): 48 of 48 checked frames self-intersect"), std::string::npos) << r.Text();
  // Layout of a sequence.
  fs::path seq = dir_ / "ds" / "doggieT1_walk_follow";
  for (const char* f : {"rgb/000011.png", "mask/000000.png", "depth/000005.exr", "mesh/000011.ply", "cameras.json",
                        "meta.json"})
    EXPECT_TRUE(fs::exists(seq / f)) << f;
  EXPECT_FALSE(fs::exists(dir_ / "ds" / ".work"));
  cv::Mat depth = ReadExr(seq / "depth/000000.exr");
  cv::Mat mask = ReadMask(seq / "mask/000000.png");
  double min_bg = 0, max_bg = 0;
  cv::minMaxLoc(depth, &min_bg, &max_bg, nullptr, nullptr, mask == 0);
  EXPECT_EQ(max_bg, 0.0);  // background depth is 0 (Blender's 1e10 converted)
  EXPECT_EQ(ExrChannelNames(seq / "depth/000000.exr"), std::vector<std::string>{"Y"});
  // OpenCV and imageio (the system's /usr/bin/python3) read the same depth values as we do.
  const std::string readers = testing::CompareDepthWithPythonReaders(seq / "depth/000000.exr", dir_.path());
  if (readers != "skip") {
    EXPECT_EQ(readers, "");
  }
  // Manifest content.
  Json m = ReadJson(dir_ / "ds" / "manifest.json");
  EXPECT_EQ(m["format"], "paw4d.dataset");
  EXPECT_EQ(m["sequences"].size(), 4u);
  EXPECT_TRUE(m["files"].contains("doggieT1_walk_follow/meta.json"));
  // A second run renders nothing and changes nothing.
  auto before = Snapshot(dir_ / "ds");
  RenderSummary again = Render(dir_ / "ds");
  EXPECT_EQ(again.rendered, 0);
  EXPECT_EQ(again.skipped, 4);
  EXPECT_EQ(Snapshot(dir_ / "ds"), before);
  // Stats.
  DatasetStats st = ComputeStats(dir_ / "ds");
  EXPECT_EQ(st.total.videos, 4);
  EXPECT_EQ(st.total.frames, 48);
  EXPECT_EQ(st.per_species.at("dog").animations.size(), 1u);
  EXPECT_EQ(st.per_camera_mode.at("orbit").videos, 2);
  EXPECT_EQ(st.per_split.at("ablation").videos, 2);  // one ablation animation: both its camera modes
  EXPECT_EQ(st.textures_available.at("dog").size(), 4u);  // the species table's dog coats (plan.json)
  EXPECT_NEAR(st.total.duration_s, 4.8, 1e-12);
  std::string md = StatsMarkdown(st), tex = StatsLatex(st);
  EXPECT_NE(md.find("| Animations | 1 | 1 | **2** |"), std::string::npos) << md;
  EXPECT_NE(tex.find("\\toprule"), std::string::npos);
}

TEST_F(FakeRender, ResumeAfterInterruptionGivesIdenticalBytes) {
  Render(dir_ / "clean");
  // Interrupted run: one job finished, then a job killed half-way (partial folder, scratch, and
  // even a sequence folder without meta.json).
  RenderSummary first = Render(dir_ / "resumed", 1);
  EXPECT_EQ(first.rendered, 1);
  EXPECT_FALSE(first.manifest_written);
  EXPECT_FALSE(fs::exists(dir_ / "resumed" / "manifest.json"));
  fs::create_directories(dir_ / "resumed" / "foxT2_trot_follow.partial" / "mesh");
  WriteFileAtomic(dir_ / "resumed" / "foxT2_trot_follow.partial" / "mesh" / "000000.ply", "half written");
  fs::create_directories(dir_ / "resumed" / ".work" / "foxT2_trot_follow");
  fs::create_directories(dir_ / "resumed" / "doggieT1_walk_orbit" / "rgb");
  WriteFileAtomic(dir_ / "resumed" / "doggieT1_walk_orbit" / "rgb" / "000000.png", "junk");
  EXPECT_FALSE(IsJobFinished(dir_ / "resumed", "foxT2_trot_follow"));
  EXPECT_FALSE(IsJobFinished(dir_ / "resumed", "doggieT1_walk_orbit"));
  RenderSummary second = Render(dir_ / "resumed");
  EXPECT_EQ(second.skipped, 1);
  EXPECT_EQ(second.rendered, 3);
  EXPECT_TRUE(second.manifest_written);
  EXPECT_EQ(Snapshot(dir_ / "resumed"), Snapshot(dir_ / "clean"));
}

// `paw4d-gen render --workers 2` (the real executable, with this binary as its Blender) into
// `out`, in its own process group; returns its pid (= the group id).
pid_t StartRenderCommand(const fs::path& plan, const fs::path& out, const fs::path& scripts) {
  const pid_t pid = paw4d::testing::SpawnProcess(
      {paw4d::testing::ToolPath("paw4d-gen"), "--quiet", "render", "--plan", plan.string(), "--out", out.string(),
       "--workers", "2", "--threads", "1", "--blender", SelfPath(), "--blender-scripts", scripts.string()},
      /*new_group=*/true);
  EXPECT_GT(pid, 0) << "cannot start " << paw4d::testing::ToolPath("paw4d-gen");
  return pid;
}

// Crash safety (issue 18): SIGKILL to the whole process group (paw4d-gen and its two "Blender"
// processes, as a scheduler kills a job) at random moments, then a resume: every resumed dataset
// is byte-identical to an uninterrupted run, with no partial sequence or scratch left.
TEST_F(FakeRender, SigkillAtRandomMomentsWithTwoWorkersThenResumeGivesIdenticalBytes) {
  ::setenv("PAW4D_FAKE_BLENDER_FRAME_MS", "15", 1);  // 12 frames: about 0.2 s of "Blender" per job
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_EQ(WaitExitCode(StartRenderCommand(options_.plan, dir_ / "clean", dir_.path())), 0);
  const double clean_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto clean = Snapshot(dir_ / "clean");
  ASSERT_TRUE(clean.count("manifest.json"));
  std::mt19937 rng(18);  // fixed seed: the same kill moments on every run
  std::uniform_real_distribution<double> moment(0.0, clean_s);
  constexpr int kTrials = 16;
  int interrupted = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    const fs::path out = dir_ / fmt::format("killed{}", trial);
    const double delay_s = moment(rng);
    const pid_t group = StartRenderCommand(options_.plan, out, dir_.path());
    std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
    ::kill(-group, SIGKILL);
    WaitExitCode(group);
    for (int i = 0; i < 500 && ::kill(-group, 0) == 0; ++i)  // until the orphaned "Blenders" are gone
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::error_code ec;
    if (!fs::exists(out / "manifest.json", ec)) ++interrupted;
    ASSERT_EQ(WaitExitCode(StartRenderCommand(options_.plan, out, dir_.path())), 0)
        << "resume of trial " << trial << " (killed after " << delay_s << " s)";
    EXPECT_EQ(Snapshot(out), clean) << "trial " << trial << " killed after " << delay_s << " s";
  }
  ::unsetenv("PAW4D_FAKE_BLENDER_FRAME_MS");
  EXPECT_GE(interrupted, kTrials / 2);  // the kills really interrupted runs (else the test proves nothing)
  RecordProperty("interrupted_runs", interrupted);
}

// Bytes a folder's files take on a tmpfs (whole 4 KiB pages per file).
std::uint64_t PageBytes(const fs::path& dir) {
  std::uint64_t bytes = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) bytes += (e.file_size() + 4095) / 4096 * 4096;
  return bytes;
}

// Runs `args` (a paw4d command) with its output in `log`; returns (exit code, last output line).
std::pair<int, std::string> RunLogged(const std::vector<std::string>& args, const fs::path& log) {
  const int rc = WaitExitCode(paw4d::testing::SpawnProcess(args, false, log.string()));
  std::string text = ReadFileBytes(log);
  while (!text.empty() && text.back() == '\n') text.pop_back();
  return {rc, text.substr(text.rfind('\n') == std::string::npos ? 0 : text.rfind('\n') + 1)};
}

// Files and folders on the disk apart from the filler: what a failed command left there.
std::vector<std::string> LeftOnDisk(const fs::path& disk) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(disk))
    if (e.path().filename() != "filler") names.push_back(fs::relative(e.path(), disk).string());
  std::sort(names.begin(), names.end());
  return names;
}

// Full disk (issue 18): every command that writes a dataset, a prediction or results, run into a
// small tmpfs with 0, 1/3 and 2/3 of the space its output needs, exits 1 with one error line that
// names the file, says "No space left on device" and what to do, and leaves no output that looks
// finished: no dataset or prediction manifest.json, no results.json, no imported prediction, no
// sequence folder that is not complete. Commands: paw4d-gen render (this binary as Blender),
// paw4d-recon run --all, paw4d-eval --out, paw4d-import orma.
TEST_F(FakeRender, FullDiskGivesOneClearErrorAndNoFinishedLookingOutput) {
  paw4d::testing::SmallTmpfs disk(dir_ / "disk", 64u << 20);
  if (!disk.mounted())
    GTEST_SKIP() << "cannot mount a small tmpfs to fill (" << disk.error()
                 << "); the full-disk test needs root with mount permission (not in a restricted container)";
  using paw4d::testing::ToolPath;
  const std::string blender = SelfPath(), scripts = dir_.path().string();
  auto render = [&](const fs::path& out) {
    return std::vector<std::string>{ToolPath("paw4d-gen"), "--quiet", "render", "--plan", options_.plan.string(),
                                    "--out", out.string(), "--blender", blender, "--blender-scripts", scripts};
  };
  auto recon = [&](const fs::path& out) {
    return std::vector<std::string>{ToolPath("paw4d-recon"), "--quiet", "run", "--all", (dir_ / "ds").string(),
                                    "--out", out.string(), "--iterations", "3", "--fit-size", "48",
                                    "--no-reference-shape", "--no-rsc"};
  };
  auto eval = [&](const fs::path& out) {
    return std::vector<std::string>{ToolPath("paw4d-eval"), "--quiet", "--pred", (dir_ / "pred").string(),
                                    "--gt", (dir_ / "ds").string(), "--out", out.string()};
  };
  auto import = [&](const fs::path& out) {
    return std::vector<std::string>{ToolPath("paw4d-import"), "--quiet", "orma", "-i", (dir_ / "pred").string(),
                                    "-o", out.string()};
  };
  // Clean runs on the normal disk: the inputs of the next command and the size each output needs.
  ASSERT_EQ(RunLogged(render(dir_ / "ds"), dir_ / "log").first, 0) << ReadFileBytes(dir_ / "log");
  ASSERT_EQ(RunLogged(recon(dir_ / "pred"), dir_ / "log").first, 0) << ReadFileBytes(dir_ / "log");
  ASSERT_EQ(RunLogged(eval(dir_ / "results.json"), dir_ / "log").first, 0) << ReadFileBytes(dir_ / "log");
  ASSERT_EQ(RunLogged(import(dir_ / "imported"), dir_ / "log").first, 0) << ReadFileBytes(dir_ / "log");
  struct Case {
    std::string tool;
    std::vector<std::string> args;
    std::uint64_t needs;
  };
  const fs::path out = disk.path() / "out";
  const std::vector<Case> cases = {
      {"paw4d-gen", render(out), PageBytes(dir_ / "ds")},
      {"paw4d-recon", recon(out), PageBytes(dir_ / "pred")},
      {"paw4d-eval", eval(out / "results.json"), (fs::file_size(dir_ / "results.json") + 4095) / 4096 * 4096},
      {"paw4d-import", import(out / "imported"), PageBytes(dir_ / "imported")}};
  int runs = 0;
  for (const Case& c : cases) {
    for (int thirds = 0; thirds < 3; ++thirds) {
      disk.LeaveFree(c.needs * thirds / 3);
      if (c.tool == "paw4d-eval" || c.tool == "paw4d-import") fs::create_directories(out);
      const std::string what = c.tool + " with " + std::to_string(thirds) + "/3 of the " + std::to_string(c.needs) + " bytes it needs";
      const auto [rc, last_line] = RunLogged(c.args, dir_ / "log");
      EXPECT_EQ(rc, 1) << what << ": " << ReadFileBytes(dir_ / "log");
      EXPECT_EQ(last_line.rfind(c.tool + ": error: " + out.string(), 0), 0u) << what << ": " << last_line;
      EXPECT_NE(last_line.find("No space left on device"), std::string::npos) << what << ": " << last_line;
      EXPECT_NE(last_line.find("free space on that disk"), std::string::npos) << what << ": " << last_line;
      EXPECT_FALSE(fs::exists(out / "manifest.json")) << what;
      EXPECT_FALSE(fs::exists(out / "results.json")) << what;
      EXPECT_FALSE(fs::exists(out / "imported")) << what;
      for (const std::string& left : LeftOnDisk(disk.path())) {
        const fs::path rel(left);
        if (rel.parent_path() != "out" || left.find("/.") != std::string::npos) continue;  // hidden scratch, inside
        const std::string name = rel.filename().string();
        if (name.size() > 8 && name.substr(name.size() - 8) == ".partial") continue;  // unfinished by its name
        // A folder in the output: a finished sequence, complete.
        const fs::path clean = (c.tool == "paw4d-gen" ? dir_ / "ds" : dir_ / "pred") / name;
        EXPECT_TRUE(fs::is_directory(clean)) << what << ": " << left << " left on the disk";
        if (c.tool == "paw4d-gen") {
          EXPECT_TRUE(fs::exists(disk.path() / rel / "meta.json")) << what << ": " << left;
        } else {
          EXPECT_TRUE(fs::exists(disk.path() / rel / "fit_log.json")) << what << ": " << left;
        }
      }
      ++runs;
    }
  }
  EXPECT_EQ(runs, 12);
}

TEST_F(FakeRender, ShardsPartitionTheJobs) {
  RenderOptions o = options_;
  o.out = dir_ / "sharded";
  o.shard_count = 3;
  int rendered = 0;
  for (int i = 0; i < 3; ++i) {
    o.shard_index = i;
    RenderSummary s = RenderDataset(o);
    rendered += s.rendered;
    EXPECT_EQ(s.manifest_written, i == 2);
  }
  EXPECT_EQ(rendered, 4);
  Render(dir_ / "whole");
  EXPECT_EQ(Snapshot(dir_ / "sharded"), Snapshot(dir_ / "whole"));
}

TEST_F(FakeRender, ValidatorCatchesBadFrames) {
  Render(dir_ / "ds");
  fs::path seq = dir_ / "ds" / "foxT2_trot_orbit";
  // Wrong mask (shifted by 3 pixels) in frame 4: the IoU drops; the hash no longer matches.
  cv::Mat mask = ReadMask(seq / "mask/000004.png"), shifted = cv::Mat::zeros(mask.size(), CV_8U);
  mask(cv::Rect(0, 0, mask.cols - 3, mask.rows)).copyTo(shifted(cv::Rect(3, 0, mask.cols - 3, mask.rows)));
  WritePng(seq / "mask/000004.png", shifted);
  // Depth 1 % too far in frame 7.
  cv::Mat depth = ReadExr(seq / "depth/000007.exr");
  WriteExrDepth(seq / "depth/000007.exr", depth * 1.01);
  // A missing RGB frame in another sequence.
  fs::remove(dir_ / "ds" / "doggieT1_walk_follow" / "rgb/000003.png");
  ValidateOptions vo;
  vo.dataset = dir_ / "ds";
  ValidateReport r = ValidateDataset(vo);
  EXPECT_FALSE(r.ok());
  std::map<std::string, FrameCheck> bad;
  for (const auto& f : r.bad_frames) bad[f.sequence + "/" + std::to_string(f.frame)] = f;
  ASSERT_TRUE(bad.count("foxT2_trot_orbit/4"));
  EXPECT_LT(bad["foxT2_trot_orbit/4"].iou, 0.99);
  ASSERT_TRUE(bad.count("foxT2_trot_orbit/7"));
  EXPECT_NEAR(bad["foxT2_trot_orbit/7"].depth_median_rel, 0.01, 1e-4);
  EXPECT_TRUE(bad.count("doggieT1_walk_follow/3"));
  std::string problems;
  for (const auto& p : r.problems) problems += p + "\n";
  EXPECT_NE(problems.find("SHA-256 mismatch: mask/000004.png"), std::string::npos) << problems;
  EXPECT_NE(problems.find("missing file rgb/000003.png"), std::string::npos) << problems;
  EXPECT_NE(problems.find("rgb/ holds 11 .png files, expected 12"), std::string::npos) << problems;
  EXPECT_NE(r.Text().find("FAILED"), std::string::npos);
  // Without hashes, only the frame checks remain.
  vo.check_hashes = false;
  vo.sequences = {"foxT2_trot_orbit"};
  ValidateReport q = ValidateDataset(vo);
  EXPECT_TRUE(q.problems.empty()) << q.Text();
  EXPECT_EQ(q.bad_frames.size(), 2u);
}

TEST_F(FakeRender, DatasetIdentityDoesNotDependOnTheFolder) {
  // The same sources and plan options in two folders (different depths, different names).
  const fs::path a = dir_ / "a", b = dir_ / "b" / "elsewhere";
  std::string manifest_sha[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path root = i == 0 ? a : b;
    fs::create_directories(root);
    fs::copy(dir_ / "src", root / "src", fs::copy_options::recursive);
    WriteTinyPlan(root / "src", root / "plan.json");
    RenderOptions o = options_;
    o.plan = root / "plan.json";
    o.out = root / "ds";
    RenderDataset(o);
    manifest_sha[i] = Sha256File(root / "ds" / "manifest.json");
    // The dataset's plan copy holds no machine path; provenance.json (unhashed) records them.
    EXPECT_FALSE(ReadJson(root / "ds" / "plan.json").contains("source_dir"));
    EXPECT_EQ(ReadJson(root / "ds" / kProvenanceFile)["source_dir"], fs::absolute(root / "src").lexically_normal().string());
    EXPECT_EQ(ReadFileBytes(root / "ds" / "manifest.json").find(root.string()), std::string::npos);
  }
  EXPECT_NE(ReadFileBytes(a / "plan.json"), ReadFileBytes(b / "plan.json"));  // the plans name their folders
  EXPECT_EQ(manifest_sha[0], manifest_sha[1]);
  EXPECT_EQ(Snapshot(a / "ds"), Snapshot(b / "ds"));
  // The dataset's own plan copy renders again with --source (no machine path in it).
  RenderOptions o = options_;
  o.plan = a / "ds" / "plan.json";
  o.out = dir_ / "from_copy";
  ExpectError<UsageError>([&] { RenderDataset(o); }, "pass --source DIR");
  o.source_dir = b / "src";
  RenderDataset(o);
  EXPECT_EQ(Sha256File(dir_ / "from_copy" / "manifest.json"), manifest_sha[0]);
  ValidateOptions vo;
  vo.dataset = b / "ds";
  EXPECT_TRUE(ValidateDataset(vo).ok());
}

TEST_F(FakeRender, FinalizeFailsListingUnfinishedJobs) {
  Render(dir_ / "ds", 1);
  RenderOptions o = options_;
  o.out = dir_ / "ds";
  o.finalize_only = true;
  ExpectError<ValueError>([&] { RenderDataset(o); }, "cannot finalize: 3 of 4 jobs are unfinished:");
  ExpectError<ValueError>([&] { RenderDataset(o); }, "foxT2_trot_orbit");
  EXPECT_FALSE(fs::exists(dir_ / "ds" / "manifest.json"));
  const std::string gen = paw4d::testing::ToolPath("paw4d-gen");
  const std::string finalize = gen + " render --plan " + (dir_ / "plan.json").string() + " --out " +
                               (dir_ / "ds").string() + " --finalize 2>" + (dir_ / "finalize.log").string();
  EXPECT_EQ(paw4d::testing::RunCommand(finalize), 1);
  EXPECT_NE(ReadFileBytes(dir_ / "finalize.log").find("doggieT1_walk_orbit"), std::string::npos);
  Render(dir_ / "ds");
  EXPECT_EQ(paw4d::testing::RunCommand(finalize), 0);
  EXPECT_TRUE(fs::exists(dir_ / "ds" / "manifest.json"));
  // stats --latex - prints only the LaTeX table on stdout.
  ASSERT_EQ(paw4d::testing::RunCommand(gen + " stats " + (dir_ / "ds").string() + " --latex - >" +
                                       (dir_ / "stats.tex").string() + " 2>/dev/null"),
            0);
  const std::string tex = ReadFileBytes(dir_ / "stats.tex");
  EXPECT_EQ(tex.rfind("\\begin{table}", 0), 0u) << tex;
  EXPECT_EQ(tex.find('|'), std::string::npos) << tex;  // no Markdown table rows
  EXPECT_EQ(tex.find('#'), std::string::npos) << tex;
  EXPECT_NE(tex.find("\\end{table}"), std::string::npos) << tex;
}

TEST_F(FakeRender, TransformsJsonMatchesCameras) {
  options_.transforms_json = true;
  Render(dir_ / "ds", 1);
  fs::path seq = dir_ / "ds" / "doggieT1_walk_follow";
  Json t = ReadJson(seq / "transforms.json");
  CameraSequence cams = ReadCameras(seq / "cameras.json");
  ASSERT_EQ(t["frames"].size(), cams.frames.size());
  EXPECT_DOUBLE_EQ(t["cx"].get<double>(), cams.frames[0].intrinsics.cx + 0.5);
  for (size_t f = 0; f < cams.frames.size(); ++f) {
    Mat4d gl = WorldFromOpenGlCameraFromOpenCv(cams.frames[f].world_from_camera);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) EXPECT_NEAR(t["frames"][f]["transform_matrix"][r][c].get<double>(), gl(r, c), 1e-12);
  }
  // Listed in meta.json like every other file.
  EXPECT_TRUE(ReadJson(seq / "meta.json")["files"].contains("transforms.json"));
}

TEST(Validate, MissingManifestIsAClearError) {
  TempDir dir;
  ValidateOptions vo;
  vo.dataset = dir.path();
  EXPECT_THROW(ValidateDataset(vo), IoError);
}

TEST(CompareFrame, AnalyticCases) {
  cv::Mat m = cv::Mat::zeros(10, 10, CV_8U), d = cv::Mat::zeros(10, 10, CV_32F);
  m(cv::Rect(2, 2, 4, 4)).setTo(255);  // 16 pixels
  d.setTo(2.0f, m);
  FrameCheck same = CompareFrame(m, d, m, d);
  EXPECT_EQ(same.iou, 1.0);
  EXPECT_EQ(same.depth_median_rel, 0.0);
  EXPECT_TRUE(same.problem.empty());
  cv::Mat m2 = cv::Mat::zeros(10, 10, CV_8U);
  m2(cv::Rect(4, 2, 4, 4)).setTo(255);  // overlap 8, union 24
  FrameCheck half = CompareFrame(m2, d * 1.5, m, d);
  EXPECT_NEAR(half.iou, 8.0 / 24.0, 1e-15);
  cv::Mat d2 = d.clone();
  d2.setTo(3.0f, m2);
  FrameCheck dz = CompareFrame(m2, d2, m, d);
  EXPECT_NEAR(dz.depth_median_rel, 0.5, 1e-7);
  FrameCheck empty = CompareFrame(cv::Mat::zeros(10, 10, CV_8U), d, m, d);
  EXPECT_FALSE(empty.problem.empty());
  FrameCheck size = CompareFrame(cv::Mat::zeros(5, 5, CV_8U), d, m, d);
  EXPECT_NE(size.problem.find("size"), std::string::npos);
}

TEST(RenderJob, FailingBlenderLeavesNothingFinished) {
  TempDir dir;
  testing::WriteSource(dir / "src", "doggieF_walk", testing::BoxAnimal(12, 10));
  PlanOptions po;
  po.source_dir = dir / "src";
  po.fps = 10;
  po.width = po.height = 32;
  po.camera_modes = {CameraMode::kFixed};
  Plan plan = MakePlan(po);
  WriteFileAtomic(dir / "render_job.py", "# fake\n");
  RenderOptions o;
  o.blender = "/bin/false";
  o.scripts_dir = dir.path();
  try {
    RenderJob(plan, plan.jobs[0], dir / "ds", o);
    FAIL() << "expected an error";
  } catch (const IoError& e) {
    EXPECT_NE(e.problem().find("exited with code 1"), std::string::npos) << e.OneLine();
  }
  EXPECT_FALSE(IsJobFinished(dir / "ds", "doggieF_walk_fixed"));
  EXPECT_FALSE(fs::exists(dir / "ds" / "doggieF_walk_fixed"));
  // The whole command refuses an unusable Blender up front.
  WritePlan(dir / "plan.json", plan);
  o.plan = dir / "plan.json";
  o.out = dir / "ds";
  o.blender = (dir / "no-such-blender").string();
  EXPECT_THROW(RenderDataset(o), IoError);
}

TEST(RenderJob, SourceChangedSincePlanningIsAnError) {
  TempDir dir;
  testing::WriteSource(dir / "src", "doggieG_walk", testing::BoxAnimal(12, 10));
  PlanOptions po;
  po.source_dir = dir / "src";
  po.fps = 10;
  po.camera_modes = {CameraMode::kFixed};
  Plan plan = MakePlan(po);
  testing::WriteSource(dir / "src", "doggieG_walk", testing::BoxAnimal(12, 10, 2.0));
  RenderOptions o;
  EXPECT_THROW(RenderJob(plan, plan.jobs[0], dir / "ds", o), FormatError);
}

TEST(ParseShard, AcceptsAndRejects) {
  EXPECT_EQ(ParseShard("0/1"), std::make_pair(0, 1));
  EXPECT_EQ(ParseShard("3/8"), std::make_pair(3, 8));
  for (const char* bad : {"8/8", "-1/2", "1", "a/b", "1/0", "1/2x"}) EXPECT_THROW(ParseShard(bad), UsageError) << bad;
}

}  // namespace
}  // namespace paw4d::gen
