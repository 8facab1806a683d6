#include "common/data/mannersdb.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tests/common/data/test_util.h"

namespace grace::data {
namespace {

using testing::MannersDbFile;
using testing::TempDir;

TEST(MannersDbReal, NotNormalizedCounts) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto ds = ReadMannersDbCsv(MannersDbFile("not_normallized.csv"));
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->scenes.size(), 750u);
  EXPECT_EQ(ds->annotations.size(), 11050u);
  EXPECT_EQ(ds->slot_count(), 8);
  EXPECT_EQ(ds->scenes[0].features.size(), 29u);
  EXPECT_FALSE(ds->normalized);
  EXPECT_FALSE(ds->synthetic);
  EXPECT_EQ(ds->scenes[0].id, "250");  // first row's Stamp
  for (const auto& a : ds->annotations) ASSERT_EQ(a.scores.size(), 8u);
  // The first data row, checked cell by cell against the file.
  EXPECT_DOUBLE_EQ(ds->scenes[0].features[8], 2.2330419999999997);  // Robot work radius
  EXPECT_EQ(ds->annotations[0].scores, (std::vector<double>{2, 2, 3, 3, 3, 3, 2, 4}));
}

TEST(MannersDbReal, DataTestIsNormalized) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto ds = ReadMannersDbCsv(MannersDbFile("data_test.csv"));
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->scenes.size(), 100u);
  EXPECT_EQ(ds->annotations.size(), 1466u);
  EXPECT_TRUE(ds->normalized);
  EXPECT_EQ(ds->scenes[0].id, "815");
}

TEST(MannersDbReal, TestScenesAreInTheFullFile) {
  GRACE_SKIP_WITHOUT_MANNERSDB();
  auto all = ReadMannersDbCsv(MannersDbFile("not_normallized.csv"));
  auto test = ReadMannersDbCsv(MannersDbFile("data_test.csv"));
  ASSERT_TRUE(all.ok() && test.ok());
  std::set<std::string> ids;
  for (const auto& s : all->scenes) ids.insert(s.id);
  for (const auto& s : test->scenes) EXPECT_TRUE(ids.count(s.id)) << s.id;
}

// A small raw file built from a header and rows, for malformed-input tests.
std::string Header() {
  return "Stamp,Using circle,Using arrow,Number of people,Number of people in group,Group radius,Distance to "
         "group,Robot within group?,Robot facing group?,Robot work radius,Distance to closest human,Distance to "
         "2nd closest human,Distance to 3rd closest human,Direction to closest human,Direction to 2nd closest "
         "human,Direction to 3rd closest human,Direction from closest human to robot,Robot facing closest "
         "human?,Robot facing 2nd closest human?,Robot facing 3rd closest human?,Closest human facing "
         "robot?,2nd closest human facing robot?,3d closest human facing robot?,Number of children,Distance to "
         "closest child,Number of animals,Distance to closest animal,Number of people sitting/laying in "
         "sofa?,Music playing?,Number of agents in scene,Vacuum cleaning,Mopping the floor,Carry warm food,Carry "
         "cold food,Carry drinks,\"Carry small objects (plates, toys)\",\"Carry big objects (tables, "
         "chairs)\",Cleaning (Picking up stuff) / Starting conversation\n";
}
std::vector<std::string> GoodCells() {
  std::vector<std::string> c = {"250", "1.0", "0.0", "1.0", "0.0", "50.0", "50.0", "0.0", "0.0", "2.23", "3.44",
                                "50.0", "50.0", "318.7", "1000.0", "1000.0", "164.7", "0.0", "0.0", "0.0", "0.0",
                                "0.0", "0.0", "0.0", "50.0", "0.0", "50.0", "0.0", "0.0", "2.0", "2.0", "2.0",
                                "3.0", "3.0", "3.0", "3.0", "2.0", "4.0"};
  return c;
}
std::string Row(const std::vector<std::string>& cells) {
  std::string s;
  for (size_t i = 0; i < cells.size(); ++i) s += (i ? "," : "") + cells[i];
  return s + "\n";
}
// Header + 3 good rows + `bad` as the 5th line.
std::string FileWithBadRow(const std::string& bad) { return Header() + Row(GoodCells()) + Row(GoodCells()) + Row(GoodCells()) + bad; }

std::string ReadError(const std::string& content) {
  TempDir dir;
  const std::string path = dir.Write("m.csv", content);
  auto ds = ReadMannersDbCsv(path);
  EXPECT_FALSE(ds.ok());
  return ds.ok() ? "" : ds.status().message();
}

TEST(MannersDbMalformed, GoodSmallFileReads) {
  TempDir dir;
  auto ds = ReadMannersDbCsv(dir.Write("m.csv", FileWithBadRow(Row(GoodCells()))));
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->scenes.size(), 1u);
  EXPECT_EQ(ds->annotations.size(), 4u);
}

TEST(MannersDbMalformed, MissingColumn) {
  std::string h = Header();
  const std::string col = "Carry drinks,";
  h.erase(h.find(col), col.size());
  auto cells = GoodCells();
  cells.erase(cells.begin() + 34);
  const std::string msg = ReadError(h + Row(cells));
  EXPECT_NE(msg.find("m.csv:1:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing column 'Carry drinks'"), std::string::npos) << msg;
}

TEST(MannersDbMalformed, NonNumericCell) {
  auto cells = GoodCells();
  cells[10] = "three";  // Distance to closest human
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5: column 'Distance to closest human' (11): 'three' is not a number"), std::string::npos)
      << msg;
}

TEST(MannersDbMalformed, ScoreSeven) {
  auto cells = GoodCells();
  cells[34] = "7";
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5: column 'Carry drinks' (35): '7' is not a score in 1..5"), std::string::npos) << msg;
}

TEST(MannersDbMalformed, NaN) {
  auto cells = GoodCells();
  cells[6] = "nan";
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5: column 'Distance to group' (7): 'nan' is not a finite number"), std::string::npos)
      << msg;
  cells = GoodCells();
  cells[31] = "NaN";
  const std::string msg2 = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg2.find("m.csv:5: column 'Mopping the floor' (32)"), std::string::npos) << msg2;
}

TEST(MannersDbMalformed, ShortRow) {
  auto cells = GoodCells();
  cells.pop_back();
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("row has 37 fields, expected 38"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 'Cleaning (Picking up stuff) / Starting conversation' (38) is missing"),
            std::string::npos)
      << msg;
}

TEST(MannersDbMalformed, EmptyScoreCell) {
  auto cells = GoodCells();
  cells[30] = "";
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5: column 'Vacuum cleaning' (31): '' is not a number"), std::string::npos) << msg;
}

TEST(MannersDbMalformed, OutOfRangeFeatureNamesColumn) {
  auto cells = GoodCells();
  cells[13] = "400";  // Direction to closest human, > 360
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("column 'Direction to closest human' (14)"), std::string::npos) << msg;
}

TEST(MannersDbMalformed, SameStampDifferentFeatures) {
  auto cells = GoodCells();
  cells[3] = "2.0";
  const std::string msg = ReadError(FileWithBadRow(Row(cells)));
  EXPECT_NE(msg.find("m.csv:5: column 'Number of people' (4): '2.0' differs from line 2"), std::string::npos) << msg;
}

TEST(MannersDbMalformed, ColumnsMatchedByName) {
  // Swap two score columns in header and rows: values follow the names.
  std::string h = Header();
  const std::string a = "Vacuum cleaning,Mopping the floor";
  h.replace(h.find(a), a.size(), "Mopping the floor,Vacuum cleaning");
  auto cells = GoodCells();
  cells[30] = "5.0";
  cells[31] = "1.0";
  TempDir dir;
  auto ds = ReadMannersDbCsv(dir.Write("m.csv", h + Row(cells)));
  ASSERT_TRUE(ds.ok()) << ds.status().ToString();
  EXPECT_EQ(ds->annotations[0].scores[0], 1.0);  // Vacuum cleaning
  EXPECT_EQ(ds->annotations[0].scores[1], 5.0);  // Mopping
}

}  // namespace
}  // namespace grace::data
