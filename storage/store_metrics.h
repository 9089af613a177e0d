#ifndef RFS_STORAGE_STORE_METRICS_H_
#define RFS_STORAGE_STORE_METRICS_H_

#include <array>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <string_view>

namespace rfs::storage {

// Process-wide latency histograms of the shared stores' requests, for the
// server's /metrics (Prometheus text):
//   rfs_db_query_seconds      every PostgreSQL statement, a round trip from
//                             sending it to its whole result; SQLite's run in
//                             the process and are not timed
//   rfs_object_request_seconds{method}  every S3 HTTP attempt
//   rfs_object_request_errors_total{method}  requests that failed after
//                             their retries
// Thread-safe.
class StoreMetrics {
 public:
  static constexpr std::array<double, 12> kBucketsS = {0.0001,
                                                       0.00025,
                                                       0.0005,
                                                       0.001,
                                                       0.0025,
                                                       0.005,
                                                       0.01,
                                                       0.025,
                                                       0.05,
                                                       0.1,
                                                       0.5,
                                                       2.5};

  static StoreMetrics& Global();

  void ObserveQuery(double seconds);
  void ObserveObjectRequest(std::string_view method, double seconds);
  void CountObjectError(std::string_view method);

  // Appends the metric families (with # HELP and # TYPE).
  void Render(std::string& out) const;

 private:
  struct Histogram {
    std::array<uint64_t, kBucketsS.size()> counts{};  // Not cumulative.
    uint64_t count = 0;
    double sum_s = 0;
    void Observe(double seconds);
    void Render(std::string& out,
                const std::string& name,
                const std::string& labels) const;
  };

  mutable std::mutex mu_;
  Histogram queries_;
  std::map<std::string, Histogram, std::less<>> object_requests_;
  std::map<std::string, uint64_t, std::less<>> object_errors_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_STORE_METRICS_H_
