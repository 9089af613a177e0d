#ifndef RFS_SERVER_HTTP_METRICS_H_
#define RFS_SERVER_HTTP_METRICS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

namespace rfs::server::http {

// The server's metrics, rendered in the Prometheus text exposition format
// (version 0.0.4) by GET /metrics:
//   rfs_http_requests_total{route,method,status}           counter
//   rfs_http_request_duration_seconds{route,method}        histogram
//   rfs_http_requests_in_flight                            gauge
//   rfs_upload_bytes_total                                 counter
//   rfs_uploads_total{event}                               counter
// plus what collectors add at scrape time (jobs by kind and state). `route`
// is the route template ("/api/v1/jobs/{id}"), never the raw path, so the
// number of series stays bounded. Thread-safe.
class Metrics {
 public:
  // Upper bounds of the latency histogram buckets, seconds.
  static constexpr std::array<double, 14> kBucketsS = {0.0005,
                                                       0.001,
                                                       0.0025,
                                                       0.005,
                                                       0.01,
                                                       0.025,
                                                       0.05,
                                                       0.1,
                                                       0.25,
                                                       0.5,
                                                       1,
                                                       2.5,
                                                       5,
                                                       10};

  void ObserveRequest(std::string_view route,
                      std::string_view method,
                      int status,
                      double seconds);
  void AddUploadBytes(uint64_t bytes) { upload_bytes_ += bytes; }
  // "created", "completed", "checksum_failed", "expired", "terminated".
  void CountUploadEvent(std::string_view event);
  void RequestStarted() { ++in_flight_; }
  void RequestFinished() { --in_flight_; }

  // A collector appends whole metric families (with # HELP and # TYPE) to
  // the output at every scrape. Add collectors before the server starts.
  void AddCollector(std::function<void(std::string&)> collector);

  std::string Render() const;

  // Escapes a label value (backslash, double quote, newline).
  static std::string EscapeLabel(std::string_view value);

 private:
  struct Histogram {
    std::array<uint64_t, kBucketsS.size()> counts{};  // Not cumulative.
    uint64_t count = 0;
    double sum_s = 0;
  };

  mutable std::mutex mu_;
  std::map<std::tuple<std::string, std::string, int>, uint64_t> requests_;
  std::map<std::pair<std::string, std::string>, Histogram> latency_;
  std::map<std::string, uint64_t> upload_events_;
  std::vector<std::function<void(std::string&)>> collectors_;
  std::atomic<uint64_t> upload_bytes_{0};
  std::atomic<int64_t> in_flight_{0};
};

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_METRICS_H_
