#ifndef RFS_BENCH_WRK_H_
#define RFS_BENCH_WRK_H_

#include <string>

namespace rfs::bench {

// What wrk measured: requests/s and latency percentiles; -1 when its output
// could not be read (then `text` says why).
struct WrkResult {
  double requests_per_s = -1;
  double p50_ms = -1;
  double p99_ms = -1;
  std::string text;  // wrk's own report.
};

// Runs wrk (2 threads, --latency) against `url` with a bearer token.
// `lua_script`, when given, is passed with -s (a POST body, say).
WrkResult RunWrk(const std::string& url,
                 const std::string& token,
                 int seconds,
                 int connections,
                 const std::string& lua_script = "");

}  // namespace rfs::bench

#endif  // RFS_BENCH_WRK_H_
