#include "server/http/json_text.h"

#include <gtest/gtest.h>

#include <limits>
#include <nlohmann/json.hpp>

namespace rfs::server::http {
namespace {

TEST(JsonTextTest, StringsAndNumbersParseBackToTheSameValues) {
  for (std::string_view s : {std::string_view("plain"),
                             std::string_view("quote \" back \\ slash"),
                             std::string_view("tab\tnl\ncr\r\x01\x1f"),
                             std::string_view("caf\xc3\xa9")}) {
    std::string out;
    AppendJsonString(out, s);
    EXPECT_EQ(nlohmann::json::parse(out).get<std::string>(), s);
  }
  for (double v : {0.0, -1.5, 0.1, 1e300, 123456789.125}) {
    std::string out;
    AppendJsonNumber(out, v);
    EXPECT_EQ(nlohmann::json::parse(out).get<double>(), v);
  }
  std::string nan;
  AppendJsonNumber(nan, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(nan, "null");
}

}  // namespace
}  // namespace rfs::server::http
