// Overlay frames of the HTML drill-down: the predicted silhouette agrees with paw4d-eval's IoU,
// the thumbnails show the contours where the silhouettes' borders are, the page shows them in
// headless Chromium (also when the output folder is copied), and missing inputs are a warning
// by default and an error when the user asked for overlays.
#include <gtest/gtest.h>

#include <sstream>

#include "core/errors.h"
#include "core/fs.h"
#include "core/image.h"
#include "core/raster.h"
#include "eval/evaluate.h"
#include "eval/image_metrics.h"
#include "leaderboard/board.h"
#include "leaderboard/overlay.h"
#include "tests/analytic_silhouette.h"
#include "tests/eval/fixture.h"
#include "tests/test_util.h"

namespace paw4d::board {
namespace {

namespace fx = paw4d::eval::testing;
using paw4d::testing::ExpectError;
using paw4d::testing::TempDir;

constexpr const char* kSeq = "foxA_walk_follow";
const Vec3d kOffset(0.08, 0, 0);  // world metres: the predicted silhouette is shifted right

// A fixture dataset, a prediction and its results.json (paw4d-eval, every split).
struct Scene {
  TempDir tmp;
  fs::path gt = tmp / "gt", pred = tmp / "pred", results = tmp / "results.json";
  std::string csv;
  explicit Scene(const fx::PredSpec& spec = {.offset = kOffset}) {
    fx::WriteDataset(gt);
    fx::WritePrediction(pred, spec);
  }
  void Evaluate() {
    eval::EvalOptions o;
    o.pred_dir = pred;
    o.gt_dir = gt;
    o.split = eval::Split::kAll;
    o.samples = 500;
    o.voxel_rel = 1.0 / 32;
    WriteJson(results, eval::Evaluate(o, &csv));
  }
  BoardOptions Board(const std::string& out_name = "board") const {
    BoardOptions b;
    b.results = {results.string()};
    b.out = (tmp / out_name).string();
    b.table.bootstrap_resamples = 100;
    b.overlays.format = OverlayFormat::kPng;
    return b;
  }
};

// (sequence, frame) -> IoU from paw4d-eval's per-frame CSV.
std::map<std::pair<std::string, int>, double> CsvIoU(const std::string& csv) {
  std::map<std::pair<std::string, int>, double> out;
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("sequence,frame,iou,", 0), 0u);
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream row(line);
    for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
    out[{cells[0], std::stoi(cells[1])}] = std::stod(cells[2]);
  }
  return out;
}

// The fixture's predicted mesh of frame t in world coordinates (fixture.h WritePrediction).
Mesh PredictedWorldMesh(int t, const Vec3d& offset) {
  Mesh m = fx::GtMesh(t);
  for (Eigen::Index i = 0; i < m.vertices.rows(); ++i) m.vertices.row(i) += offset.transpose();
  return m;
}

TEST(Overlay, FramesAreEvenlySpaced) {
  EXPECT_EQ(OverlayFrames(6, 3), (std::vector<int>{0, 3, 5}));
  EXPECT_EQ(OverlayFrames(60, 4), (std::vector<int>{0, 20, 39, 59}));
  EXPECT_EQ(OverlayFrames(10, 1), (std::vector<int>{4}));
  EXPECT_EQ(OverlayFrames(2, 5), (std::vector<int>{0, 1}));
  EXPECT_TRUE(OverlayFrames(10, 0).empty());
  EXPECT_TRUE(OverlayFrames(0, 3).empty());
}

TEST(Overlay, MaskBorderIsTheInnerBoundary) {
  cv::Mat mask(8, 10, CV_8UC1, cv::Scalar(0));
  mask(cv::Rect(2, 2, 5, 4)).setTo(255);  // x 2..6, y 2..5
  mask(cv::Rect(0, 0, 2, 2)).setTo(255);  // the top-left corner block
  const cv::Mat b = MaskBorder(mask);
  EXPECT_EQ(b.at<uchar>(2, 2), 255);  // (row, col)
  EXPECT_EQ(b.at<uchar>(5, 6), 255);
  EXPECT_EQ(b.at<uchar>(2, 4), 255);
  EXPECT_EQ(b.at<uchar>(3, 3), 0);  // interior: rows 3..4, cols 3..5
  EXPECT_EQ(b.at<uchar>(4, 5), 0);
  EXPECT_EQ(b.at<uchar>(1, 4), 0);  // outside
  EXPECT_EQ(b.at<uchar>(0, 0), 0);  // beyond the image edge is not outside the mask
  EXPECT_EQ(b.at<uchar>(0, 1), 255);
  EXPECT_EQ(b.at<uchar>(1, 0), 255);
  EXPECT_EQ(cv::countNonZero(b), 14 + 3);
}

// The silhouette of the overlays is the one paw4d-eval scores: the same IoU per frame, for a
// world-frame prediction and for a camera-frame one with its own (different) intrinsics.
TEST(Overlay, SilhouetteMatchesEvaluatorIoU) {
  for (const std::string frame : {"world", "camera"}) {
    SCOPED_TRACE(frame);
    Scene s(frame == "world" ? fx::PredSpec{.offset = kOffset}
                             : fx::PredSpec{.mesh_frame = "camera", .appearance = "none", .joints = false});
    if (frame == "camera") {
      // Own cameras with a 10% shorter focal length: IoU < 1, and only right if they are used.
      for (const std::string seq : {"foxA_walk_follow", "dogB_run_orbit"}) {
        CameraSequence cams;
        for (int t = 0; t < fx::kFrames; ++t) {
          Camera c = fx::GtCamera(t);
          c.intrinsics = Intrinsics::FromFocal(81, fx::kWidth, fx::kHeight);
          cams.frames.push_back(c);
        }
        WriteCameras(s.pred / seq / "cameras.json", cams);
      }
    }
    s.Evaluate();
    const auto iou = CsvIoU(s.csv);
    ASSERT_EQ(iou.size(), 2u * fx::kFrames);
    const std::string mesh_frame = frame;
    for (const auto& [key, expected] : iou) {
      const auto& [seq, t] = key;
      const CameraSequence gt_cams = ReadCameras(s.gt / seq / "cameras.json");
      std::optional<CameraSequence> own;
      if (fs::exists(s.pred / seq / "cameras.json")) own = ReadCameras(s.pred / seq / "cameras.json");
      const Camera cam = EvaluationCamera(gt_cams.frames[t], mesh_frame, own ? &own->frames[t] : nullptr);
      const cv::Mat pred_mask = PredictedSilhouette(cam, ReadMesh(s.pred / seq / "mesh" / FrameFileName(t, ".ply")));
      const double got = eval::MaskIoU(pred_mask, ReadMask(s.gt / seq / "mask" / FrameFileName(t, ".png")));
      EXPECT_NEAR(got, expected, 1e-6) << seq << " frame " << t;
      EXPECT_LT(expected, 0.999);  // the test would not notice a wrong camera otherwise
      EXPECT_GT(expected, 0.5);
    }
  }
}

// The overlay's predicted silhouette against closed-form ones (no rasteriser involved): a
// 5120-face icosphere mapped onto a turned ellipsoid covers every pixel whose centre ray meets
// the ellipsoid shrunk by the polyhedron's in-radius ratio, and none whose ray misses the
// ellipsoid itself (tests/analytic_silhouette.h).
TEST(Overlay, SilhouetteLiesBetweenTheAnalyticEllipsoidSilhouettes) {
  const fx::TriMesh unit = fx::Icosphere(1.0, Vec3d::Zero(), 4);
  const double in_radius = paw4d::testing::InRadiusRatio(unit.v, unit.f);
  paw4d::testing::Ellipsoid e{Vec3d(0.1, 0.05, 0.32), Vec3d(0.45, 0.2, 0.26),
                              Eigen::AngleAxisd(0.5, Vec3d(0.1, 0.3, 1).normalized()).toRotationMatrix()};
  Mesh m;
  m.vertices = paw4d::testing::OnEllipsoid(unit.v, e);
  m.faces = unit.f;
  for (int t : {0, 5}) {
    const Camera cam = fx::GtCamera(t);
    const cv::Mat got = PredictedSilhouette(cam, m);
    const cv::Mat outer = paw4d::testing::EllipsoidSilhouette(cam, {e});
    const cv::Mat inner = paw4d::testing::EllipsoidSilhouette(cam, {e.Scaled(in_radius)});
    cv::Mat outside_outer, missing_inner;
    cv::bitwise_and(got, ~outer, outside_outer);
    cv::bitwise_and(inner, ~got, missing_inner);
    EXPECT_EQ(cv::countNonZero(outside_outer), 0) << "frame " << t;
    EXPECT_EQ(cv::countNonZero(missing_inner), 0) << "frame " << t;
    EXPECT_GT(cv::countNonZero(inner), 200);  // a real silhouette, not an empty frame
    EXPECT_LT(cv::countNonZero(outer) - cv::countNonZero(inner), cv::countNonZero(inner) / 10);
  }
}

TEST(Overlay, ThumbnailContoursAreOnTheSilhouetteBorders) {
  Scene s;
  s.Evaluate();
  BoardOptions b = s.Board();
  const auto written = RunBoard(b);
  const fs::path dir = fs::path(b.out) / "overlays" / "TestMethod" / kSeq;
  for (int t : {0, 3, 5}) {
    EXPECT_TRUE(fs::exists(dir / FrameFileName(t, ".png"))) << t;
    EXPECT_NE(std::find(written.begin(), written.end(), (dir / FrameFileName(t, ".png")).string()), written.end());
  }
  EXPECT_FALSE(fs::exists(dir / FrameFileName(1, ".png")));
  for (int t : {0, 5}) {
    SCOPED_TRACE(t);
    const cv::Mat image = ReadImage(dir / FrameFileName(t, ".png"));
    const cv::Mat rgb = ReadImage(s.gt / kSeq / "rgb" / FrameFileName(t, ".png"));
    ASSERT_EQ(image.size(), rgb.size());  // 96 px wide: below the width cap, not scaled
    ASSERT_EQ(image.type(), CV_8UC3);
    // Independent silhouettes: the fixture's shifted mesh under the GT camera, and the GT mask.
    const cv::Mat pred = Rasterize(fx::GtCamera(t), PredictedWorldMesh(t, kOffset).vertices, fx::GtMesh(t).faces).Mask();
    const cv::Mat gt = ReadMask(s.gt / kSeq / "mask" / FrameFileName(t, ".png"));
    auto border = [](const cv::Mat& m, int x, int y) {
      if (!m.at<uchar>(y, x)) return false;
      for (auto [dx, dy] : {std::pair{1, 0}, {-1, 0}, {0, 1}, {0, -1}}) {
        const int u = x + dx, v = y + dy;
        if (u >= 0 && v >= 0 && u < m.cols && v < m.rows && !m.at<uchar>(v, u)) return true;
      }
      return false;
    };
    int pred_border = 0, gt_only_border = 0, far = 0;
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
        if (border(pred, x, y)) {
          ++pred_border;
          EXPECT_EQ(px, kPredContourColor) << x << "," << y;
        } else if (border(gt, x, y)) {
          ++gt_only_border;
          EXPECT_EQ(px, kGtContourColor) << x << "," << y;
        } else {
          bool near_border = false;
          for (int v = std::max(0, y - 2); v <= std::min(image.rows - 1, y + 2); ++v)
            for (int u = std::max(0, x - 2); u <= std::min(image.cols - 1, x + 2); ++u)
              near_border = near_border || border(pred, u, v) || border(gt, u, v);
          if (near_border) continue;
          ++far;
          EXPECT_EQ(px, rgb.at<cv::Vec3b>(y, x)) << x << "," << y;  // the GT frame, untouched
        }
      }
    EXPECT_GT(pred_border, 40);
    EXPECT_GT(gt_only_border, 10);  // shifted by 8 cm: the GT's left edge is its own
    EXPECT_GT(far, image.total() / 2);
  }
}

TEST(Overlay, LargeFramesAreScaledToTheWidthCap) {
  cv::Mat rgb(200, 400, CV_8UC3, cv::Scalar(10, 20, 30)), gt(200, 400, CV_8UC1, cv::Scalar(0)), pred = gt.clone();
  gt(cv::Rect(100, 50, 200, 100)).setTo(255);
  pred(cv::Rect(120, 50, 200, 100)).setTo(255);
  const cv::Mat t = DrawOverlay(rgb, gt, pred, 100);
  ASSERT_EQ(t.size(), cv::Size(100, 50));
  EXPECT_EQ(t.at<cv::Vec3b>(30, 25), kGtContourColor);    // GT left edge x = 100 / 4
  EXPECT_EQ(t.at<cv::Vec3b>(30, 30), kPredContourColor);  // predicted left edge x = 120 / 4
  EXPECT_EQ(t.at<cv::Vec3b>(30, 50), cv::Vec3b(10, 20, 30));
  EXPECT_EQ(DrawOverlay(rgb, gt, cv::Mat(), 100).at<cv::Vec3b>(30, 30), cv::Vec3b(10, 20, 30));
}

std::string Chromium() {
  for (const char* c : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(c)) return c;
  return "";
}

// The DOM of `html` after its scripts ran and its images loaded.
std::string RenderedDom(const fs::path& html, const std::string& hash, const fs::path& scratch) {
  const fs::path dom = scratch / "dom.html";
  const std::string cmd = Chromium() +
                          " --headless --no-sandbox --disable-gpu --disable-quic --no-first-run "
                          "--disable-background-networking --disable-component-update --disable-sync --user-data-dir=" +
                          (scratch / "profile").string() + " --virtual-time-budget=3000 --dump-dom 'file://" +
                          fs::absolute(html).string() + hash + "' > " + dom.string() + " 2>/dev/null";
  EXPECT_EQ(paw4d::testing::RunCommand(cmd), 0);
  return ReadFileBytes(dom);
}

size_t Count(const std::string& text, const std::string& needle) {
  size_t n = 0;
  for (size_t p = text.find(needle); p != std::string::npos; p = text.find(needle, p + 1)) ++n;
  return n;
}

TEST(Overlay, PageShowsOverlaysThatLoadInChromium) {
  if (Chromium().empty()) GTEST_SKIP() << "chromium not installed";
  Scene s;
  s.Evaluate();
  BoardOptions b = s.Board();
  b.overlays.format = OverlayFormat::kJpg;
  RunBoard(b);
  // The folder copied elsewhere: relative links keep working.
  const fs::path copy = s.tmp / "copied";
  fs::copy(b.out, copy, fs::copy_options::recursive);
  fs::remove_all(b.out);
  const std::string text = RenderedDom(copy / "index.html", std::string("#open=") + kSeq, s.tmp.path());
  ASSERT_NE(text.find("data-rendered=\"yes\""), std::string::npos) << text.substr(0, 2000);
  const size_t begin = text.find(std::string("data-sequence=\"") + kSeq + "\" open");
  ASSERT_NE(begin, std::string::npos) << "drill-down not opened by #open=";
  const std::string drill = text.substr(begin, text.find("</details>", begin) - begin);
  EXPECT_EQ(Count(drill, "<img class=\"overlay\""), 3u) << drill;
  // naturalWidth of each image once loaded (the page records it): the 96 px fixture frames.
  EXPECT_EQ(Count(drill, "data-loaded=\"96\""), 3u) << drill;
  EXPECT_EQ(Count(text, "data-broken"), 0u);
  EXPECT_NE(drill.find("src=\"overlays/TestMethod/foxA_walk_follow/000003.jpg\""), std::string::npos);
  EXPECT_NE(drill.find("frame 5</figcaption>"), std::string::npos);
}

// The board folder is replaced as a whole: a run that fails while writing its overlays leaves the
// previous board exactly as it was (no new table beside old overlays), and no staging folder.
TEST(Overlay, AFailedBoardLeavesThePreviousBoardUntouched) {
  Scene s;
  s.Evaluate();
  BoardOptions b = s.Board();
  b.overlays.frames = 2;
  RunBoard(b);
  const fs::path out(b.out);
  const std::string index_before = ReadFileBytes(out / "index.html"), table_before = ReadFileBytes(out / "leaderboard.md");
  fs::rename(s.gt, s.tmp / "gt_moved");
  b.title = "A different title";
  b.overlays.required = true;
  ExpectError<IoError>([&] { RunBoard(b); }, "dataset directory not found");
  EXPECT_EQ(ReadFileBytes(out / "index.html"), index_before);
  EXPECT_EQ(ReadFileBytes(out / "leaderboard.md"), table_before);
  for (const auto& entry : fs::directory_iterator(s.tmp.path()))
    EXPECT_EQ(entry.path().filename().string().find(".staging"), std::string::npos) << entry.path();
  // The working directory (or a folder above it) would be replaced under the user: refused.
  const fs::path cwd = fs::current_path();
  fs::current_path(s.tmp.path());
  b.out = ".";
  ExpectError<UsageError>([&] { RunBoard(b); }, "is the working directory or contains it");
  fs::current_path(cwd);
}

TEST(Overlay, MissingInputsWarnByDefaultAndFailWhenAskedFor) {
  Scene s;
  s.Evaluate();
  const fs::path moved = s.tmp / "gt_moved", moved_pred = s.tmp / "pred_moved";
  fs::rename(s.gt, moved);
  // Default: the page without overlays, no failure.
  BoardOptions b = s.Board();
  RunBoard(b);
  EXPECT_TRUE(fs::exists(fs::path(b.out) / "index.html"));
  EXPECT_FALSE(fs::exists(fs::path(b.out) / "overlays"));
  // Asked for explicitly: a clear error naming the directory.
  b.overlays.required = true;
  ExpectError<IoError>([&] { RunBoard(b); }, "dataset directory not found");
  ExpectError<IoError>([&] { RunBoard(b); }, (s.tmp / "gt").string());
  // --dataset tells where it went.
  b.overlays.dataset = moved.string();
  RunBoard(b);
  EXPECT_TRUE(fs::exists(fs::path(b.out) / "overlays/TestMethod" / kSeq / "000003.png"));
  // The prediction moved too: --pred NAME=DIR.
  fs::rename(s.pred, moved_pred);
  ExpectError<IoError>([&] { RunBoard(b); }, "prediction directory not found");
  b.overlays.predictions["TestMethod"] = moved_pred.string();
  EXPECT_NO_THROW(RunBoard(b));
  b.overlays.predictions["NoSuchMethod"] = moved_pred.string();
  ExpectError<UsageError>([&] { RunBoard(b); }, "no results file has method 'NoSuchMethod'");
  // --overlays 0 disables them whatever the paths.
  b.overlays.predictions.erase("NoSuchMethod");
  b.overlays.frames = 0;
  b.out = (s.tmp / "board0").string();
  RunBoard(b);
  EXPECT_FALSE(fs::exists(fs::path(b.out) / "overlays"));
}

// The command line: --dataset / --pred NAME=DIR, the default warning and the explicit error.
TEST(Overlay, CommandLine) {
  const std::string tool = paw4d::testing::ToolPath("paw4d-board");
  ASSERT_TRUE(fs::exists(tool)) << tool << " not built";
  Scene s;
  s.Evaluate();
  const fs::path moved = s.tmp / "gt_moved", moved_pred = s.tmp / "pred_moved", log = s.tmp / "log.txt";
  fs::rename(s.gt, moved);
  fs::rename(s.pred, moved_pred);
  const std::string base = tool + " " + s.results.string() + " --bootstrap 100 --overlay-format png --out ";
  auto run = [&](const std::string& out, const std::string& args) {
    return paw4d::testing::RunCommand(base + (s.tmp / out).string() + " " + args + " >" + log.string() + " 2>&1");
  };
  EXPECT_EQ(run("a", ""), 0) << ReadFileBytes(log);  // moved: a warning, the page without overlays
  EXPECT_NE(ReadFileBytes(log).find("no overlay frames for 1 of 1 methods"), std::string::npos) << ReadFileBytes(log);
  EXPECT_FALSE(fs::exists(s.tmp / "a" / "overlays"));
  EXPECT_EQ(run("b", "--overlays 2"), 1);  // asked for: an error naming the directory
  EXPECT_NE(ReadFileBytes(log).find("dataset directory not found"), std::string::npos) << ReadFileBytes(log);
  EXPECT_EQ(run("c", "--overlays 2 --dataset " + moved.string() + " --pred TestMethod=" + moved_pred.string()), 0)
      << ReadFileBytes(log);
  EXPECT_TRUE(fs::exists(s.tmp / "c/overlays/TestMethod" / kSeq / "000005.png"));
  EXPECT_FALSE(fs::exists(s.tmp / "c/overlays/TestMethod" / kSeq / "000003.png"));  // 2 frames: 0 and 5
  EXPECT_EQ(run("d", "--pred TestMethod"), 2);  // not NAME=DIR: usage error
}

TEST(Overlay, MissingPredictedFrameShowsGtContourOnly) {
  Scene s;
  s.Evaluate();
  fs::remove(s.pred / kSeq / "mesh" / "000003.ply");
  BoardOptions b = s.Board();
  RunBoard(b);
  const cv::Mat image = ReadImage(fs::path(b.out) / "overlays/TestMethod" / kSeq / "000003.png");
  const cv::Mat gt = ReadMask(s.gt / kSeq / "mask" / "000003.png");
  const cv::Mat border = MaskBorder(gt);
  int magenta = 0, green = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) {
      magenta += image.at<cv::Vec3b>(y, x) == kPredContourColor;
      green += border.at<uchar>(y, x) && image.at<cv::Vec3b>(y, x) == kGtContourColor;
    }
  EXPECT_EQ(magenta, 0);
  EXPECT_EQ(green, cv::countNonZero(border));
  EXPECT_NE(ReadFileBytes(fs::path(b.out) / "index.html").find("\"predicted\":false"), std::string::npos);
}

}  // namespace
}  // namespace paw4d::board
