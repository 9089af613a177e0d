#include "server/http/request_head.h"

#include <gtest/gtest.h>

#include <string>

namespace rfs::server::http {
namespace {

ParsedHead Parse(const std::string& head, const HeadLimits& limits = {}) {
  return ParseRequestHead(head, limits);
}

int StatusOf(const std::string& head) {
  const ParsedHead p = Parse(head);
  return p.error ? p.error->status : 0;
}

TEST(FindHeadEndTest, FindsTheBlankLineAcrossCalls) {
  const std::string head = "GET / HTTP/1.1\r\nHost: a\r\n\r\nBODY";
  EXPECT_EQ(FindHeadEnd(head), head.size() - 4);
  EXPECT_EQ(FindHeadEnd(head.substr(0, 20)), 0u);
  // Resuming from where an earlier call got still finds an end that
  // straddles the two reads.
  EXPECT_EQ(FindHeadEnd(head, 25), head.size() - 4);
  EXPECT_EQ(FindHeadEnd("GET / HTTP/1.1\nHost: a\n\n"), 24u);
}

TEST(ParseRequestHeadTest, AcceptsAPlainGetAndForwardsItUnchanged) {
  const std::string head =
      "GET /api/v1/surveys?limit=5 HTTP/1.1\r\nHost: x\r\nAccept: */*\r\n\r\n";
  const ParsedHead p = Parse(head);
  ASSERT_FALSE(p.error) << p.error->message;
  EXPECT_EQ(p.head.method, "GET");
  EXPECT_EQ(p.head.target, "/api/v1/surveys?limit=5");
  EXPECT_EQ(p.head.framing, BodyFraming::kNone);
  EXPECT_FALSE(p.head.close);
  EXPECT_EQ(p.head.forwarded, head);
}

TEST(ParseRequestHeadTest, TakesRangeOutAndStopsCompressionOfParts) {
  const ParsedHead p = Parse(
      "GET /web/a.js HTTP/1.1\r\nHost: x\r\nRange: bytes=0-9\r\n"
      "If-Range: \"e1\"\r\nAccept-Encoding: gzip, br\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_EQ(p.head.range, "bytes=0-9");
  EXPECT_EQ(p.head.if_range, "\"e1\"");
  EXPECT_EQ(p.head.forwarded, "GET /web/a.js HTTP/1.1\r\nHost: x\r\n\r\n");
}

TEST(ParseRequestHeadTest, BodyFraming) {
  ParsedHead p =
      Parse("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 12\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_EQ(p.head.framing, BodyFraming::kLength);
  EXPECT_EQ(p.head.content_length, 12u);
  p = Parse(
      "POST /a HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: Chunked\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_EQ(p.head.framing, BodyFraming::kChunked);
  p = Parse("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 0\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_EQ(p.head.framing, BodyFraming::kNone);
  // DELETE and GET may go without a length: they have no body.
  EXPECT_EQ(StatusOf("DELETE /a HTTP/1.1\r\nHost: x\r\n\r\n"), 0);
}

TEST(ParseRequestHeadTest, RefusesBodiesOfUnknownLengthAtOnce) {
  EXPECT_EQ(StatusOf("POST /a HTTP/1.1\r\nHost: x\r\n\r\n"), 411);
  EXPECT_EQ(StatusOf("PATCH /a HTTP/1.1\r\nHost: x\r\n\r\n"), 411);
  EXPECT_EQ(StatusOf("PUT /a HTTP/1.1\r\nHost: x\r\n\r\n"), 411);
  EXPECT_EQ(
      StatusOf("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: -1\r\n\r\n"),
      400);
  EXPECT_EQ(StatusOf("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: "
                     "12345678901234567890\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\n"
                     "Content-Length: 2\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf("POST /a HTTP/1.1\r\nHost: x\r\nContent-Length: 1\r\n"
                     "Transfer-Encoding: chunked\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf("POST /a HTTP/1.1\r\nHost: x\r\n"
                     "Transfer-Encoding: gzip\r\n\r\n"),
            501);
}

TEST(ParseRequestHeadTest, RefusesBytesThatAreNotUtf8AndEscapesThem) {
  ParsedHead p = Parse("GET /%80 HTTP/1.1\r\nHost: x\r\n\r\n");
  ASSERT_TRUE(p.error);
  EXPECT_EQ(p.error->status, 400);
  EXPECT_NE(p.error->message.find("\\x80"), std::string::npos)
      << p.error->message;
  p = Parse("GET /nope/\xff HTTP/1.1\r\nHost: x\r\n\r\n");
  ASSERT_TRUE(p.error);
  EXPECT_EQ(p.error->status, 400);
  EXPECT_NE(p.error->message.find("\\xff"), std::string::npos);
  EXPECT_EQ(StatusOf("GET /a?q=%ff%fe HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET /a HTTP/1.1\r\nHost: x\r\nX-Name: \xc3\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf("GET /a HTTP/1.1\r\nHost: x\r\nX-Name: a\x01\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf("GET /%u00e9 HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
  // Well-formed UTF-8, percent-encoded or in a header, is fine.
  EXPECT_EQ(StatusOf("GET /caf%C3%A9 HTTP/1.1\r\nHost: x\r\n"
                     "X-Name: caf\xc3\xa9\r\n\r\n"),
            0);
}

TEST(ParseRequestHeadTest, RequestLineRules) {
  EXPECT_EQ(StatusOf("GET / HTTP/2.0\r\nHost: x\r\n\r\n"), 505);
  EXPECT_EQ(StatusOf("GET / FTP/1.0\r\nHost: x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("BREW / HTTP/1.1\r\nHost: x\r\n\r\n"), 501);
  EXPECT_EQ(StatusOf("G(T / HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET  / HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET http://x/ HTTP/1.1\r\nHost: x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\n\r\n"), 400);  // No Host.
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.0\r\n\r\n"), 0);
  HeadLimits small;
  small.max_target_bytes = 16;
  const ParsedHead p = Parse(
      "GET /" + std::string(20, 'a') + " HTTP/1.1\r\nHost: x\r\n\r\n", small);
  ASSERT_TRUE(p.error);
  EXPECT_EQ(p.error->status, 414);
}

TEST(ParseRequestHeadTest, HeaderLineRules) {
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nHost: x\r\n folded\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nHost : x\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nNoColon\r\n\r\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\nHost: x\n\n"), 400);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nHost: x\r\nExpect: tea\r\n\r\n"), 417);
  const ParsedHead p = Parse(
      "POST / HTTP/1.1\r\nHost: x\r\nContent-Length: 5\r\n"
      "Expect: 100-Continue\r\nConnection: keep-alive, close\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_TRUE(p.head.expect_continue);
  EXPECT_TRUE(p.head.close);
  std::string many = "GET / HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 100; ++i) many += "X-" + std::to_string(i) + ": v\r\n";
  EXPECT_EQ(StatusOf(many + "\r\n"), 431);
  EXPECT_EQ(StatusOf("GET / HTTP/1.1\r\nHost: x\r\nX-Long: " +
                     std::string(9000, 'a') + "\r\n\r\n"),
            431);
}

TEST(ParseRequestHeadTest, Http10ClosesUnlessKeptAlive) {
  ParsedHead p = Parse("GET / HTTP/1.0\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_TRUE(p.head.close);
  p = Parse("GET / HTTP/1.0\r\nConnection: Keep-Alive\r\n\r\n");
  ASSERT_FALSE(p.error);
  EXPECT_FALSE(p.head.close);
}

}  // namespace
}  // namespace rfs::server::http
