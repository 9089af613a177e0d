#ifndef RFS_BENCH_BENCH_UTIL_H_
#define RFS_BENCH_BENCH_UTIL_H_

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

// Helpers shared by the benchmark programs. Each program prints one JSON object
// per line on stdout
// ({"bench", "metric", "value", "unit", "target", "ok", "peer"}); scripts/bench
// gathers them into one table and bench/results.json. Progress goes to stderr.
namespace rfs::bench {

struct Row {
  std::string bench;
  std::string metric;
  double value = 0;
  std::string unit;
  std::string target;  // Human text, e.g. ">= 150".
  int ok = -1;         // 1 met, 0 missed, -1 no target.
  std::string
      peer;  // A peer's figure measured side by side, when there is one.
};

void Emit(const Row& row);

double Median(std::vector<double> v);

// Runs a program to completion (no shell), returning its wall time and peak
// RSS. Its stdout and stderr go to `log` (appended) so the table stays
// readable.
struct ChildRun {
  int exit_code = -1;
  double seconds = 0;
  double peak_rss_mb = 0;
};
ChildRun RunChild(const std::vector<std::string>& argv,
                  const std::filesystem::path& log);

// RunChild for a child that writes "key value" lines into `result`: its
// results (the file removed), or nullopt when it failed (said on stderr,
// naming `log`). `child` gets the run's figures.
std::optional<std::map<std::string, double>> RunChildForResults(
    const std::vector<std::string>& argv,
    const std::filesystem::path& result,
    const std::filesystem::path& log,
    ChildRun& child);

// The rfsurvey binary beside the bench programs (build/rfsurvey).
std::filesystem::path RfsurveyBinary(const char* argv0);

// CPU time of the calling thread, seconds (what a query costs, whatever
// else the shared machine runs).
inline double ThreadCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// CPU time of the whole process (every thread, user and system), seconds:
// with one client, what a request costs the client and the server.
inline double ProcessCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// The shared datasets: $RFS_DATA_DIR, else the build's RFS_DATA_DIR.
std::filesystem::path DataDir();

// `v` with `decimals` digits after the point.
std::string Fixed(double v, int decimals);

// A file of "key value" lines (a child run's results).
std::map<std::string, double> ReadKeyValues(const std::filesystem::path& path);

inline double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace rfs::bench

#endif  // RFS_BENCH_BENCH_UTIL_H_
