// formats/dataset.h: the one reader and the one writer of DATASET/manifest.json and
// DATASET/<seq>/meta.json (docs/formats/dataset.md). Round trips, the key order of the
// annotated examples, and one-line errors naming the file on bad input.
#include "formats/dataset.h"

#include <functional>

#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/version.h"
#include "tests/formats/format_test_util.h"
#include "tests/test_util.h"

namespace paw4d::formats {
namespace {

using paw4d::testing::TempDir;
using testing::ErrorLine;
using testing::ExpectHeaderChecks;
using testing::ExpectOneLineNaming;
using testing::Keys;

std::vector<DatasetSequence> TwoSequences() {
  return {{"foxA_walk_follow", "fox", "follow", "eval", 24, 24.0}, {"dogB_run_orbit", "dog", "orbit", "ablation", 12, 30.0}};
}

SequenceMeta FoxMeta() {
  SequenceMeta m;
  m.sequence = TwoSequences()[0];
  m.width = 160;
  m.height = 120;
  m.records = Json{{"source", {{"name", "foxA_walk"}, {"object_id", "foxA"}}},
                   {"texture", {{"name", "coat"}}},
                   {"blender_version", "3.4.1"},
                   {"files", {{"rgb/000000.png", "ab"}}}};
  return m;
}

TEST(DatasetManifest, RoundTripInDocumentedKeyOrder) {
  TempDir dir;
  const Json files{{"plan.json", "9c1e"}, {"foxA_walk_follow/meta.json", "5b0d"}};
  WriteDatasetManifest(dir.path(), "paw4d-gen", Json{{"plan_sha256", "9c1e"}}, TwoSequences(), files);
  const DatasetManifest d = ReadDatasetManifest(dir.path());
  ASSERT_EQ(d.sequences.size(), 2u);
  const std::vector<DatasetSequence> written = TwoSequences();
  for (size_t i = 0; i < 2; ++i) {
    const DatasetSequence& want = written[i];
    EXPECT_EQ(d.sequences[i].name, want.name);
    EXPECT_EQ(d.sequences[i].species, want.species);
    EXPECT_EQ(d.sequences[i].camera_mode, want.camera_mode);
    EXPECT_EQ(d.sequences[i].split, want.split);
    EXPECT_EQ(d.sequences[i].num_frames, want.num_frames);
    EXPECT_EQ(d.sequences[i].fps, want.fps);
  }
  EXPECT_EQ(d.format_version, kDatasetFormatVersion);
  EXPECT_EQ(d.sha256, Sha256File(dir / "manifest.json"));
  EXPECT_EQ(d.json["num_sequences"], 2);
  EXPECT_EQ(d.json["num_frames"], 36);  // 24 + 12
  EXPECT_EQ(d.json["files"], files);
  EXPECT_EQ(Keys(d.json), (std::vector<std::string>{"format", "format_version", "tool", "options", "num_sequences",
                                                    "num_frames", "sequences", "files"}));
  EXPECT_EQ(Keys(d.json["sequences"][0]),
            (std::vector<std::string>{"name", "species", "camera_mode", "split", "num_frames", "fps"}));
  // The fps stays a floating-point number in the file ("24.0"), as the generator has always written it.
  EXPECT_NE(ReadFileBytes(dir / "manifest.json").find("\"fps\": 24.0"), std::string::npos);
  // Lookups.
  ASSERT_NE(d.Find("dogB_run_orbit"), nullptr);
  EXPECT_EQ(d.Find("dogB_run_orbit")->num_frames, 12);
  EXPECT_EQ(d.Find("catC_sit_fixed"), nullptr);
  ASSERT_EQ(d.InSplit(Split::kEval).size(), 1u);
  EXPECT_EQ(d.InSplit(Split::kEval)[0].name, "foxA_walk_follow");
  EXPECT_EQ(d.InSplit(Split::kAll)[0].name, "dogB_run_orbit");  // sorted by name
  EXPECT_TRUE(InSplit(d.sequences[1], Split::kAblation));
  EXPECT_FALSE(InSplit(d.sequences[1], Split::kEval));
}

TEST(DatasetManifest, BadInputIsOneLineNamingTheFile) {
  TempDir dir;
  const fs::path file = dir / "manifest.json";
  auto write = [&](const std::function<void(Json&)>& edit) {
    Json m = DatasetManifestJson("test", Json::object(), TwoSequences(), Json::object());
    edit(m);
    WriteJson(file, m);
  };
  auto read = [&] { ReadDatasetManifest(dir.path()); };
  auto expect_line = [&](const std::string& line, const std::string& what) { ExpectOneLineNaming(line, file, what); };
  ExpectHeaderChecks(file, DatasetManifestJson("test", Json::object(), TwoSequences(), Json::object()), read,
                     "paw4d.prediction");
  write([](Json& m) { m["sequences"][1].erase("num_frames"); });
  expect_line(ErrorLine<FormatError>(read), "num_frames");
  write([](Json& m) { m["sequences"][0]["fps"] = "24"; });
  expect_line(ErrorLine<FormatError>(read), "fps");
  write([](Json& m) { m["sequences"] = Json::object(); });
  expect_line(ErrorLine<FormatError>(read), "sequences");
  write([](Json& m) { m["sequences"][1]["name"] = "foxA_walk_follow"; });
  expect_line(ErrorLine<FormatError>(read), "listed twice");
  write([](Json& m) { m["sequences"][0]["num_frames"] = 0; });
  expect_line(ErrorLine<FormatError>(read), "num_frames 0");
  // A newer minor version is read (with a warning).
  write([](Json& m) { m["format_version"] = "1.9.0"; });
  EXPECT_EQ(ReadDatasetManifest(dir.path()).format_version, "1.9.0");
}

TEST(DatasetManifest, WriterRefusesWhatTheReaderWouldRefuse) {
  std::vector<DatasetSequence> s = TwoSequences();
  s[0].fps = 0;
  EXPECT_THROW(DatasetManifestJson("test", Json::object(), s, Json::object()), InternalError);
  s = TwoSequences();
  s[1].species.clear();
  EXPECT_THROW(DatasetManifestJson("test", Json::object(), s, Json::object()), InternalError);
}

TEST(SequenceMeta, RoundTripInDocumentedKeyOrder) {
  TempDir dir;
  const SequenceMeta written = FoxMeta();
  WriteSequenceMeta(dir.path(), written);
  const SequenceMeta m = ReadSequenceMeta(dir.path());
  EXPECT_EQ(m.sequence.name, "foxA_walk_follow");
  EXPECT_EQ(m.sequence.species, "fox");
  EXPECT_EQ(m.sequence.camera_mode, "follow");
  EXPECT_EQ(m.sequence.split, "eval");
  EXPECT_EQ(m.sequence.num_frames, 24);
  EXPECT_EQ(m.sequence.fps, 24.0);
  EXPECT_EQ(m.width, 160);
  EXPECT_EQ(m.height, 120);
  EXPECT_EQ(m.records, written.records);
  EXPECT_EQ(Keys(m.records), (std::vector<std::string>{"source", "texture", "blender_version", "files"}));
  EXPECT_EQ(m.format_version, kDatasetFormatVersion);
  EXPECT_EQ(m.path, dir / "meta.json");
  EXPECT_EQ(m.sha256, Sha256File(dir / "meta.json"));
  EXPECT_FALSE(m.IsCaptured());
  EXPECT_EQ(m.Record("source")["object_id"], "foxA");
  EXPECT_EQ(m.Record("capture"), Json::object());
  EXPECT_EQ(m.Record("blender_version"), Json::object());  // not an object
  // The file: the common fields first, in the order of the annotated example, then the records.
  const Json file = ReadJson(dir / "meta.json");
  EXPECT_EQ(Keys(file), (std::vector<std::string>{"format", "format_version", "name", "species", "camera_mode", "split",
                                                  "fps", "num_frames", "width", "height", "source", "texture",
                                                  "blender_version", "files"}));
  EXPECT_EQ(file["format"], kSequenceMetaFormat);
  // Writing what was read gives the same bytes.
  TempDir again;
  WriteSequenceMeta(again.path(), m);
  EXPECT_EQ(ReadFileBytes(again / "meta.json"), ReadFileBytes(dir / "meta.json"));
}

TEST(SequenceMeta, CapturedSequence) {
  TempDir dir;
  SequenceMeta m = FoxMeta();
  m.records = Json{{"capture", {{"kind", "real"}, {"depth", false}}}, {"files", Json::object()}};
  WriteSequenceMeta(dir.path(), m);
  EXPECT_TRUE(ReadSequenceMeta(dir.path()).IsCaptured());
}

TEST(SequenceMeta, BadInputIsOneLineNamingTheFile) {
  TempDir dir;
  const fs::path file = dir / "meta.json";
  auto write = [&](const std::function<void(Json&)>& edit) {
    Json m = SequenceMetaJson(FoxMeta());
    edit(m);
    WriteJson(file, m);
  };
  auto read = [&] { ReadSequenceMeta(dir.path()); };
  auto expect_line = [&](const std::string& line, const std::string& what) { ExpectOneLineNaming(line, file, what); };
  ExpectHeaderChecks(file, SequenceMetaJson(FoxMeta()), read, "paw4d.dataset");
  for (const char* key : {"name", "species", "camera_mode", "split", "fps", "num_frames", "width", "height"}) {
    write([&](Json& m) { m.erase(key); });
    expect_line(ErrorLine<FormatError>(read), key);
  }
  write([](Json& m) { m["width"] = "160"; });
  expect_line(ErrorLine<FormatError>(read), "width");
  write([](Json& m) { m["species"] = ""; });
  expect_line(ErrorLine<FormatError>(read), "species");
  write([](Json& m) { m["height"] = 0; });
  expect_line(ErrorLine<FormatError>(read), "160x0");
  write([](Json& m) { m["fps"] = -1.0; });
  expect_line(ErrorLine<FormatError>(read), "fps -1");
}

TEST(SequenceMeta, WriterRefusesWhatTheReaderWouldRefuse) {
  SequenceMeta m = FoxMeta();
  m.width = 0;
  EXPECT_THROW(SequenceMetaJson(m), InternalError);
  m = FoxMeta();
  m.records["num_frames"] = 3;  // a common field among the records
  EXPECT_THROW(SequenceMetaJson(m), InternalError);
  m = FoxMeta();
  m.sequence.split.clear();
  EXPECT_THROW(SequenceMetaJson(m), InternalError);
}

TEST(SequenceMeta, FileHashesCoverEveryFileButMetaJsonSorted) {
  TempDir dir;
  fs::create_directories(dir / "rgb");
  WriteFileAtomic(dir / "rgb" / "000001.png", "b");
  WriteFileAtomic(dir / "rgb" / "000000.png", "a");
  WriteFileAtomic(dir / "cameras.json", "{}");
  WriteFileAtomic(dir / "meta.json", "{}");
  const Json files = SequenceFileHashes(dir.path());
  EXPECT_EQ(Keys(files), (std::vector<std::string>{"cameras.json", "rgb/000000.png", "rgb/000001.png"}));
  EXPECT_EQ(files["rgb/000000.png"], Sha256Bytes("a"));
}

TEST(Split, ParsedOnceIntoTheEnum) {
  EXPECT_EQ(ParseSplit("eval"), Split::kEval);
  EXPECT_EQ(ParseSplit("ablation"), Split::kAblation);
  EXPECT_EQ(ParseSplit("all"), Split::kAll);
  EXPECT_THROW(ParseSplit("train"), UsageError);
  for (Split s : {Split::kEval, Split::kAblation, Split::kAll}) EXPECT_EQ(ParseSplit(SplitName(s)), s);
}

}  // namespace
}  // namespace paw4d::formats
