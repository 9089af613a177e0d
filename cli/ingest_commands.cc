#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "ingest/bundle_reader.h"
#include "ingest/ingest.h"
#include "storage/data_dir.h"

namespace rfs::cli {
namespace {

void PrintStats(const ingest::BundleStats& s) {
  namespace streams = rfs::streams;
  const ingest::StreamStats wifi = s.Of<streams::Wifi>();
  const int64_t groundtruth = s.Of<streams::GroundTruth>().records;
  std::printf("  duration        %.1f s\n", s.duration_s());
  std::printf("  frames          %lld\n",
              static_cast<long long>(s.Of<streams::Frames>().records));
  std::printf("  distance        %.2f m\n", s.distance_m);
  std::printf("  wifi scans      %lld (%lld readings, %lld distinct BSSIDs)\n",
              static_cast<long long>(wifi.records),
              static_cast<long long>(wifi.rows),
              static_cast<long long>(wifi.distinct));
  std::printf("  landmarks       %lld\n", static_cast<long long>(s.landmarks));
  std::printf("  laser scans     %lld\n",
              static_cast<long long>(s.Of<streams::Scans>().records));
  std::printf(
      "  odometry        %lld encoder, %lld poses, %lld wheel samples\n",
      static_cast<long long>(s.Of<streams::Odometry>().records),
      static_cast<long long>(s.Of<streams::OdometryPoses>().records),
      static_cast<long long>(s.Of<streams::WheelEncoders>().records));
  std::printf("  ground truth    %s\n",
              groundtruth > 0
                  ? ("yes (" + std::to_string(groundtruth) + " poses)").c_str()
                  : "no");
  std::printf("  bundle          %.1f MB%s, sha256 %s\n",
              static_cast<double>(s.bundle_bytes) / 1e6,
              s.compressed ? " (zstd)" : "",
              s.bundle_sha256.c_str());
}

// Prints the report (warnings too) on stderr, where the one-line error also
// goes.
void PrintReport(const ingest::ValidationReport& report) {
  if (report.error_count() + report.warning_count() == 0) return;
  std::fprintf(stderr, "%s", report.ToString().c_str());
}

}  // namespace

void RegisterIngestCommands(CommandRegistry& registry) {
  struct Args {
    std::string bundle;
    storage::StoreLocation data_dir;
    int limit = 100;
    int offset = 0;
  };
  auto args = std::make_shared<Args>();

  CLI::App* ingest = registry.Add(
      nullptr,
      "ingest",
      "Validate a survey bundle and store it in a data directory",
      [args]() -> int {
        auto dir = storage::DataDir::Open(args->data_dir, /*create=*/true);
        if (!dir.ok()) return ReportError(dir.status());
        ingest::IngestOptions options;
        options.spool_dir = dir->spool_dir();
        options.now = Now();
        ingest::ValidationReport report;
        const auto start = std::chrono::steady_clock::now();
        auto result = ingest::IngestBundle(
            args->bundle, dir->db(), dir->frames(), options, report);
        const double seconds = std::chrono::duration<double>(
                                   std::chrono::steady_clock::now() - start)
                                   .count();
        PrintReport(report);
        if (!result.ok()) return ReportError(result.status());
        if (result->already_present) {
          std::printf(
              "survey %s is already stored from this bundle; nothing to do\n",
              result->survey.id.value().c_str());
          return kExitOk;
        }
        std::printf("ingested survey %s in %.2f s (%.0f MB/s)\n",
                    result->survey.id.value().c_str(),
                    seconds,
                    static_cast<double>(result->stats.bundle_bytes) / 1e6 /
                        std::max(seconds, 1e-9));
        PrintStats(result->stats);
        return kExitOk;
      });
  ingest->add_option("bundle", args->bundle, "The bundle (.tar or .tar.zst)")
      ->required();
  AddStoreFlags(
      ingest, args->data_dir, "The data directory (created when missing)");

  CLI::App* surveys = registry.Add(
      nullptr,
      "surveys",
      "List the surveys stored in a data directory",
      [args]() -> int {
        auto dir = storage::DataDir::Open(args->data_dir, /*create=*/false);
        if (!dir.ok()) return ReportError(dir.status());
        storage::SurveyStore store(dir->db());
        auto list = store.List(args->limit, args->offset);
        if (!list.ok()) return ReportError(list.status());
        std::printf("%-24s %9s %7s %9s %6s %5s %9s %s\n",
                    "survey",
                    "duration",
                    "frames",
                    "distance",
                    "scans",
                    "APs",
                    "landmarks",
                    "groundtruth");
        for (const auto& s : *list) {
          std::printf("%-24s %8.1fs %7lld %8.1fm %6lld %5lld %9lld %s\n",
                      s.id.value().c_str(),
                      s.duration_s,
                      static_cast<long long>(s.frame_count),
                      s.distance_m,
                      static_cast<long long>(s.wifi_scan_count),
                      static_cast<long long>(s.distinct_bssids),
                      static_cast<long long>(s.landmark_count),
                      s.has_groundtruth ? "yes" : "no");
        }
        return kExitOk;
      });
  AddStoreFlags(surveys, args->data_dir);
  surveys->add_option("--limit", args->limit, "At most this many surveys")
      ->check(CLI::Range(1, 100000));
  surveys->add_option("--offset", args->offset, "Skip this many surveys")
      ->check(CLI::Range(0, 1 << 30));

  CLI::App* bundle =
      registry.AddGroup("bundle", "Survey bundles: validate without storing");
  CLI::App* check = registry.Add(
      bundle,
      "check",
      "Validate a bundle and print its report and summary",
      [args]() -> int {
        ingest::BundleSink discard;
        ingest::ValidationReport report;
        auto stats = ingest::ReadBundle(args->bundle, {}, discard, report);
        PrintReport(report);
        if (!stats.ok()) return ReportError(stats.status());
        if (!report.ok()) return ReportError(report.ToStatus());
        std::printf("%s: valid bundle\n", args->bundle.c_str());
        PrintStats(*stats);
        return kExitOk;
      });
  check->add_option("bundle", args->bundle, "The bundle (.tar or .tar.zst)")
      ->required();
}

}  // namespace rfs::cli
