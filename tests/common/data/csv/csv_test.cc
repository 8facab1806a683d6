#include "common/data/csv/csv.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace grace::data {
namespace {

TEST(Csv, QuotedMultilineFieldsAndLines) {
  auto recs = ParseCsv("a,b\n\"x\ny\",\"he said \"\"hi\"\"\"\r\n3,4", "t");
  ASSERT_TRUE(recs.ok()) << recs.status().ToString();
  ASSERT_EQ(recs->size(), 3u);
  EXPECT_EQ((*recs)[1].fields[0], "x\ny");
  EXPECT_EQ((*recs)[1].fields[1], "he said \"hi\"");
  EXPECT_EQ((*recs)[1].line, 2);
  EXPECT_EQ((*recs)[2].line, 4);
  EXPECT_EQ((*recs)[2].fields[1], "4");
}

TEST(Csv, Errors) {
  auto r1 = ParseCsv("a,b\n\"open,2\n", "t");
  ASSERT_FALSE(r1.ok());
  EXPECT_NE(r1.status().message().find("t:2: column 1: quoted field is never closed"), std::string::npos);
  auto r2 = ParseCsv("a,b\n1,x\"y\n", "t");
  ASSERT_FALSE(r2.ok());
  EXPECT_NE(r2.status().message().find("t:2: column 2: quote inside an unquoted field"), std::string::npos);
  auto r3 = ParseCsv("a,b\n\"1\"x,2\n", "t");
  ASSERT_FALSE(r3.ok());
  auto t = CsvTableFromText("a,b\n1,2\n\n3,4\n", "t");
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("t:3: blank line"), std::string::npos) << t.status().message();
}

TEST(Csv, QuoteRoundTrip) {
  std::vector<std::string> fields = {"plain", "with,comma", "with \"quote\"", "multi\nline", ""};
  auto recs = ParseCsv(CsvLine(fields), "t");
  ASSERT_TRUE(recs.ok());
  EXPECT_EQ((*recs)[0].fields, fields);
}

TEST(Csv, DoubleFormattingRoundTrips) {
  for (double v : {0.1, 2.2330419999999997, 1.0 / 3.0, 1e-300, 123456789.125, -0.0, 50.0}) {
    auto back = ParseDouble(FormatDouble(v));
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(*back, v);
  }
  EXPECT_FALSE(ParseDouble(" 1").has_value());
  EXPECT_FALSE(ParseDouble("1x").has_value());
  EXPECT_FALSE(ParseDouble("").has_value());
}

}  // namespace
}  // namespace grace::data
