#include <gtest/gtest.h>

#include <chrono>

#include "core/testing/test_env.h"
#include "ingest/bundle_reader.h"
#include "ingest/testing/malformed_corpus.h"

namespace rfs::ingest {
namespace {

TEST(MalformedBundleCorpusTest, EachCaseGivesItsSpecificError) {
  rfs::testing::TempDir dir;
  const auto cases = testing::BuildMalformedCorpus(dir.path());
  ASSERT_GE(cases.size(), 30u);
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    BundleReaderOptions options;
    options.limits = c.limits;
    MemorySink sink;
    ValidationReport report;
    const auto start = std::chrono::steady_clock::now();
    auto stats = ReadBundle(c.path, options, sink, report);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
            .count();
    EXPECT_LT(seconds, 2.0)
        << "took too long: a bomb must be refused, not inflated";
    EXPECT_FALSE(report.ok()) << "accepted";
    EXPECT_EQ(stats.ok(), !c.fatal) << stats.status();
    const Status status = report.ToStatus();
    EXPECT_EQ(c.fatal ? stats.status().code() : status.code(), c.code)
        << report.ToString();
    EXPECT_NE(report.ToString().find(c.expected), std::string::npos)
        << "expected '" << c.expected << "' in:\n"
        << report.ToString();
  }
}

TEST(MalformedBundleCorpusTest, AllProblemsAreReported) {
  rfs::testing::TempDir dir;
  for (const auto& c : testing::BuildMalformedCorpus(dir.path())) {
    if (c.name != "several_errors") continue;
    MemorySink sink;
    ValidationReport report;
    ASSERT_TRUE(ReadBundle(c.path, {}, sink, report).ok());
    const std::string text = report.ToString();
    EXPECT_EQ(report.error_count(), 3) << text;
    EXPECT_NE(
        text.find("odometry.csv:3:distance_m: 'x' is not a finite number"),
        std::string::npos)
        << text;
    EXPECT_NE(
        text.find(
            "odometry.csv:5:t_ns: time 2 is not after the previous row's 3"),
        std::string::npos)
        << text;
    EXPECT_NE(
        text.find(
            "wifi.csv:2:freq_mhz: 9999 MHz is not a WiFi channel frequency"),
        std::string::npos)
        << text;
    EXPECT_NE(text.find("3 errors, 0 warnings"), std::string::npos) << text;
    // Nothing reaches the sink past the first error.
    EXPECT_TRUE(sink.Of<streams::Wifi>().empty());
    return;
  }
  FAIL() << "case several_errors not in the corpus";
}

}  // namespace
}  // namespace rfs::ingest
