#include "bench/wrk.h"

#include <cstdio>
#include <regex>

namespace rfs::bench {
namespace {

double ToMs(double value, const std::string& unit) {
  if (unit == "us") return value / 1000;
  if (unit == "s") return value * 1000;
  if (unit == "m") return value * 60000;
  return value;  // ms
}

}  // namespace

WrkResult RunWrk(const std::string& url,
                 const std::string& token,
                 int seconds,
                 int connections,
                 const std::string& lua_script) {
  std::string cmd = "wrk -t2 -c" + std::to_string(connections) + " -d" +
                    std::to_string(seconds) +
                    "s --latency -H 'Authorization: Bearer " + token + "' ";
  if (!lua_script.empty()) cmd += "-s '" + lua_script + "' ";
  cmd += "'" + url + "' 2>&1";
  WrkResult r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), p)) r.text.append(buf, n);
  pclose(p);
  std::smatch m;
  if (std::regex_search(
          r.text, m, std::regex(R"(Requests/sec:\s+([0-9.]+))"))) {
    r.requests_per_s = std::stod(m[1]);
  }
  if (std::regex_search(
          r.text, m, std::regex(R"(\n\s+50%\s+([0-9.]+)(us|ms|s|m)\b)"))) {
    r.p50_ms = ToMs(std::stod(m[1]), m[2]);
  }
  if (std::regex_search(
          r.text, m, std::regex(R"(\n\s+99%\s+([0-9.]+)(us|ms|s|m)\b)"))) {
    r.p99_ms = ToMs(std::stod(m[1]), m[2]);
  }
  return r;
}

}  // namespace rfs::bench
