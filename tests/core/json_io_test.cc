// Tests of JSON files and manifests (core/json_io.h): version policy, typed access errors and
// full-precision round trips.
#include "core/json_io.h"

#include <cmath>
#include <fstream>
#include <limits>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/log.h"
#include "core/version.h"
#include "tests/test_util.h"

namespace paw4d {
namespace {

using testing::TempDir;

template <typename E, typename F>
std::string ExpectError(F&& fn, const std::string& needle) {
  try {
    fn();
    ADD_FAILURE() << "expected an error containing '" << needle << "'";
  } catch (const E& e) {
    EXPECT_NE(e.OneLine().find(needle), std::string::npos) << e.OneLine();
    return e.OneLine();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
  return {};
}

Json Manifest(const std::string& version) {
  Json m = MakeManifest("paw4d.dataset", version, "paw4d-test", {{"seed", 7}});
  return m;
}

TEST(JsonIoTest, MakeManifestHasTheDocumentedFields) {
  Json m = MakeManifest("paw4d.results", "1.2.0", "paw4d-eval", {{"threads", 2}});
  EXPECT_EQ(m["format"], "paw4d.results");
  EXPECT_EQ(m["format_version"], "1.2.0");
  EXPECT_EQ(m["tool"]["name"], "paw4d-eval");
  EXPECT_EQ(m["tool"]["version"], ToolkitVersion());
  EXPECT_EQ(m["tool"]["git"], GitHash());
  EXPECT_EQ(m["options"]["threads"], 2);
  // Insertion order is kept (ordered_json): format first.
  EXPECT_EQ(m.begin().key(), "format");
}

TEST(JsonIoTest, SameMajorIsAccepted) {
  SemVer v = CheckManifest(Manifest("1.0.3"), "paw4d.dataset", "1.0.0", "m.json");
  EXPECT_EQ(v.major, 1);
  EXPECT_EQ(v.minor, 0);
  EXPECT_EQ(v.patch, 3);
  // An older minor is read silently.
  ::testing::internal::CaptureStderr();
  CheckManifest(Manifest("1.1.0"), "paw4d.dataset", "1.4.0", "m.json");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");
}

TEST(JsonIoTest, NewerMinorWarns) {
  LogLevel saved = GetLogLevel();
  SetLogLevel(LogLevel::kInfo);
  ::testing::internal::CaptureStderr();
  SemVer v = CheckManifest(Manifest("1.3.0"), "paw4d.dataset", "1.0.0", "dir/manifest.json");
  std::string err = ::testing::internal::GetCapturedStderr();
  SetLogLevel(saved);
  EXPECT_EQ(v.minor, 3);
  EXPECT_NE(err.find("[warning]"), std::string::npos) << err;
  EXPECT_NE(err.find("dir/manifest.json"), std::string::npos) << err;
  EXPECT_NE(err.find("1.3.0 is newer than 1.0.0"), std::string::npos) << err;
}

TEST(JsonIoTest, OtherMajorIsRefusedWithWhatToDo) {
  std::string newer = ExpectError<FormatError>(
      [] { CheckManifest(Manifest("2.0.0"), "paw4d.dataset", "1.0.0", "m.json"); },
      "m.json: paw4d.dataset format version 2.0.0 is not readable by this tool (reads 1.x)");
  EXPECT_NE(newer.find("upgrade the PAW4D toolkit"), std::string::npos) << newer;
  std::string older = ExpectError<FormatError>(
      [] { CheckManifest(Manifest("0.9.0"), "paw4d.dataset", "1.0.0", "m.json"); }, "0.9.0 is not readable");
  EXPECT_NE(older.find("regenerate"), std::string::npos) << older;
}

TEST(JsonIoTest, WrongFormatOrBadVersionString) {
  ExpectError<FormatError>([] { CheckManifest(Manifest("1.0.0"), "paw4d.results", "1.0.0", "m.json"); },
                           "format is 'paw4d.dataset', expected 'paw4d.results'");
  for (const char* bad : {"1.0", "1.0.0.0", "v1.0.0", "1.x.0", "-1.0.0", "1.0.0-rc1", ""})
    ExpectError<FormatError>([&] { CheckManifest(Manifest(bad), "paw4d.dataset", "1.0.0", "m.json"); },
                             "is not MAJOR.MINOR.PATCH");
  Json no_version = Manifest("1.0.0");
  no_version.erase("format_version");
  ExpectError<FormatError>([&] { CheckManifest(no_version, "paw4d.dataset", "1.0.0", "m.json"); },
                           "key 'format_version': missing");
  Json number_version = Manifest("1.0.0");
  number_version["format_version"] = 1.0;
  ExpectError<FormatError>([&] { CheckManifest(number_version, "paw4d.dataset", "1.0.0", "m.json"); },
                           "key 'format_version': wrong type");
}

TEST(JsonIoTest, ParseSemVer) {
  SemVer v = ParseSemVer("10.20.30");
  EXPECT_EQ(v.major, 10);
  EXPECT_EQ(v.minor, 20);
  EXPECT_EQ(v.patch, 30);
  EXPECT_EQ(v.ToString(), "10.20.30");
  EXPECT_THROW(ParseSemVer("1..2"), FormatError);
}

TEST(JsonIoTest, ReadManifestFromFile) {
  TempDir dir;
  WriteJson(dir / "manifest.json", Manifest("1.0.0"));
  Json m = ReadManifest(dir / "manifest.json", "paw4d.dataset", "1.0.0");
  EXPECT_EQ(m["options"]["seed"], 7);
  WriteJson(dir / "v2.json", Manifest("2.1.0"));
  ExpectError<FormatError>([&] { ReadManifest(dir / "v2.json", "paw4d.dataset", "1.0.0"); },
                           (dir / "v2.json").string() + ": paw4d.dataset format version 2.1.0");
}

TEST(JsonIoTest, JsonGetErrorsNameFileAndKey) {
  Json cam = {{"fx", 500.0}, {"name", "cam0"}};
  EXPECT_EQ(JsonGet<double>(cam, "fx", "c.json"), 500.0);
  EXPECT_EQ(JsonGet<std::string>(cam, "name", "c.json"), "cam0");
  ExpectError<FormatError>([&] { JsonGet<double>(cam, "fy", "c.json"); }, "c.json: key 'fy': missing");
  ExpectError<FormatError>([&] { JsonGet<double>(cam, "name", "c.json"); }, "c.json: key 'name': wrong type");
  ExpectError<FormatError>([&] { JsonGet<double>(Json::array({1, 2}), "fx", "c.json"); },
                           "key 'fx': parent is not a JSON object");
}

TEST(JsonIoTest, ReadJsonErrors) {
  TempDir dir;
  EXPECT_THROW(ReadJson(dir / "missing.json"), IoError);
  std::ofstream(dir / "bad.json") << "{\"a\": 1,\n \"b\": }";
  ExpectError<FormatError>([&] { ReadJson(dir / "bad.json"); }, "bad.json: invalid JSON at byte");
  std::ofstream(dir / "truncated.json") << "{\"a\": [1, 2";
  EXPECT_THROW(ReadJson(dir / "truncated.json"), FormatError);
}

TEST(JsonIoTest, WriteJsonRoundTripsDoublesExactly) {
  TempDir dir;
  const double values[] = {0.1,
                           1.0 / 3.0,
                           M_PI,
                           -2.5e-300,
                           1.7976931348623157e308,
                           std::numeric_limits<double>::denorm_min(),
                           123456789.123456789,
                           -0.0,
                           std::nextafter(1.0, 2.0)};
  Json j;
  j["values"] = Json::array();
  for (double v : values) j["values"].push_back(v);
  j["int"] = int64_t{9007199254740993};  // 2^53 + 1: not representable as double
  j["text"] = "unicode ok: µm";
  WriteJson(dir / "v.json", j);
  std::string text = ReadFileBytes(dir / "v.json");
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(text.substr(0, 14), "{\n  \"values\": ");  // 2-space indent, insertion order
  Json back = ReadJson(dir / "v.json");
  for (std::size_t i = 0; i < std::size(values); ++i) {
    double r = back["values"][i].get<double>();
    EXPECT_EQ(r, values[i]) << i;
    EXPECT_EQ(std::signbit(r), std::signbit(values[i])) << i;
  }
  EXPECT_EQ(back["int"].get<int64_t>(), 9007199254740993);
  EXPECT_EQ(back["text"], "unicode ok: µm");
  // Atomic: only the file itself in the folder.
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir.path())) files += entry.is_regular_file();
  EXPECT_EQ(files, 1);
}

}  // namespace
}  // namespace paw4d
