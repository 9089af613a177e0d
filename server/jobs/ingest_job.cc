#include "server/jobs/ingest_job.h"

#include <atomic>
#include <system_error>

#include "core/time.h"
#include "ingest/ingest.h"
#include "storage/data_dir.h"
#include "storage/frame_store.h"
#include "storage/upload_store.h"

namespace rfs::server::jobs {
namespace {

// A FrameStore that forwards to the data directory's and turns the job's
// stop flag into kCancelled at the next image, and reports progress: the
// image bytes stored over the bundle's size (images are most of a bundle).
class CancellableFrames final : public storage::FrameStore {
 public:
  CancellableFrames(storage::FrameStore& inner,
                    JobContext& ctx,
                    uint64_t bundle_bytes)
      : inner_(inner), ctx_(ctx), bundle_bytes_(bundle_bytes) {}

  StatusOr<bool> PutFile(const std::string& sha256,
                         const std::filesystem::path& file,
                         bool move) override {
    RFS_RETURN_IF_ERROR(Check());
    std::error_code ec;
    const auto size = std::filesystem::file_size(file, ec);
    auto put = inner_.PutFile(sha256, file, move);
    if (!ec) Advance(size);
    return put;
  }
  StatusOr<bool> PutBytes(const std::string& sha256,
                          std::string_view bytes) override {
    RFS_RETURN_IF_ERROR(Check());
    auto put = inner_.PutBytes(sha256, bytes);
    Advance(bytes.size());
    return put;
  }
  StatusOr<std::string> Get(const std::string& sha256) override {
    return inner_.Get(sha256);
  }
  StatusOr<bool> Contains(const std::string& sha256) override {
    return inner_.Contains(sha256);
  }
  Status Remove(const std::string& sha256) override {
    return inner_.Remove(sha256);
  }
  StatusOr<uint64_t> TotalBytes() override { return inner_.TotalBytes(); }
  Status ForEachObject(
      const std::function<Status(const storage::StoredObject&)>& visit)
      override {
    return inner_.ForEachObject(visit);
  }
  void BeginBatch() override { inner_.BeginBatch(); }
  Status EndBatch() override {
    // The last moment to stop: after this the survey commits.
    Status stop = Check();
    Status flushed = inner_.EndBatch();
    RFS_RETURN_IF_ERROR(stop);
    return flushed;
  }

 private:
  Status Check() const {
    if (ctx_.stop_requested()) {
      return CancelledError("the ingest was stopped before it committed");
    }
    return Status::Ok();
  }
  void Advance(uint64_t bytes) {
    stored_ += bytes;
    ++images_;
    const double fraction =
        bundle_bytes_ == 0 ? 0.0
                           : std::min(0.99,
                                      static_cast<double>(stored_) /
                                          static_cast<double>(bundle_bytes_));
    ctx_.SetProgress(fraction,
                     "storing images (" + std::to_string(images_) + ")");
  }

  storage::FrameStore& inner_;
  JobContext& ctx_;
  const uint64_t bundle_bytes_;
  uint64_t stored_ = 0;
  int64_t images_ = 0;
};

nlohmann::json Problems(const ingest::ValidationReport& report) {
  nlohmann::json problems = nlohmann::json::array();
  for (const auto& issue : report.issues()) {
    if (problems.size() >= 100) break;
    problems.push_back(issue.ToString());
  }
  return {{"errors", report.error_count()},
          {"warnings", report.warning_count()},
          {"problems", problems}};
}

StatusOr<nlohmann::json> RunIngest(JobContext& ctx,
                                   const IngestJobOptions& options) {
  const nlohmann::json& p = ctx.params();
  if (!p.contains("bundle") || !p["bundle"].is_string() ||
      !p.contains("sha256") || !p["sha256"].is_string()) {
    return InvalidArgumentError(
        "ingest params need 'bundle' and 'sha256' strings");
  }
  const std::filesystem::path bundle =
      ctx.pool().root() / p["bundle"].get<std::string>();
  const std::string declared = p["sha256"].get<std::string>();
  std::error_code ec;
  const uint64_t size = std::filesystem::file_size(bundle, ec);
  if (ec) {
    return NotFoundError("the uploaded bundle is gone: " + ec.message(),
                         bundle.string());
  }
  // A connection of its own with a long busy timeout: the ingest may wait for
  // short writers, and holds the write lock itself once it starts.
  storage::OpenOptions open;
  open.busy_timeout_ms = 60'000;
  open.create_if_missing = false;
  RFS_ASSIGN_OR_RETURN(
      storage::DataDir dir,
      storage::DataDir::Open(ctx.pool().location(), false, open));
  ctx.SetProgress(0, "reading the bundle");
  CancellableFrames frames(dir.frames(), ctx, size);
  ingest::IngestOptions ingest_options;
  ingest_options.limits = options.limits;
  ingest_options.spool_dir = dir.spool_dir();
  ingest_options.now = Now();
  ingest::ValidationReport report;
  auto result =
      ingest::IngestBundle(bundle, dir.db(), frames, ingest_options, report);
  if (!result.ok()) {
    if (result.status().code() == StatusCode::kCancelled) {
      return result.status();
    }
    if (result.status().code() == StatusCode::kAlreadyExists) {
      ctx.SetError("conflict", Problems(report));
    } else if (report.error_count() > 0 &&
               result.status().code() != StatusCode::kIoError) {
      // A store that failed under a good bundle is the server's trouble
      // (retried), not the bundle's.
      ctx.SetError("invalid_bundle", Problems(report));
    }
    return result.status();
  }
  if (result->stats.bundle_sha256 != declared) {
    ctx.SetError(
        "checksum_mismatch",
        {{"expected", declared}, {"actual", result->stats.bundle_sha256}});
    return DataLossError("the stored bundle's SHA-256 is not the declared one");
  }
  const auto& s = result->survey;
  return nlohmann::json{{"survey_id", s.id.value()},
                        {"already_present", result->already_present},
                        {"bundle_sha256", result->stats.bundle_sha256},
                        {"bundle_bytes", s.bundle_bytes},
                        {"frames", s.frame_count},
                        {"wifi_scans", s.wifi_scan_count},
                        {"duration_s", s.duration_s}};
}

}  // namespace

std::filesystem::path UploadSpoolPath(const std::string& upload_id) {
  return std::filesystem::path("spool") / "uploads" / (upload_id + ".part");
}

JobKind MakeIngestJobKind(const std::filesystem::path& data_dir,
                          const IngestJobOptions& options) {
  JobKind kind;
  kind.name = kIngestKind;
  kind.max_concurrency = 1;
  kind.max_attempts = options.max_attempts;
  kind.run = [options](JobContext& ctx) { return RunIngest(ctx, options); };
  kind.on_terminal = [data_dir](const storage::JobRecord& job) {
    const auto p = nlohmann::json::parse(job.params_json, nullptr, false);
    if (p.is_discarded() || !p.contains("upload_id") ||
        !p["upload_id"].is_string()) {
      return;
    }
    // Only ever a spool file the server named, whatever the params say.
    const std::string id = p["upload_id"].get<std::string>();
    if (!storage::IsUploadId(id)) return;
    std::error_code ec;
    std::filesystem::remove(data_dir / UploadSpoolPath(id), ec);
  };
  return kind;
}

}  // namespace rfs::server::jobs
