#include "core/text.h"

#include <gtest/gtest.h>

namespace rfs {
namespace {

TEST(Utf8Test, AcceptsWellFormedText) {
  EXPECT_TRUE(IsValidUtf8(""));
  EXPECT_TRUE(IsValidUtf8("plain ascii"));
  EXPECT_TRUE(IsValidUtf8("caf\xc3\xa9 \xe2\x82\xac \xf0\x9f\x93\xa1"));
  EXPECT_TRUE(IsValidUtf8("\xed\x9f\xbf"));      // U+D7FF, below surrogates.
  EXPECT_TRUE(IsValidUtf8("\xf4\x8f\xbf\xbf"));  // U+10FFFF.
}

TEST(Utf8Test, FindsTheFirstBadByte) {
  EXPECT_EQ(FindInvalidUtf8("\x80"), 0u);              // Lone continuation.
  EXPECT_EQ(FindInvalidUtf8("ab\xff"), 2u);            // Never in UTF-8.
  EXPECT_EQ(FindInvalidUtf8("ab\xc0\xaf"), 2u);        // Overlong '/'.
  EXPECT_EQ(FindInvalidUtf8("a\xe0\x80\xaf"), 1u);     // Overlong, 3 bytes.
  EXPECT_EQ(FindInvalidUtf8("\xed\xa0\x80"), 0u);      // Surrogate U+D800.
  EXPECT_EQ(FindInvalidUtf8("\xf4\x90\x80\x80"), 0u);  // Above U+10FFFF.
  EXPECT_EQ(FindInvalidUtf8("ok\xc3"), 2u);            // Truncated.
  EXPECT_EQ(FindInvalidUtf8("\xe2\x82"), 0u);
}

TEST(Utf8Test, EscapesWhatIsNotPrintableUtf8) {
  EXPECT_EQ(EscapeBytes("/nope/\xff"), "/nope/\\xff");
  EXPECT_EQ(EscapeBytes("a\r\nb"), "a\\x0d\\x0ab");
  EXPECT_EQ(EscapeBytes("caf\xc3\xa9"), "caf\xc3\xa9");
  EXPECT_EQ(EscapeBytes("\xc3"), "\\xc3");
  EXPECT_TRUE(IsValidUtf8(EscapeBytes("\x80\xfe\xc0\xaf")));
}

TEST(Utf8Test, TruncatesOnACharacterBoundary) {
  const std::string s = "ab\xe2\x82\xac";  // "ab€"
  EXPECT_EQ(TruncateUtf8(s, 10), s);
  EXPECT_EQ(TruncateUtf8(s, 5), s);
  EXPECT_EQ(TruncateUtf8(s, 4), "ab");
  EXPECT_EQ(TruncateUtf8(s, 3), "ab");
  EXPECT_EQ(TruncateUtf8(s, 2), "ab");
  EXPECT_EQ(TruncateUtf8(s, 1), "a");
}

TEST(JsonNestingDepthTest, CountsBracketsOutsideStrings) {
  EXPECT_EQ(JsonNestingDepth("3", 64), 0);
  EXPECT_EQ(JsonNestingDepth(R"({"a": [1, {"b": []}]})", 64), 4);
  EXPECT_EQ(JsonNestingDepth(R"({"a": "[[[[\"[[["})", 64), 1);
  EXPECT_EQ(JsonNestingDepth(R"([[], [], [[]]])", 64), 3);
}

TEST(JsonNestingDepthTest, StopsAsSoonAsTheLimitIsPassed) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(JsonNestingDepth(deep, 64), 65);
  EXPECT_EQ(JsonNestingDepth(deep, 1 << 20), 100000);
}

}  // namespace
}  // namespace rfs
