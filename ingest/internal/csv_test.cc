#include "ingest/internal/csv.h"

#include <gtest/gtest.h>

#include "core/text.h"

namespace rfs::ingest::internal {
namespace {

struct Row {
  int64_t line;
  std::vector<std::string> fields;
};

std::vector<Row> Split(const std::string& text,
                       size_t chunk,
                       size_t max_line = 1 << 20,
                       std::string* error = nullptr) {
  std::vector<Row> rows;
  CsvSplitter s(
      max_line, [&](int64_t line, const std::vector<std::string_view>& f) {
        rows.push_back({line, std::vector<std::string>(f.begin(), f.end())});
      });
  bool ok = true;
  for (size_t i = 0; i < text.size() && ok; i += chunk)
    ok = s.Feed(std::string_view(text).substr(i, chunk));
  if (ok) ok = s.Finish();
  if (error != nullptr) *error = ok ? "" : *s.error();
  return rows;
}

TEST(CsvSplitterTest, SameRowsForEveryChunkSize) {
  const std::string text =
      "t_ns,ssid\r\n1,\"a,b\"\n\n2,\"say "
      "\"\"hi\"\"\"\n3,\"multi\nline\"\n4,\n5,last";
  for (size_t chunk : {1, 2, 3, 7, 64, 4096}) {
    auto rows = Split(text, chunk);
    ASSERT_EQ(rows.size(), 6u) << "chunk " << chunk;
    EXPECT_EQ(rows[0].fields, (std::vector<std::string>{"t_ns", "ssid"}));
    EXPECT_EQ(rows[1].fields, (std::vector<std::string>{"1", "a,b"}));
    EXPECT_EQ(rows[2].line, 4);  // The blank line 3 is skipped but counted.
    EXPECT_EQ(rows[2].fields[1], "say \"hi\"");
    EXPECT_EQ(rows[3].fields[1], "multi\nline");
    EXPECT_EQ(rows[4].line, 7);
    EXPECT_EQ(rows[4].fields, (std::vector<std::string>{"4", ""}));
    EXPECT_EQ(rows[5].fields, (std::vector<std::string>{"5", "last"}));
  }
}

TEST(CsvSplitterTest, RefusesLongLinesAndOpenQuotes) {
  std::string error;
  Split("a,b\n" + std::string(100, 'x') + "\n", 16, 50, &error);
  EXPECT_EQ(error, "line 2 is longer than 50 bytes");
  Split("a,b\n1,\"open\n", 5, 1000, &error);
  EXPECT_EQ(error, "line 2 has an unterminated quote");
  Split("a,\"b\"c\n", 5, 1000, &error);
  EXPECT_EQ(error, "line 1 has characters after a closing quote");
}

TEST(CsvFieldsTest, NumbersAreStrict) {
  EXPECT_EQ(*ParseInt64Field("1305031102175304000"), 1305031102175304000);
  EXPECT_EQ(*ParseInt64Field("-3"), -3);
  for (const char* bad :
       {"", " 1", "1 ", "1.5", "0x10", "99999999999999999999"}) {
    EXPECT_FALSE(ParseInt64Field(bad).ok()) << bad;
  }
  EXPECT_DOUBLE_EQ(*ParseDoubleField("-71.5"), -71.5);
  EXPECT_DOUBLE_EQ(*ParseDoubleField("1e-3"), 1e-3);
  for (const char* bad :
       {"", "nan", "NaN", "inf", "-inf", "1e400", "0x1p3", "1,5", " 2"}) {
    EXPECT_FALSE(ParseDoubleField(bad).ok()) << bad;
  }
  for (double v : {0.1, 1.0 / 3.0, -1e-300, 123456789.125}) {
    EXPECT_EQ(*ParseDoubleField(FormatDouble(v)), v);
  }
  EXPECT_EQ(CsvEscape("plain"), "plain");
  EXPECT_EQ(CsvEscape("a,\"b\""), "\"a,\"\"b\"\"\"");
}

}  // namespace
}  // namespace rfs::ingest::internal
