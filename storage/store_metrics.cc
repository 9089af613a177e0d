#include "storage/store_metrics.h"

#include <cstdio>

namespace rfs::storage {
namespace {

std::string Number(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.17g", v);
  return text;
}

}  // namespace

StoreMetrics& StoreMetrics::Global() {
  static StoreMetrics* metrics = new StoreMetrics;  // Never destroyed.
  return *metrics;
}

void StoreMetrics::Histogram::Observe(double seconds) {
  size_t b = 0;
  while (b < kBucketsS.size() && seconds > kBucketsS[b]) ++b;
  if (b < kBucketsS.size()) ++counts[b];
  ++count;
  sum_s += seconds;
}

void StoreMetrics::Histogram::Render(std::string& out,
                                     const std::string& name,
                                     const std::string& labels) const {
  const std::string sep = labels.empty() ? "" : ",";
  uint64_t cumulative = 0;
  for (size_t b = 0; b < kBucketsS.size(); ++b) {
    cumulative += counts[b];
    out += name + "_bucket{" + labels + sep + "le=\"" + Number(kBucketsS[b]) +
           "\"} " + std::to_string(cumulative) + "\n";
  }
  out += name + "_bucket{" + labels + sep + "le=\"+Inf\"} " +
         std::to_string(count) + "\n";
  const std::string braces = labels.empty() ? "" : "{" + labels + "}";
  out += name + "_sum" + braces + " " + Number(sum_s) + "\n";
  out += name + "_count" + braces + " " + std::to_string(count) + "\n";
}

void StoreMetrics::ObserveQuery(double seconds) {
  std::lock_guard lock(mu_);
  queries_.Observe(seconds);
}

void StoreMetrics::ObserveObjectRequest(std::string_view method,
                                        double seconds) {
  std::lock_guard lock(mu_);
  auto it = object_requests_.find(method);
  if (it == object_requests_.end())
    it = object_requests_.emplace(std::string(method), Histogram{}).first;
  it->second.Observe(seconds);
}

void StoreMetrics::CountObjectError(std::string_view method) {
  std::lock_guard lock(mu_);
  auto it = object_errors_.find(method);
  if (it == object_errors_.end())
    it = object_errors_.emplace(std::string(method), 0).first;
  ++it->second;
}

void StoreMetrics::Render(std::string& out) const {
  std::lock_guard lock(mu_);
  out +=
      "# HELP rfs_db_query_seconds PostgreSQL statements, sent to whole "
      "result.\n# TYPE rfs_db_query_seconds histogram\n";
  queries_.Render(out, "rfs_db_query_seconds", "");
  out +=
      "# HELP rfs_object_request_seconds Object store HTTP attempts by "
      "method.\n# TYPE rfs_object_request_seconds histogram\n";
  for (const auto& [method, h] : object_requests_)
    h.Render(out, "rfs_object_request_seconds", "method=\"" + method + "\"");
  out +=
      "# HELP rfs_object_request_errors_total Object store requests that "
      "failed after their retries.\n# TYPE rfs_object_request_errors_total "
      "counter\n";
  for (const auto& [method, n] : object_errors_) {
    out += "rfs_object_request_errors_total{method=\"" + method + "\"} " +
           std::to_string(n) + "\n";
  }
}

}  // namespace rfs::storage
