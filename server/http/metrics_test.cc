#include "server/http/metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace rfs::server::http {
namespace {

using ::testing::HasSubstr;

TEST(MetricsTest, RendersCountersAndCumulativeHistograms) {
  Metrics m;
  m.ObserveRequest("/api/v1/jobs/{id}", "GET", 200, 0.0004);
  m.ObserveRequest("/api/v1/jobs/{id}", "GET", 200, 0.003);
  m.ObserveRequest("/api/v1/jobs/{id}", "GET", 404, 20.0);
  m.AddUploadBytes(1234);
  m.CountUploadEvent("created");
  m.AddCollector([](std::string& out) { out += "rfs_extra 7\n"; });
  const std::string text = m.Render();
  EXPECT_THAT(text,
              HasSubstr("rfs_http_requests_total{route=\"/api/v1/jobs/"
                        "{id}\",method=\"GET\",status=\"200\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("status=\"404\"} 1\n"));
  const std::string labels = "route=\"/api/v1/jobs/{id}\",method=\"GET\"";
  // Buckets are cumulative; 20 s falls only into +Inf.
  EXPECT_THAT(text, HasSubstr("_bucket{" + labels + ",le=\"0.0005\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("_bucket{" + labels + ",le=\"0.005\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("_bucket{" + labels + ",le=\"10\"} 2\n"));
  EXPECT_THAT(text, HasSubstr("_bucket{" + labels + ",le=\"+Inf\"} 3\n"));
  EXPECT_THAT(text, HasSubstr("_count{" + labels + "} 3\n"));
  EXPECT_THAT(text, HasSubstr("rfs_upload_bytes_total 1234\n"));
  EXPECT_THAT(text, HasSubstr("rfs_uploads_total{event=\"created\"} 1\n"));
  EXPECT_THAT(text, HasSubstr("rfs_http_requests_in_flight 0\n"));
  EXPECT_THAT(text, HasSubstr("rfs_extra 7\n"));
  EXPECT_THAT(text, HasSubstr("# TYPE rfs_http_requests_total counter\n"));
  EXPECT_EQ(Metrics::EscapeLabel("a\"b\\c\nd"), "a\\\"b\\\\c\\nd");
}

}  // namespace
}  // namespace rfs::server::http
