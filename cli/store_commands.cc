// The commands over an installation's two stores as a whole: `gc` and
// `migrate`.
#include <cstdio>
#include <memory>
#include <string>

#include "cli/app.h"
#include "cli/commands.h"
#include "storage/data_dir.h"
#include "storage/object_gc.h"
#include "storage/store_copy.h"

namespace rfs::cli {
namespace {

struct GcArgs {
  storage::StoreLocation store;
  double grace_h = 24;
  bool dry_run = false;
};

std::string Megabytes(uint64_t bytes) {
  char text[32];
  std::snprintf(
      text, sizeof(text), "%.1f MB", static_cast<double>(bytes) / 1e6);
  return text;
}

int RunGc(const GcArgs& a) {
  auto dir = storage::DataDir::Open(a.store, /*create=*/false);
  if (!dir.ok()) return ReportError(dir.status());
  storage::ObjectGcOptions options;
  options.grace = Duration::FromSeconds(a.grace_h * 3600);
  options.dry_run = a.dry_run;
  options.now = Now();
  auto report = storage::CollectObjectGarbage(
      dir->db(), dir->frames(), options, [](int64_t listed) {
        std::fprintf(stderr,
                     "gc: %lld objects listed\n",
                     static_cast<long long>(listed));
      });
  if (!report.ok()) return ReportError(report.status());
  const storage::ObjectGcReport& r = *report;
  std::printf(
      "%s: %lld objects (%s): %lld referenced, %lld unreferenced within the "
      "%.3g h grace kept; %s %lld (%s)",
      a.store.Describe().c_str(),
      static_cast<long long>(r.listed),
      Megabytes(r.listed_bytes).c_str(),
      static_cast<long long>(r.referenced),
      static_cast<long long>(r.young),
      a.grace_h,
      a.dry_run ? "would remove" : "removed",
      static_cast<long long>(r.removed),
      Megabytes(r.removed_bytes).c_str());
  if (r.stale_temporaries > 0) {
    std::printf(", and %lld files of crashed writes",
                static_cast<long long>(r.stale_temporaries));
  }
  std::printf("\n");
  return kExitOk;
}

struct MigrateArgs {
  std::string from;  // sqlite:DIR or DIR.
  storage::StoreLocation to;
  int batch_rows = 2000;
  bool quiet = false;
};

int RunMigrate(const MigrateArgs& a) {
  std::string from_dir = a.from;
  if (from_dir.starts_with("sqlite:")) from_dir = from_dir.substr(7);
  if (from_dir.empty() || from_dir.find("://") != std::string::npos) {
    return ReportError(InvalidArgumentError(
        "the source is an embedded data directory: sqlite:DIR or DIR",
        "--from"));
  }
  if (a.to.db.empty() || a.to.objects.empty()) {
    return ReportError(InvalidArgumentError(
        "name the target's database and objects: --to URL --objects URL",
        a.to.db.empty() ? "--to" : "--objects"));
  }
  auto from = storage::DataDir::Open(from_dir, /*create=*/false);
  if (!from.ok()) return ReportError(from.status().WithContext("--from"));
  auto to = storage::DataDir::Open(a.to, /*create=*/true);
  if (!to.ok()) return ReportError(to.status());
  ProgressPrinter printer(a.quiet);
  storage::StoreCopyOptions options;
  options.batch_rows = a.batch_rows;
  options.progress = [&printer](const storage::StoreCopyProgress& p) {
    printer.Report(
        p.total > 0 ? static_cast<double>(p.done) / static_cast<double>(p.total)
                    : 1.0,
        p.phase + " (" + std::to_string(p.total) + ")");
  };
  auto report = storage::CopyStore(
      from->db(), from->frames(), to->db(), to->frames(), options);
  if (!report.ok()) return ReportError(report.status());
  std::printf("%-20s %10s %10s %10s\n", "table", "rows", "copied", "present");
  for (const storage::TableCopyCount& t : report->tables) {
    std::printf("%-20s %10lld %10lld %10lld\n",
                t.table.c_str(),
                static_cast<long long>(t.source_rows),
                static_cast<long long>(t.copied),
                static_cast<long long>(t.present));
  }
  std::printf(
      "objects: %lld referenced, %lld copied (%.1f MB), %lld verified by "
      "SHA-256\nmigrated %s to %s\n",
      static_cast<long long>(report->objects),
      static_cast<long long>(report->objects_copied),
      static_cast<double>(report->bytes_copied) / 1e6,
      static_cast<long long>(report->objects_verified),
      from->location().Describe().c_str(),
      a.to.Describe().c_str());
  return kExitOk;
}

}  // namespace

void RegisterStoreCommands(CommandRegistry& registry) {
  auto gc = std::make_shared<GcArgs>();
  CLI::App* c = registry.Add(
      nullptr,
      "gc",
      "Delete the objects (frames) no survey refers to any more that are "
      "older than the grace period, and say what went (the server runs it "
      "daily)",
      [gc] { return RunGc(*gc); });
  AddStoreFlags(c, gc->store);
  c->add_option("--grace-hours",
                gc->grace_h,
                "Keep unreferenced objects younger than this: an ingest in "
                "progress has written its frames but not yet committed the "
                "survey that names them")
      ->check(CLI::Range(0.0, 24.0 * 365))
      ->capture_default_str();
  c->add_flag("--dry-run", gc->dry_run, "Count, delete nothing");

  auto migrate = std::make_shared<MigrateArgs>();
  c = registry.Add(
      nullptr,
      "migrate",
      "Copy an embedded data directory (stop its server first) into shared "
      "stores, keeping every id, and verify the copy; a rerun resumes",
      [migrate] { return RunMigrate(*migrate); });
  c->add_option(
       "--from", migrate->from, "The data directory: sqlite:DIR or DIR")
      ->required();
  c->add_option("--to",
                migrate->to.db,
                "The target database: postgresql://USER@HOST:PORT/DB (or "
                "sqlite:DIR)")
      ->required();
  c->add_option("--objects",
                migrate->to.objects,
                "The target object store: s3://BUCKET/PREFIX or file:DIR")
      ->required();
  c->add_option("--s3-endpoint", migrate->to.s3_endpoint, "The S3 server");
  c->add_option("--s3-region", migrate->to.s3_region, "The S3 region")
      ->capture_default_str();
  c->add_option("--batch-rows",
                migrate->batch_rows,
                "Rows per transaction in the target (an interrupted copy "
                "keeps whole batches)")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  c->add_flag("--quiet", migrate->quiet, "No progress lines");
}

}  // namespace rfs::cli
