#include "server/http/metrics.h"

#include <fmt/format.h>

namespace rfs::server::http {

std::string Metrics::EscapeLabel(std::string_view value) {
  std::string out;
  out.reserve(value.size());
  for (char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '"') {
      out += "\\\"";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

void Metrics::ObserveRequest(std::string_view route,
                             std::string_view method,
                             int status,
                             double seconds) {
  std::lock_guard lock(mu_);
  ++requests_[{std::string(route), std::string(method), status}];
  Histogram& h = latency_[{std::string(route), std::string(method)}];
  size_t i = 0;
  while (i < kBucketsS.size() && seconds > kBucketsS[i]) ++i;
  if (i < kBucketsS.size()) ++h.counts[i];
  ++h.count;
  h.sum_s += seconds;
}

void Metrics::CountUploadEvent(std::string_view event) {
  std::lock_guard lock(mu_);
  ++upload_events_[std::string(event)];
}

void Metrics::AddCollector(std::function<void(std::string&)> collector) {
  std::lock_guard lock(mu_);
  collectors_.push_back(std::move(collector));
}

std::string Metrics::Render() const {
  std::string out;
  std::vector<std::function<void(std::string&)>> collectors;
  {
    std::lock_guard lock(mu_);
    out +=
        "# HELP rfs_http_requests_total HTTP requests by route template, "
        "method and status.\n"
        "# TYPE rfs_http_requests_total counter\n";
    for (const auto& [key, n] : requests_) {
      const auto& [route, method, status] = key;
      out += fmt::format(
          "rfs_http_requests_total{{route=\"{}\",method=\"{}\",status=\"{}\"}}"
          " {}\n",
          EscapeLabel(route),
          EscapeLabel(method),
          status,
          n);
    }
    out +=
        "# HELP rfs_http_request_duration_seconds Time from reading the "
        "request line to writing the response.\n"
        "# TYPE rfs_http_request_duration_seconds histogram\n";
    for (const auto& [key, h] : latency_) {
      const std::string labels = fmt::format("route=\"{}\",method=\"{}\"",
                                             EscapeLabel(key.first),
                                             EscapeLabel(key.second));
      uint64_t cumulative = 0;
      for (size_t i = 0; i < kBucketsS.size(); ++i) {
        cumulative += h.counts[i];
        out += fmt::format(
            "rfs_http_request_duration_seconds_bucket{{{},le=\"{}\"}} {}\n",
            labels,
            kBucketsS[i],
            cumulative);
      }
      out += fmt::format(
          "rfs_http_request_duration_seconds_bucket{{{},le=\"+Inf\"}} {}\n",
          labels,
          h.count);
      out += fmt::format(
          "rfs_http_request_duration_seconds_sum{{{}}} {}\n", labels, h.sum_s);
      out += fmt::format("rfs_http_request_duration_seconds_count{{{}}} {}\n",
                         labels,
                         h.count);
    }
    out +=
        "# HELP rfs_uploads_total Resumable upload events.\n"
        "# TYPE rfs_uploads_total counter\n";
    for (const auto& [event, n] : upload_events_) {
      out += fmt::format(
          "rfs_uploads_total{{event=\"{}\"}} {}\n", EscapeLabel(event), n);
    }
    collectors = collectors_;
  }
  out += fmt::format(
      "# HELP rfs_upload_bytes_total Upload bytes accepted (verified and "
      "synced).\n"
      "# TYPE rfs_upload_bytes_total counter\n"
      "rfs_upload_bytes_total {}\n"
      "# HELP rfs_http_requests_in_flight Requests being handled.\n"
      "# TYPE rfs_http_requests_in_flight gauge\n"
      "rfs_http_requests_in_flight {}\n",
      upload_bytes_.load(),
      in_flight_.load());
  for (const auto& c : collectors) c(out);
  return out;
}

}  // namespace rfs::server::http
