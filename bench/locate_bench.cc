// Localisation over HTTP (issue 10): POST /api/v1/locate against the real
// server in this process holding synthetic fingerprint maps of 50, 500 and
// 5,000 sites with 100 APs each. Per map: latency of one client's requests
// (p50/p99, each request timed end to end), beside the library's own time
// for the same queries; then wrk with 50 connections on the 500-site map
// for requests/s. Targets: at least 5,000 requests/s on this 2-core machine.
//   rfs_locate_bench [WORK_DIR] [SECONDS] [CONNECTIONS] [SITES...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "bench/wrk.h"
#include "fingerprint/localizer.h"
#include "server/http/httplib_include.h"
#include "server/server.h"
#include "server/testing/seeded_data_dir.h"

namespace {

namespace fs = std::filesystem;
namespace fp = rfs::fingerprint;
using rfs::bench::Emit;

double Percentile(std::vector<double> v, double f) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(f * v.size()))];
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path work = argc > 1
                            ? fs::path(argv[1])
                            : fs::temp_directory_path() / "rfs-locate-bench";
  const int seconds = argc > 2 ? std::atoi(argv[2]) : 20;
  const int connections = argc > 3 ? std::atoi(argv[3]) : 50;
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path data = work / "data";
  std::vector<int> kSites = {50, 500, 5000};
  if (argc > 4) {
    kSites.clear();
    for (int i = 4; i < argc; ++i) kSites.push_back(std::atoi(argv[i]));
  }
  std::fprintf(stderr, "locate_bench: seeding the maps\n");
  auto seeded = rfs::server::testing::SeedDataDir(data, kSites);
  if (!seeded.ok()) {
    std::fprintf(
        stderr, "locate_bench: %s\n", seeded.status().ToString().c_str());
    return 1;
  }
  const std::vector<std::string>& map_ids = seeded->map_ids;
  const std::string& token = seeded->locate_token;
  std::vector<fp::Localizer> localizers;
  for (fp::FingerprintMap& map : seeded->maps) {
    auto localizer = fp::Localizer::Create(std::move(map));
    if (!localizer.ok()) return 1;
    localizers.push_back(std::move(*localizer));
  }
  rfs::server::ServerOptions o;
  o.data_dir = data;
  o.http.port = 0;
  o.access_log = "";
  auto server = rfs::server::Server::Create(o);
  if (!server.ok() || !(*server)->Start().ok()) {
    std::fprintf(stderr, "locate_bench: cannot start the server\n");
    return 1;
  }
  // 3-scan windows at random places (a phone's last 3 s).
  const auto windows =
      rfs::server::testing::QueryWindows(seeded->radio, 300, 17);
  httplib::Client client((*server)->url());
  client.set_bearer_token_auth(token);
  client.set_keep_alive(true);
  // One write for headers, another for the body: without it Nagle holds the
  // body for the server's delayed ACK (40 ms a request).
  client.set_tcp_nodelay(true);
  for (size_t m = 0; m < map_ids.size(); ++m) {
    std::vector<double> http_ms, lib_ms;
    for (const auto& w : windows) {
      const std::string body = rfs::server::testing::LocateBody(map_ids[m], w);
      auto start = std::chrono::steady_clock::now();
      auto res = client.Post("/api/v1/locate", body, "application/json");
      http_ms.push_back(rfs::bench::SecondsSince(start) * 1e3);
      if (!res || res->status != 200) {
        std::fprintf(stderr,
                     "locate_bench: %s\n",
                     res ? res->body.c_str() : "no answer");
        return 1;
      }
      start = std::chrono::steady_clock::now();
      auto loc = localizers[m].Locate(w, fp::Method::kKl);
      lib_ms.push_back(rfs::bench::SecondsSince(start) * 1e3);
      if (!loc.ok()) return 1;
    }
    const std::string prefix = "kl_" + std::to_string(kSites[m]) + "_sites_";
    char peer[96];
    std::snprintf(peer,
                  sizeof peer,
                  "library: p50 %.3f, p99 %.3f ms",
                  Percentile(lib_ms, 0.5),
                  Percentile(lib_ms, 0.99));
    Emit({"locate",
          prefix + "http_p50",
          Percentile(http_ms, 0.5),
          "ms",
          "",
          -1,
          peer});
    Emit({"locate",
          prefix + "http_p99",
          Percentile(http_ms, 0.99),
          "ms",
          "",
          -1,
          ""});
  }
  // wrk posts one fixed window to each map in turn.
  for (size_t m = 0; m < map_ids.size(); ++m) {
    const fs::path script = work / ("locate-" + map_ids[m] + ".lua");
    {
      std::ofstream lua(script);
      lua << "wrk.method = \"POST\"\n"
          << "wrk.headers[\"Content-Type\"] = \"application/json\"\n"
          << "wrk.body = [==["
          << rfs::server::testing::LocateBody(map_ids[m], windows[0])
          << "]==]\n";
    }
    std::fprintf(stderr,
                 "locate_bench: wrk %d connections, %d s, %d sites\n",
                 connections,
                 seconds,
                 kSites[m]);
    const auto w = rfs::bench::RunWrk((*server)->url() + "/api/v1/locate",
                                      token,
                                      seconds,
                                      connections,
                                      script.string());
    std::fprintf(stderr, "%s", w.text.c_str());
    if (w.requests_per_s < 0) return 1;
    const std::string prefix = "kl_" + std::to_string(kSites[m]) + "_sites_";
    Emit({"locate",
          prefix + "requests_per_s",
          w.requests_per_s,
          "req/s",
          ">= 5000",
          w.requests_per_s >= 5000 ? 1 : 0,
          ""});
    Emit({"locate", prefix + "wrk_p99", w.p99_ms, "ms", "", -1, ""});
  }
  (*server)->Shutdown(std::chrono::seconds(10));
  if (std::getenv("RFS_BENCH_KEEP") == nullptr) fs::remove_all(work);
  return 0;
}
