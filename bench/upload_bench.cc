// Upload throughput on loopback: `rfsurvey upload`'s client library
// against the real server in this process, 1 MiB and 8 MiB chunks, each with
// a SHA-256 Upload-Checksum, fsync before every acknowledgement, and the
// server's whole-file SHA-256 check on the last chunk. The file is random
// bytes (the ingest does not run: job workers are off, so that only the
// upload is timed). Reports MB/s from the first byte to the last
// acknowledgement, the median of the runs.
//   rfs_upload_bench [WORK_DIR] [MEGABYTES] [RUNS]
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "bench/bench_util.h"
#include "server/auth/auth.h"
#include "server/server.h"
#include "server/upload/upload_client.h"
#include "storage/data_dir.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using rfs::bench::Emit;
  const fs::path work = argc > 1
                            ? fs::path(argv[1])
                            : fs::temp_directory_path() / "rfs-upload-bench";
  const int megabytes = argc > 2 ? std::atoi(argv[2]) : 256;
  const int runs = argc > 3 ? std::atoi(argv[3]) : 5;
  fs::remove_all(work);
  fs::create_directories(work);
  const fs::path file = work / "random.bin";
  {
    std::mt19937_64 rng(42);
    std::ofstream out(file, std::ios::binary);
    std::vector<uint64_t> block(1 << 17);
    for (int i = 0; i < megabytes; ++i) {
      for (auto& v : block) v = rng();
      out.write(reinterpret_cast<const char*>(block.data()), 1 << 20);
    }
  }
  const fs::path data = work / "data";
  std::string token;
  {
    auto dir = rfs::storage::DataDir::Open(data, true);
    if (!dir.ok()) return 1;
    auto t = rfs::server::auth::CreateToken(
        dir->db(), "bench", rfs::storage::TokenScope::kUpload);
    if (!t.ok()) return 1;
    token = t->secret;
  }
  rfs::server::ServerOptions o;
  o.store.data = data;
  o.http.port = 0;
  o.job_workers = 0;
  o.access_log = (work / "access.log").string();
  auto server = rfs::server::Server::Create(o);
  if (!server.ok() || !(*server)->Start().ok()) {
    std::fprintf(stderr, "upload_bench: cannot start the server\n");
    return 1;
  }
  for (uint64_t chunk : {uint64_t{1} << 20, uint64_t{8} << 20}) {
    std::vector<double> rates;
    for (int r = 0; r < runs; ++r) {
      rfs::server::upload::UploadClientOptions c;
      c.server_url = (*server)->url();
      c.token = token;
      c.chunk_bytes = chunk;
      c.wait_for_ingest = false;
      // A fresh upload each run (the same bytes would resume the last one).
      c.give_up_after_s = 10;
      const auto result = rfs::server::upload::UploadBundle(file, c);
      if (!result.status.ok()) {
        std::fprintf(
            stderr, "upload_bench: %s\n", result.status.ToString().c_str());
        return 1;
      }
      const double mb_s = static_cast<double>(result.length_bytes) / 1e6 /
                          result.upload_seconds;
      std::fprintf(stderr,
                   "upload_bench: %d MiB in %llu-byte chunks: %.0f MB/s\n",
                   megabytes,
                   static_cast<unsigned long long>(chunk),
                   mb_s);
      rates.push_back(mb_s);
      // The ingest would delete the spool file; without it the runs pile
      // up gigabytes of dirty pages that slow the next ones down.
      std::error_code ec;
      fs::remove(data / "spool" / "uploads" / (result.upload_id + ".part"), ec);
    }
    const double median = rfs::bench::Median(rates);
    Emit({"upload",
          "loopback_" + std::to_string(chunk >> 20) + "MiB_chunks",
          median,
          "MB/s",
          ">= 200",
          median >= 200 ? 1 : 0,
          ""});
  }
  (*server)->Shutdown(std::chrono::seconds(10));
  if (std::getenv("RFS_BENCH_KEEP") == nullptr) fs::remove_all(work);
  return 0;
}
