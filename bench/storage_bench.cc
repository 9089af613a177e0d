// The two pairs of stores side by side: the embedded default (SQLite and
// files) against PostgreSQL 15 and S3 (OpenStack Swift with s3api), both
// servers started here on loopback. Ingests one synthetic bundle into each
// (in this process, as the ingest job does) and reads the survey's inputs for
// an odometry+bearing run, medians of repeated runs, in wall time (the
// servers' work is in other processes), with where the shared stores' time
// went: PostgreSQL round trips and S3 requests (storage/store_metrics.h).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "core/time.h"
#include "ingest/ingest.h"
#include "ingest/testing/synthetic_bundle.h"
#include "server/runs/survey_inputs.h"
#include "slam/variant.h"
#include "storage/data_dir.h"
#include "storage/store_metrics.h"
#include "storage/testing/postgres_server.h"
#include "storage/testing/swift_server.h"

namespace {

namespace fs = std::filesystem;
using rfs::bench::Emit;
using rfs::bench::Median;
using rfs::storage::StoreLocation;
using rfs::storage::StoreMetrics;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

// The sums of the shared stores' histograms so far: database, objects.
std::pair<double, double> StoreSeconds() {
  std::string text;
  StoreMetrics::Global().Render(text);
  double db = 0, objects = 0;
  for (size_t at = 0; (at = text.find("_sum", at)) != std::string::npos;) {
    const size_t line = text.rfind('\n', at) + 1;
    const size_t value = text.find(' ', at) + 1;
    const double v = std::atof(text.c_str() + value);
    (text.compare(line, 20, "rfs_db_query_seconds") == 0 ? db : objects) += v;
    at = value;
  }
  return {db, objects};
}

struct Timing {
  double ingest_s = 0;
  double load_s = 0;
  double ingest_db_s = 0, ingest_objects_s = 0;
};

// One ingest of `bundle` into `location` and one load of its inputs.
rfs::StatusOr<Timing> IngestAndLoad(const StoreLocation& location,
                                    const fs::path& bundle,
                                    const std::string& survey) {
  Timing t;
  RFS_ASSIGN_OR_RETURN(rfs::storage::DataDir dir,
                       rfs::storage::DataDir::Open(location, true));
  rfs::ingest::IngestOptions options;
  options.spool_dir = dir.spool_dir();
  options.now = rfs::Now();
  rfs::ingest::ValidationReport report;
  const auto [db0, objects0] = StoreSeconds();
  auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(rfs::ingest::IngestBundle(
      bundle, dir.db(), dir.frames(), options, report));
  t.ingest_s = SecondsSince(start);
  const auto [db1, objects1] = StoreSeconds();
  t.ingest_db_s = db1 - db0;
  t.ingest_objects_s = objects1 - objects0;
  const rfs::slam::Variant* variant =
      rfs::slam::BuiltInVariants().Find("odometry+bearing");
  start = std::chrono::steady_clock::now();
  RFS_ASSIGN_OR_RETURN(
      auto header,
      rfs::server::runs::LoadSurveyHeader(dir.db(), rfs::SurveyId(survey)));
  RFS_ASSIGN_OR_RETURN(auto data,
                       rfs::server::runs::LoadSurveyData(
                           dir.db(), header, variant->inputs, dir.frames()));
  t.load_s = SecondsSince(start);
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 500;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 3;
  rfs::testing::TempDir work;
  auto pg = rfs::storage::testing::PostgresServer::Start();
  auto swift = rfs::storage::testing::SwiftServer::Start();
  if (!pg.ok() || !swift.ok()) {
    std::fprintf(stderr,
                 "storage_bench: %s\n",
                 (!pg.ok() ? pg.status() : swift.status()).ToString().c_str());
    return 1;
  }
  (void)(*swift)->CreateBucket("bench");
  ::setenv(
      "AWS_ACCESS_KEY_ID", rfs::storage::testing::SwiftServer::kAccessKey, 1);
  ::setenv(
      "AWS_SECRET_ACCESS_KEY", rfs::storage::testing::SwiftServer::kSecret, 1);

  rfs::ingest::testing::SyntheticOptions o;
  o.frames = frames;
  o.duration_s = frames / 5.0;
  o.rgb_bytes = 60'000;
  o.depth_bytes = 300'000;
  o.survey_id = "storage-bench";
  const fs::path bundle = work.path() / "bundle.tar";
  if (!rfs::ingest::testing::WriteSyntheticBundle(
           rfs::ingest::testing::MakeSyntheticSurvey(o), bundle)
           .ok())
    return 1;
  const double mb = static_cast<double>(fs::file_size(bundle)) / 1e6;

  std::vector<double> ingest[2], load[2], db_s, objects_s;
  for (int r = 0; r < repeats; ++r) {
    for (int shared = 0; shared < 2; ++shared) {
      StoreLocation where = StoreLocation::Directory(
          work.path() /
          ("data-" + std::to_string(shared) + "-" + std::to_string(r)));
      if (shared) {
        auto url = (*pg)->CreateDatabase("bench" + std::to_string(r));
        if (!url.ok()) return 1;
        where.db = *url;
        where.objects = "s3://bench/run" + std::to_string(r);
        where.s3_endpoint = (*swift)->endpoint_url();
      }
      std::fprintf(stderr,
                   "storage_bench: %s, run %d/%d\n",
                   shared ? "PostgreSQL + S3" : "SQLite + files",
                   r + 1,
                   repeats);
      auto t = IngestAndLoad(where, bundle, o.survey_id);
      if (!t.ok()) {
        std::fprintf(
            stderr, "storage_bench: %s\n", t.status().ToString().c_str());
        return 1;
      }
      ingest[shared].push_back(t->ingest_s);
      load[shared].push_back(t->load_s);
      if (shared) {
        db_s.push_back(t->ingest_db_s);
        objects_s.push_back(t->ingest_objects_s);
      }
    }
  }
  const std::string size = std::to_string(frames) + " frames, " +
                           std::to_string(static_cast<int>(mb)) + " MB";
  const double embedded_ingest = Median(ingest[0]);
  const double shared_ingest = Median(ingest[1]);
  const double ingest_ratio = shared_ingest / embedded_ingest;
  Emit({"storage",
        "ingest, SQLite + files, " + size,
        embedded_ingest,
        "s",
        "",
        -1,
        ""});
  Emit({"storage",
        "ingest, PostgreSQL + S3, " + size,
        shared_ingest,
        "s",
        "",
        -1,
        ""});
  Emit({"storage",
        "ingest PostgreSQL + S3 / embedded",
        ingest_ratio,
        "x",
        "<= 3",
        ingest_ratio <= 3 ? 1 : 0,
        ""});
  Emit({"storage",
        "of which PostgreSQL round trips",
        Median(db_s),
        "s",
        "",
        -1,
        ""});
  Emit({"storage", "of which S3 requests", Median(objects_s), "s", "", -1, ""});
  const double load_ratio = Median(load[1]) / Median(load[0]);
  Emit({"storage",
        "load a run's inputs, SQLite + files",
        Median(load[0]),
        "s",
        "",
        -1,
        ""});
  Emit({"storage",
        "load a run's inputs, PostgreSQL + S3",
        Median(load[1]),
        "s",
        "",
        -1,
        ""});
  Emit({"storage",
        "load inputs PostgreSQL + S3 / embedded",
        load_ratio,
        "x",
        "<= 2",
        load_ratio <= 2 ? 1 : 0,
        ""});
  return 0;
}
