#include "server/http/ranges.h"

#include <gtest/gtest.h>

#include <string>

namespace rfs::server::http {
namespace {

using Outcome = RangePlan::Outcome;

TEST(PlanRangesTest, OneRangeInEachForm) {
  RangePlan p = PlanRanges("bytes=0-9", 100);
  ASSERT_EQ(p.outcome, Outcome::kPartial);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{0, 9}}));
  p = PlanRanges("bytes=90-", 100);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{90, 99}}));
  p = PlanRanges("bytes=-5", 100);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{95, 99}}));
  p = PlanRanges("bytes=-500", 100);  // A suffix longer than the file.
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{0, 99}}));
  p = PlanRanges("bytes=50-1000", 100);  // Clipped at the end.
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{50, 99}}));
}

TEST(PlanRangesTest, OverlappingAndAdjacentRangesAreCoalesced) {
  // The hostile form: many copies of the whole file.
  std::string header = "bytes=0-";
  for (int i = 0; i < 99; ++i) header += ",0-";
  RangePlan p = PlanRanges(header, 450'000);
  ASSERT_EQ(p.outcome, Outcome::kPartial);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{0, 449'999}}));
  p = PlanRanges("bytes=10-19, 20-29,5-12", 100);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{5, 29}}));
  p = PlanRanges("bytes=0-9,50-59", 100);
  EXPECT_EQ(p.parts, (std::vector<ByteRange>{{0, 9}, {50, 59}}));
}

TEST(PlanRangesTest, UnsatisfiableAndIgnoredHeaders) {
  EXPECT_EQ(PlanRanges("bytes=100-", 100).outcome, Outcome::kUnsatisfiable);
  EXPECT_EQ(PlanRanges("bytes=200-300,-0", 100).outcome,
            Outcome::kUnsatisfiable);
  // Malformed or another unit: answered whole, as RFC 9110 allows.
  for (const char* h : {"bytes=5-2",
                        "bytes=a-b",
                        "items=0-1",
                        "bytes=",
                        "bytes=1",
                        "bytes=--1",
                        "0-1"}) {
    EXPECT_EQ(PlanRanges(h, 100).outcome, Outcome::kFull) << h;
  }
  // Too many disjoint parts: the whole file is smaller than their headers.
  std::string many = "bytes=0-0";
  for (int i = 1; i <= 2700; ++i)
    many += "," + std::to_string(i * 2) + "-" + std::to_string(i * 2);
  EXPECT_EQ(PlanRanges(many, 10'000).outcome, Outcome::kFull);
  EXPECT_EQ(PlanRanges("bytes=0-0,2-2,4-4,6-6,8-8,10-10,12-12,14-14,16-16", 100)
                .outcome,
            Outcome::kFull);
}

httplib::Response Resource(const std::string& body) {
  httplib::Response res;
  res.status = 200;
  res.set_content(body, "text/plain");
  res.set_header("ETag", "\"v1\"");
  return res;
}

TEST(ApplyRangesTest, OneRangeIs206WithContentRange) {
  httplib::Response res = Resource("0123456789");
  EXPECT_FALSE(ApplyRanges(std::string("bytes=2-4"), std::nullopt, res));
  EXPECT_EQ(res.status, 206);
  EXPECT_EQ(res.body, "234");
  EXPECT_EQ(res.get_header_value("Content-Range"), "bytes 2-4/10");
}

TEST(ApplyRangesTest, SeveralPartsAreMultipartAndNeverLargerThanTheFile) {
  const std::string body(10'000, 'x');
  httplib::Response res = Resource(body);
  EXPECT_FALSE(
      ApplyRanges(std::string("bytes=0-99,5000-5099"), std::nullopt, res));
  EXPECT_EQ(res.status, 206);
  EXPECT_EQ(res.get_header_value_count("Content-Type"), 1u);
  EXPECT_TRUE(res.get_header_value("Content-Type")
                  .starts_with("multipart/byteranges; boundary="));
  // Two parts of 100 bytes, each behind a part header of about 100 bytes.
  EXPECT_LT(res.body.size(), 450u);
  EXPECT_NE(res.body.find("Content-Range: bytes 5000-5099/10000"),
            std::string::npos);
  // Parts that together cover almost everything: the whole file instead.
  httplib::Response whole = Resource("0123456789");
  EXPECT_FALSE(ApplyRanges(std::string("bytes=0-3,5-9"), std::nullopt, whole));
  EXPECT_EQ(whole.status, 200);
  EXPECT_EQ(whole.body, "0123456789");
}

TEST(ApplyRangesTest, UnsatisfiableIs416WithTheSize) {
  httplib::Response res = Resource("0123456789");
  EXPECT_TRUE(ApplyRanges(std::string("bytes=10-"), std::nullopt, res));
  EXPECT_EQ(res.status, 416);
  EXPECT_EQ(res.get_header_value("Content-Range"), "bytes */10");
}

TEST(ApplyRangesTest, IfRangeNeedsTheSameStrongValidator) {
  httplib::Response res = Resource("0123456789");
  EXPECT_FALSE(ApplyRanges(std::string("bytes=0-1"), "\"v0\"", res));
  EXPECT_EQ(res.status, 200);
  EXPECT_FALSE(ApplyRanges(std::string("bytes=0-1"), "\"v1\"", res));
  EXPECT_EQ(res.status, 206);
}

}  // namespace
}  // namespace rfs::server::http
