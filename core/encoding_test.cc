#include "core/encoding.h"

#include <gtest/gtest.h>

#include <random>

#include "core/time.h"

namespace rfs {
namespace {

TEST(EncodingTest, Base64RoundTripsEveryLengthAndRefusesMalformedText) {
  std::mt19937 rng(3);
  for (size_t n = 0; n < 70; ++n) {
    std::string bytes(n, '\0');
    for (char& c : bytes) c = static_cast<char>(rng());
    const std::string text = Base64Encode(bytes);
    EXPECT_EQ(text.size() % 4, 0u);
    ASSERT_EQ(Base64Decode(text), bytes) << n;
  }
  EXPECT_EQ(Base64Encode("survey.tar"), "c3VydmV5LnRhcg==");
  EXPECT_EQ(*Base64Decode("c3VydmV5LnRhcg=="), "survey.tar");
  EXPECT_FALSE(Base64Decode("c3VydmV5LnRhcg"));    // No padding.
  EXPECT_FALSE(Base64Decode("c3Vy dmV5"));         // Blank.
  EXPECT_FALSE(Base64Decode("c3=ydmV5LnRhcg=="));  // Padding inside.
  EXPECT_FALSE(Base64Decode("c3VydmV5LnRhcg==AAAA"));
  EXPECT_EQ(Base64UrlEncode(std::string("\xfb\xff", 2)), "-_8");
}

TEST(EncodingTest, DatesAndRandomIds) {
  const Time t = Time::FromNs(784'111'777'123'456'789);  // 1994-11-06.
  EXPECT_EQ(HttpDate(t), "Sun, 06 Nov 1994 08:49:37 GMT");
  EXPECT_EQ(Rfc3339(t), "1994-11-06T08:49:37.123456Z");
  auto a = RandomHex(16);
  auto b = RandomHex(16);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a->size(), 32u);
  EXPECT_NE(*a, *b);
  EXPECT_EQ(HexEncode(std::string("\x01\xab", 2)), "01ab");
}

}  // namespace
}  // namespace rfs
