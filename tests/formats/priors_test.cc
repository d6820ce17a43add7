// formats/priors.h: the one reader and the one writer of PRIORS/manifest.json
// (docs/formats/priors.md). Round trips in the documented key order, a merge that keeps an older
// directory's version and records, and one-line errors naming the file on bad input.
#include "formats/priors.h"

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

// A simulated priors manifest as paw4d-gen priors writes it: "simulated", one sequence with its
// sizes, a "simulation" record and two kinds.
PriorsManifest Simulated() {
  PriorsManifest m;
  m.records["simulated"] = true;
  PriorsSequence& s = m.FindOrAdd("foxA_walk_follow");
  s.num_frames = 24;
  s.image_width = 160;
  s.image_height = 120;
  s.records["simulation"] = Json{{"level", 1.0}, {"seed", 0}};
  s.priors["cameras"] = PriorEntry(Json{{"source", "simulated"}, {"file", "cameras.json"}}, "paw4d-gen", Json::object());
  s.priors["masks"] = PriorEntry(Json{{"source", "simulated"}, {"directory", "masks"}}, "paw4d-gen", Json::object());
  return m;
}

TEST(PriorsManifest, RoundTripInDocumentedKeyOrder) {
  TempDir dir;
  const Json options{{"kind", "simulated"}, {"seed", 0}};
  WritePriorsManifest(dir.path(), Simulated(), "paw4d-gen", options);
  const Json file = ReadJson(dir / "manifest.json");
  EXPECT_EQ(Keys(file), (std::vector<std::string>{"format", "format_version", "tool", "options", "simulated", "sequences"}));
  EXPECT_EQ(file["format"], kPriorsFormat);
  EXPECT_EQ(file["format_version"], kPriorsFormatVersion);
  EXPECT_EQ(file["tool"]["name"], "paw4d-gen");
  EXPECT_EQ(file["options"], options);
  EXPECT_EQ(Keys(file["sequences"]["foxA_walk_follow"]),
            (std::vector<std::string>{"num_frames", "image_width", "image_height", "simulation", "priors"}));
  EXPECT_EQ(Keys(file["sequences"]["foxA_walk_follow"]["priors"]["cameras"]),
            (std::vector<std::string>{"source", "file", "tool", "options"}));

  const PriorsManifest m = ReadPriorsManifest(dir.path());
  EXPECT_EQ(m.format_version, kPriorsFormatVersion);
  EXPECT_EQ(m.sha256, Sha256File(dir / "manifest.json"));
  EXPECT_EQ(m.records, Json({{"simulated", true}}));
  ASSERT_EQ(m.sequences.size(), 1u);
  const PriorsSequence* s = m.Find("foxA_walk_follow");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->num_frames, 24);
  EXPECT_EQ(s->image_width, 160);
  EXPECT_EQ(s->image_height, 120);
  EXPECT_TRUE(s->Has("masks"));
  EXPECT_FALSE(s->Has("depth"));
  EXPECT_EQ(s->records, Simulated().sequences[0].records);
  EXPECT_EQ(s->priors, Simulated().sequences[0].priors);
  EXPECT_EQ(m.Find("dogB_run_orbit"), nullptr);
  // Writing what was read gives the same bytes.
  TempDir again;
  WritePriorsManifest(again.path(), m, "paw4d-gen", options);
  EXPECT_EQ(ReadFileBytes(again / "manifest.json"), ReadFileBytes(dir / "manifest.json"));
}

TEST(PriorsManifest, MergeKeepsAnOlderVersionAndLeavesUnstatedSizesOut) {
  TempDir dir;
  PriorsManifest m = Simulated();
  m.format_version = "1.1.0";  // an older directory
  PriorsSequence& dog = m.FindOrAdd("dogB_run_orbit");
  dog.priors["reference_mesh"] = PriorEntry(Json{{"file", "reference_mesh.ply"}}, "paw4d-import", Json::object());
  EXPECT_EQ(&m.FindOrAdd("dogB_run_orbit"), &dog);  // found, not added twice
  WritePriorsManifest(dir.path(), m, "paw4d-import", Json::object());
  const Json file = ReadJson(dir / "manifest.json");
  EXPECT_EQ(file["format_version"], "1.1.0");
  EXPECT_EQ(Keys(file["sequences"]), (std::vector<std::string>{"foxA_walk_follow", "dogB_run_orbit"}));
  EXPECT_EQ(Keys(file["sequences"]["dogB_run_orbit"]), std::vector<std::string>{"priors"});
  const PriorsSequence* read = ReadPriorsManifest(dir.path()).Find("dogB_run_orbit");
  ASSERT_NE(read, nullptr);
  EXPECT_EQ(read->num_frames, 0);  // not stated
}

TEST(PriorsManifest, BadInputIsOneLineNamingTheFile) {
  TempDir dir;
  const fs::path file = dir / "manifest.json";
  auto write = [&](const std::function<void(Json&)>& edit) {
    Json m = PriorsManifestJson(Simulated(), "test", Json::object());
    edit(m);
    WriteJson(file, m);
  };
  auto read = [&] { ReadPriorsManifest(dir.path()); };
  auto expect_line = [&](const std::string& line, const std::string& what) { ExpectOneLineNaming(line, file, what); };
  ExpectHeaderChecks(file, PriorsManifestJson(Simulated(), "test", Json::object()), read, "paw4d.dataset");
  write([](Json& m) { m.erase("sequences"); });
  expect_line(ErrorLine<FormatError>(read), "sequences");
  write([](Json& m) { m["sequences"] = Json::array(); });
  expect_line(ErrorLine<FormatError>(read), "sequences");
  write([](Json& m) { m["sequences"]["foxA_walk_follow"]["num_frames"] = "24"; });
  expect_line(ErrorLine<FormatError>(read), "num_frames");
  write([](Json& m) { m["sequences"]["foxA_walk_follow"]["image_width"] = 0; });
  expect_line(ErrorLine<FormatError>(read), "image_width");
  write([](Json& m) { m["sequences"]["foxA_walk_follow"]["priors"] = Json::array(); });
  expect_line(ErrorLine<FormatError>(read), "priors");
  write([](Json& m) { m["sequences"]["foxA_walk_follow"]["priors"]["masks"] = "masks"; });
  expect_line(ErrorLine<FormatError>(read), "priors.masks");
}

TEST(PriorsManifest, WriterRefusesWhatTheReaderWouldRefuse) {
  PriorsManifest m = Simulated();
  m.sequences.push_back(m.sequences[0]);  // a sequence twice
  EXPECT_THROW(PriorsManifestJson(m, "test", Json::object()), InternalError);
  m = Simulated();
  m.records["sequences"] = Json::object();  // a manifest field among the records
  EXPECT_THROW(PriorsManifestJson(m, "test", Json::object()), InternalError);
  m = Simulated();
  m.sequences[0].records["num_frames"] = 3;  // a sequence field among its records
  EXPECT_THROW(PriorsManifestJson(m, "test", Json::object()), InternalError);
  m = Simulated();
  m.sequences[0].image_height = -1;
  EXPECT_THROW(PriorsManifestJson(m, "test", Json::object()), InternalError);
}

}  // namespace
}  // namespace paw4d::formats
