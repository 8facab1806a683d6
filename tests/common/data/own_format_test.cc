#include "common/data/own_format.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/data/csv/csv.h"
#include "common/data/mannersdb.h"
#include "common/data/twin.h"
#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

using testing::TempDir;

void ExpectSameDataset(const Dataset& a, const Dataset& b) {
  EXPECT_EQ(a.kind, b.kind);
  EXPECT_EQ(a.normalized, b.normalized);
  EXPECT_EQ(a.synthetic, b.synthetic);
  ASSERT_EQ(a.scenes.size(), b.scenes.size());
  for (size_t i = 0; i < a.scenes.size(); ++i) {
    EXPECT_EQ(a.scenes[i].id, b.scenes[i].id);
    EXPECT_EQ(a.scenes[i].robot, b.scenes[i].robot);
    for (int f = 0; f < core::kSceneFeatureCount; ++f) {
      // Bitwise equality: lossless.
      ASSERT_EQ(a.scenes[i].features[f], b.scenes[i].features[f]) << "scene " << i << " feature " << f;
    }
  }
  ASSERT_EQ(a.annotations.size(), b.annotations.size());
  for (size_t i = 0; i < a.annotations.size(); ++i) {
    const auto &x = a.annotations[i], &y = b.annotations[i];
    ASSERT_EQ(x.scene_index, y.scene_index);
    ASSERT_EQ(x.scores, y.scores);
    ASSERT_EQ(x.annotator_id, y.annotator_id);
    ASSERT_EQ(x.explanation.has_value(), y.explanation.has_value());
    if (x.explanation) {
      ASSERT_EQ(*x.explanation, *y.explanation);
    }
    ASSERT_EQ(x.explanation_text, y.explanation_text);
  }
}

// A MANNERS-DB+ dataset with awkward values: non-representable decimals,
// text with commas, quotes and line breaks, a missing explanation.
Dataset Awkward() {
  TwinOptions o;
  o.scenes_per_robot = 5;
  o.scene_source = SceneSource::kGenerate;
  auto t = GenerateTwin(o);
  Dataset ds = *t;
  ds.scenes[0].features[8] = 2.2330419999999997;
  ds.scenes[0].features[9] = 1.0 / 3.0;
  ds.annotations[0].explanation_text = "Too close, \"really\"\nand loud.";
  ds.annotations[1].explanation.reset();
  ds.annotations[1].explanation_text.clear();
  ds.annotations[2].scores[3] = 2.5;  // non-integer scores are allowed
  (*ds.annotations[2].explanation)[0] = 0.123456789012345;  // a generated E'
  ds.annotations[3].annotator_id = "";
  return ds;
}

TEST(OwnFormat, CsvRoundTripIsLossless) {
  TempDir dir;
  const Dataset ds = Awkward();
  ASSERT_TRUE(WriteDataset(ds, dir.File("a.csv")).ok());
  auto back = ReadDataset(dir.File("a.csv"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ExpectSameDataset(ds, *back);
  // Writing again gives the same bytes.
  ASSERT_TRUE(WriteDataset(*back, dir.File("b.csv")).ok());
  EXPECT_EQ(*ReadFileToString(dir.File("a.csv")), *ReadFileToString(dir.File("b.csv")));
}

TEST(OwnFormat, JsonlRoundTripIsLossless) {
  TempDir dir;
  const Dataset ds = Awkward();
  ASSERT_TRUE(WriteDataset(ds, dir.File("a.jsonl")).ok());
  auto back = ReadDataset(dir.File("a.jsonl"));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ExpectSameDataset(ds, *back);
  ASSERT_TRUE(WriteDataset(*back, dir.File("b.jsonl")).ok());
  EXPECT_EQ(*ReadFileToString(dir.File("a.jsonl")), *ReadFileToString(dir.File("b.jsonl")));
}

TEST(OwnFormat, RealMannersDbRoundTripsThroughBothFormats) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  TempDir dir;
  for (const char* name : {"not_normallized.csv", "data_test.csv"}) {
    auto real = ReadDataset(testing::MannersDbFile(name));  // auto-detected MANNERS-DB layout
    ASSERT_TRUE(real.ok()) << real.status().ToString();
    EXPECT_EQ(*DetectFormat(testing::MannersDbFile(name)), FileFormat::kMannersDbCsv);
    for (const char* out : {"r.csv", "r.jsonl"}) {
      ASSERT_TRUE(WriteDataset(*real, dir.File(out)).ok());
      auto back = ReadDataset(dir.File(out));
      ASSERT_TRUE(back.ok()) << back.status().ToString();
      ExpectSameDataset(*real, *back);
    }
    EXPECT_EQ(*DetectFormat(dir.File("r.csv")), FileFormat::kOwnCsv);
  }
}

TEST(OwnFormat, HeaderNamesSlotEightForMannersDb) {
  const auto h = OwnCsvHeader(core::DatasetKind::kMannersDb);
  EXPECT_NE(std::find(h.begin(), h.end(), "cleaning_or_starting_conversation"), h.end());
  const auto p = OwnCsvHeader(core::DatasetKind::kMannersDbPlus);
  EXPECT_NE(std::find(p.begin(), p.end(), "starting_conversation"), p.end());
  EXPECT_EQ(p.size(), h.size() + 1);
}

std::string CsvWithCell(const std::string& column, const std::string& value) {
  const Dataset ds = Awkward();
  auto table = CsvTableFromText(DatasetToCsv(ds), "x");
  std::string out = CsvLine(table->header);
  const int col = *table->Column(column);
  for (size_t r = 0; r < table->rows.size(); ++r) {
    auto fields = table->rows[r].fields;
    if (r == 2) fields[col] = value;
    out += CsvLine(fields);
  }
  return out;
}

TEST(OwnFormat, CsvErrorsNameLineAndColumn) {
  TempDir dir;
  struct Case {
    std::string column, value, expect;
  };
  // Row index 2 is on line 4 unless an earlier text spans lines (row 0 has a
  // two-line explanation), so it starts on line 5.
  const std::vector<Case> cases = {
      {"carry_drinks", "7", ":5: column 'carry_drinks' (37): '7' is not a score in 1..5"},
      {"distance_to_closest_human", "abc", "column 'distance_to_closest_human' (13): 'abc' is not a number"},
      {"music_playing", "nan", "column 'music_playing' (31): 'nan' is not a finite number"},
      {"robot", "r2d2", "column 'robot' (2): 'r2d2' is not a robot"},
      {"safety", "", "column 'safety' (43): '' is empty while other explanation labels are set"},
      {"crowd", "1.5", "column 'crowd' (48): '1.5' is not an encoded label in [0, 1]"},
      {"synthetic", "maybe", "column 'synthetic' (51): 'maybe' is not true or false"},
  };
  for (const auto& c : cases) {
    auto ds = DatasetFromOwnCsv(CsvWithCell(c.column, c.value), "f.csv");
    ASSERT_FALSE(ds.ok()) << c.column;
    EXPECT_NE(ds.status().message().find(c.expect), std::string::npos) << ds.status().message();
    EXPECT_NE(ds.status().message().find("f.csv:5:"), std::string::npos) << ds.status().message();
  }
  // Missing column.
  std::string text = DatasetToCsv(Awkward());
  text.replace(text.find("carry_drinks"), 12, "carry_drinkz");
  auto missing = DatasetFromOwnCsv(text, "f.csv");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("f.csv:1: missing column 'carry_drinks'"), std::string::npos);
  // Short row.
  text = DatasetToCsv(Awkward());
  text += "x,pepper\n";
  auto short_row = DatasetFromOwnCsv(text, "f.csv");
  ASSERT_FALSE(short_row.ok());
  EXPECT_NE(short_row.status().message().find("row has 2 fields, expected 51"), std::string::npos)
      << short_row.status().message();
}

TEST(OwnFormat, ScenesMustAgreeAcrossRows) {
  // Row index 2 belongs to the same scene as rows 0 and 1.
  const Dataset ds = Awkward();
  ASSERT_EQ(ds.annotations[2].scene_index, ds.annotations[0].scene_index);
  auto bad = DatasetFromOwnCsv(CsvWithCell("number_of_animals", "3"), "f.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("column 'number_of_animals' (28): '3' differs from line 2"), std::string::npos)
      << bad.status().message();
}

TEST(OwnFormat, JsonlErrorsNameLineAndField) {
  std::string text = DatasetToJsonl(Awkward());
  // Break line 3.
  size_t pos = 0;
  for (int i = 0; i < 2; ++i) pos = text.find('\n', pos) + 1;
  const size_t end = text.find('\n', pos);
  std::string line3 = text.substr(pos, end - pos);
  auto with = [&](const std::string& from, const std::string& to) {
    std::string l = line3;
    const size_t at = l.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    l.replace(at, from.size(), to);
    return text.substr(0, pos) + l + text.substr(end);
  };
  struct Case {
    std::string text, expect;
  };
  const std::string drinks = "\"carry_drinks\":";
  const size_t d = line3.find(drinks) + drinks.size();
  const std::string drinks_value = line3.substr(d, line3.find_first_of(",}", d) - d);
  const std::vector<Case> cases = {
      {with(drinks + drinks_value, drinks + "7"), "f.jsonl:3: field 'scores.carry_drinks': '7' is not a score in 1..5"},
      {with(drinks + drinks_value, drinks + "\"x\""), "f.jsonl:3: field 'scores.carry_drinks': \"x\" is not a number"},
      {with("\"music_playing\":", "\"music_playingg\":"), "f.jsonl:3: field 'features.music_playingg' is not a feature key"},
      {with("\"scene_id\"", "\"scene\""), "f.jsonl:3: field 'scene' is not part of the format"},
      {with("{", "{{"), "f.jsonl:3: column 2: not valid JSON"},
      // Out of a double's range: an error, not an uncaught exception (found
      // by fuzz_own_jsonl; tests/fuzz/corpus/own_jsonl/number_overflow.jsonl).
      {with("\"music_playing\":", "\"music_playing\":1e999,\"x\":"), "f.jsonl:3: not valid JSON"},
  };
  for (const auto& c : cases) {
    auto ds = DatasetFromJsonl(c.text, "f.jsonl");
    ASSERT_FALSE(ds.ok()) << c.expect;
    EXPECT_NE(ds.status().message().find(c.expect), std::string::npos) << ds.status().message();
  }
}

TEST(OwnFormat, WriteRejectsSceneWithoutAnnotations) {
  Dataset ds = Awkward();
  ds.scenes.push_back(ds.scenes[0]);
  ds.scenes.back().id = "lonely";
  TempDir dir;
  Status st = WriteDataset(ds, dir.File("x.csv"));
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("lonely"), std::string::npos);
  EXPECT_FALSE(WriteDataset(Awkward(), dir.File("x.txt")).ok());
}

}  // namespace
}  // namespace grace::data
