// HTTP request rate and latency under load: wrk (50 connections,
// 2 threads, 30 s each) against GET /api/v1/health and a survey list page
// (GET /api/v1/surveys?limit=50 over 200 stored surveys), the real server in
// this process with its access log written to a file. Reports requests/s
// and p50/p99 latency as wrk measures them.
//   rfs_http_bench [WORK_DIR] [SECONDS] [CONNECTIONS]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "bench/bench_util.h"
#include "bench/wrk.h"
#include "core/time.h"
#include "ingest/ingest.h"
#include "ingest/testing/synthetic_bundle.h"
#include "server/auth/auth.h"
#include "server/server.h"
#include "storage/data_dir.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using rfs::bench::Emit;
  const fs::path work = argc > 1 ? fs::path(argv[1])
                                 : fs::temp_directory_path() / "rfs-http-bench";
  const int seconds = argc > 2 ? std::atoi(argv[2]) : 30;
  const int connections = argc > 3 ? std::atoi(argv[3]) : 50;
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path data = work / "data";
  std::string token;
  {
    auto dir = rfs::storage::DataDir::Open(data, true);
    if (!dir.ok()) return 1;
    auto t = rfs::server::auth::CreateToken(
        dir->db(), "bench", rfs::storage::TokenScope::kAnalyst);
    if (!t.ok()) return 1;
    token = t->secret;
    std::fprintf(stderr, "http_bench: ingesting 200 small surveys\n");
    for (int i = 0; i < 200; ++i) {
      rfs::ingest::testing::SyntheticOptions o;
      o.frames = 2;
      o.survey_id = "bench-" + std::to_string(i);
      o.seed = static_cast<uint32_t>(i + 1);
      const fs::path bundle = work / "b.tar";
      if (!rfs::ingest::testing::WriteSyntheticBundle(
               rfs::ingest::testing::MakeSyntheticSurvey(o), bundle)
               .ok()) {
        return 1;
      }
      rfs::ingest::IngestOptions io;
      io.spool_dir = dir->spool_dir();
      io.now = rfs::Now();
      rfs::ingest::ValidationReport report;
      if (!rfs::ingest::IngestBundle(
               bundle, dir->db(), dir->frames(), io, report)
               .ok()) {
        return 1;
      }
    }
  }
  rfs::server::ServerOptions o;
  o.store.data = data;
  o.http.port = 0;
  o.access_log = (work / "access.log").string();
  auto server = rfs::server::Server::Create(o);
  if (!server.ok() || !(*server)->Start().ok()) {
    std::fprintf(stderr, "http_bench: cannot start the server\n");
    return 1;
  }
  struct Target {
    std::string name;
    std::string path;
    double p99_target_ms;
  };
  const Target targets[] = {{"health", "/api/v1/health", -1},
                            {"survey_list", "/api/v1/surveys?limit=50", 10}};
  for (const Target& t : targets) {
    std::fprintf(stderr,
                 "http_bench: wrk %d connections, %d s on %s\n",
                 connections,
                 seconds,
                 t.path.c_str());
    const rfs::bench::WrkResult r = rfs::bench::RunWrk(
        (*server)->url() + t.path, token, seconds, connections);
    if (r.requests_per_s < 0 || r.p99_ms < 0) {
      std::fprintf(stderr,
                   "http_bench: cannot read wrk's output:\n%s\n",
                   r.text.c_str());
      return 1;
    }
    std::fprintf(stderr, "%s", r.text.c_str());
    Emit({"http",
          t.name + "_requests_per_s",
          r.requests_per_s,
          "req/s",
          "",
          -1,
          ""});
    Emit({"http", t.name + "_p50", r.p50_ms, "ms", "", -1, ""});
    Emit({"http",
          t.name + "_p99",
          r.p99_ms,
          "ms",
          t.p99_target_ms > 0 ? "< 10" : "",
          t.p99_target_ms > 0 ? (r.p99_ms < t.p99_target_ms ? 1 : 0) : -1,
          ""});
  }
  (*server)->Shutdown(std::chrono::seconds(10));
  if (std::getenv("RFS_BENCH_KEEP") == nullptr) fs::remove_all(work);
  return 0;
}
