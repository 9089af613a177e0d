#include "bench/bench_util.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>

namespace rfs::bench {

void Emit(const Row& row) {
  nlohmann::ordered_json j = {{"bench", row.bench},
                              {"metric", row.metric},
                              {"value", row.value},
                              {"unit", row.unit},
                              {"target", row.target},
                              {"ok", row.ok},
                              {"peer", row.peer}};
  std::printf("%s\n", j.dump().c_str());
  std::fflush(stdout);
}

std::filesystem::path DataDir() {
  if (const char* env = std::getenv("RFS_DATA_DIR")) return env;
  return RFS_CONFIGURED_DATA_DIR;
}

std::string Fixed(double v, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

std::map<std::string, double> ReadKeyValues(const std::filesystem::path& path) {
  std::map<std::string, double> r;
  std::ifstream in(path);
  std::string key;
  double value = 0;
  while (in >> key >> value) r[key] = value;
  return r;
}

std::optional<std::map<std::string, double>> RunChildForResults(
    const std::vector<std::string>& argv,
    const std::filesystem::path& result,
    const std::filesystem::path& log,
    ChildRun& child) {
  child = RunChild(argv, log);
  if (child.exit_code != 0) {
    std::fprintf(stderr,
                 "%s: child failed (%d), see %s\n",
                 argv.front().c_str(),
                 child.exit_code,
                 log.c_str());
    return std::nullopt;
  }
  auto r = ReadKeyValues(result);
  std::filesystem::remove(result);
  return r;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

ChildRun RunChild(const std::vector<std::string>& argv,
                  const std::filesystem::path& log) {
  ChildRun run;
  const auto start = std::chrono::steady_clock::now();
  const pid_t pid = fork();
  if (pid == 0) {
    const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      dup2(fd, STDOUT_FILENO);
      dup2(fd, STDERR_FILENO);
    }
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  int status = 0;
  rusage usage{};
  wait4(pid, &status, 0, &usage);
  run.seconds = SecondsSince(start);
  run.exit_code =
      WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  run.peak_rss_mb = static_cast<double>(usage.ru_maxrss) / 1024.0;
  return run;
}

std::filesystem::path RfsurveyBinary(const char* argv0) {
  // bench programs live in build/bench/; the CLI in build/.
  return std::filesystem::absolute(argv0).parent_path().parent_path() /
         "rfsurvey";
}

}  // namespace rfs::bench
