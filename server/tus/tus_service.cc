#include "server/tus/tus_service.h"

#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/encoding.h"
#include "core/text.h"
#include "core/time.h"
#include "server/api/render.h"
#include "server/jobs/ingest_job.h"
#include "server/tus/internal/tus_internal.h"
#include "storage/job_store.h"
#include "storage/sha256.h"

namespace rfs::server::tus {

using storage::UploadRecord;
using storage::UploadState;
using storage::UploadStore;

std::optional<std::map<std::string, std::string>> ParseUploadMetadata(
    std::string_view header) {
  std::map<std::string, std::string> out;
  size_t pos = 0;
  while (pos <= header.size()) {
    size_t end = header.find(',', pos);
    if (end == std::string_view::npos) end = header.size();
    std::string_view pair = header.substr(pos, end - pos);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    while (!pair.empty() && pair.back() == ' ') pair.remove_suffix(1);
    if (pair.empty()) {
      if (header.empty()) return out;
      return std::nullopt;
    }
    const size_t space = pair.find(' ');
    const std::string key(pair.substr(0, space));
    std::string value;
    if (space != std::string_view::npos) {
      std::optional<std::string> decoded = Base64Decode(pair.substr(space + 1));
      if (!decoded) return std::nullopt;
      value = std::move(*decoded);
    }
    if (key.empty() || !out.emplace(key, std::move(value)).second) {
      return std::nullopt;
    }
    pos = end + 1;
  }
  return out;
}

TusService::TusService(DbPool& pool,
                       http::Metrics& metrics,
                       jobs::JobRunner& runner,
                       TusOptions options)
    : pool_(pool), metrics_(metrics), runner_(runner), options_(options) {}

TusService::~TusService() { StopSweeper(); }

std::filesystem::path TusService::SpoolFile(const std::string& id) const {
  return pool_.root() / jobs::UploadSpoolPath(id);
}

std::shared_ptr<TusService::Upload> TusService::Lookup(const std::string& id,
                                                       Status* error) {
  {
    std::lock_guard lock(registry_mu_);
    auto it = uploads_.find(id);
    if (it != uploads_.end()) return it->second;
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) {
    *error = lease.status();
    return nullptr;
  }
  auto found = UploadStore(lease->db()).Find(id);
  if (!found.ok()) {
    *error = found.status();
    return nullptr;
  }
  if (!found->has_value()) return nullptr;
  auto u = std::make_shared<Upload>();
  u->record = std::move(**found);
  std::lock_guard lock(registry_mu_);
  return uploads_.emplace(id, u).first->second;
}

void TusService::Forget(const std::string& id) {
  std::lock_guard lock(registry_mu_);
  uploads_.erase(id);
}

void TusService::PersistProgress(const UploadRecord& r) {
  std::lock_guard lock(progress_mu_);
  if (!progress_db_) {
    storage::OpenOptions fast;
    fast.busy_timeout_ms = 50;
    fast.create_if_missing = false;
    auto db = pool_.location().OpenDatabase(fast);
    if (!db.ok()) return;
    progress_db_.emplace(std::move(*db));
  }
  const Status s = UploadStore(*progress_db_)
                       .SaveProgress(r.id, r.offset_bytes, r.expires_at, Now());
  if (!s.ok()) {
    spdlog::debug(
        "upload {}: progress not persisted now: {}", r.id, s.ToString());
  }
}

void TusService::SetUploadHeaders(httplib::Response& res,
                                  const UploadRecord& r) {
  res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
  res.set_header("Upload-Length", std::to_string(r.length_bytes));
  if (r.state == UploadState::kReceiving) {
    res.set_header("Upload-Expires", HttpDate(r.expires_at));
  }
  if (r.job) res.set_header("Rfs-Job", std::to_string(r.job->value()));
}

bool TusService::ExpireIfOverdue(Upload& u, Time now) {
  const UploadRecord r = u.Snapshot();
  if (r.state != UploadState::kReceiving || now <= r.expires_at) return false;
  auto lease = pool_.Acquire();
  if (!lease.ok()) return false;
  const Status s = UploadStore(lease->db()).MarkExpired(r.id, now);
  if (!s.ok() && s.code() != StatusCode::kFailedPrecondition) {
    spdlog::warn("upload {}: cannot expire it: {}", r.id, s.ToString());
    return false;
  }
  // The state changes before the bytes go, so whoever sees the spool file
  // gone also sees the upload expired.
  u.Update([](UploadRecord& rec) { rec.state = UploadState::kExpired; });
  Forget(r.id);  // Finished uploads are read from the database again.
  std::error_code ec;
  std::filesystem::remove(SpoolFile(r.id), ec);
  metrics_.CountUploadEvent("expired");
  spdlog::info("upload {} expired", r.id);
  return true;
}

StatusOr<JobId> TusService::Finalize(Upload& u) {
  const UploadRecord r = u.Snapshot();
  if (r.state == UploadState::kComplete && r.job) return *r.job;
  if (r.state != UploadState::kReceiving || r.offset_bytes != r.length_bytes) {
    return FailedPreconditionError("upload " + r.id + " is not finished");
  }
  PersistProgress(r);
  std::string actual;
  if (u.whole && u.hashed_bytes == r.length_bytes) {
    actual = HexEncode(u.whole->Final());
    u.whole.reset();
  } else {
    RFS_ASSIGN_OR_RETURN(actual, storage::Sha256OfFile(SpoolFile(r.id)));
  }
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  if (actual != r.sha256) {
    const std::string message = "the uploaded bundle's SHA-256 is " + actual +
                                ", not the declared " + r.sha256;
    const std::string error = nlohmann::json{
        {"code", "checksum_mismatch"},
        {"message", message},
        {"details",
         {{"scope", "upload"},
          {"expected", r.sha256},
          {"actual", actual}}}}.dump();
    RFS_RETURN_IF_ERROR(UploadStore(lease.db()).MarkFailed(r.id, error, Now()));
    u.Update([&](UploadRecord& rec) {
      rec.state = UploadState::kFailed;
      rec.error_json = error;
    });
    Forget(r.id);
    std::error_code ec;
    std::filesystem::remove(SpoolFile(r.id), ec);
    metrics_.CountUploadEvent("checksum_failed");
    return DataLossError(message);
  }
  storage::NewJob job;
  job.kind = jobs::kIngestKind;
  job.params_json = nlohmann::json{
      {"upload_id", r.id},
      {"bundle", jobs::UploadSpoolPath(r.id)},
      {"sha256",
       r.sha256}}.dump();
  job.max_attempts = options_.ingest_max_attempts;
  job.owner_token = r.owner_token;
  const Time now = Now();
  RFS_ASSIGN_OR_RETURN(storage::Transaction tx,
                       storage::Transaction::Begin(lease.db()));
  RFS_ASSIGN_OR_RETURN(const JobId id,
                       storage::JobStore(lease.db()).Enqueue(job, now));
  RFS_RETURN_IF_ERROR(UploadStore(lease.db()).MarkComplete(r.id, id, now));
  RFS_RETURN_IF_ERROR(tx.Commit());
  u.Update([&](UploadRecord& rec) {
    rec.state = UploadState::kComplete;
    rec.job = id;
    rec.completed_at = now;
  });
  Forget(r.id);
  metrics_.CountUploadEvent("completed");
  runner_.Notify();
  spdlog::info("upload {} complete ({} bytes); ingest job {}",
               r.id,
               r.length_bytes,
               id.value());
  return id;
}

Status TusService::Recover() {
  std::filesystem::create_directories(pool_.root() / "spool" / "uploads");
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  UploadStore store(lease.db());
  std::vector<UploadRecord> receiving;
  for (int offset = 0;; offset += 1000) {
    storage::UploadFilter f;
    f.state = UploadState::kReceiving;
    f.limit = 1000;
    f.offset = offset;
    RFS_ASSIGN_OR_RETURN(std::vector<UploadRecord> page, store.List(f));
    receiving.insert(receiving.end(), page.begin(), page.end());
    if (page.size() < 1000) break;
  }
  const Time now = Now();
  for (UploadRecord& r : receiving) {
    const auto path = SpoolFile(r.id);
    std::error_code ec;
    uint64_t size = std::filesystem::file_size(path, ec);
    if (ec) {
      const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT, 0600);
      if (fd >= 0) ::close(fd);
      size = 0;
    }
    if (size > static_cast<uint64_t>(r.offset_bytes)) {
      // Bytes past the persisted offset were never known good and synced.
      std::filesystem::resize_file(path, r.offset_bytes, ec);
      if (ec) return IoError("cannot truncate: " + ec.message(), path);
    } else if (size < static_cast<uint64_t>(r.offset_bytes)) {
      r.offset_bytes = static_cast<int64_t>(size);
      RFS_RETURN_IF_ERROR(
          store.SaveProgress(r.id, r.offset_bytes, r.expires_at, now));
    }
    auto u = std::make_shared<Upload>();
    u->record = r;
    {
      std::lock_guard lock(registry_mu_);
      uploads_[r.id] = u;
    }
    std::lock_guard write(u->write);
    if (ExpireIfOverdue(*u, now)) continue;
    if (r.offset_bytes == r.length_bytes) {
      auto job = Finalize(*u);
      if (!job.ok()) {
        spdlog::warn(
            "upload {}: cannot finish it: {}", r.id, job.status().ToString());
      }
    }
  }
  if (!receiving.empty()) {
    spdlog::info("recovered {} upload(s) in progress", receiving.size());
  }
  return Sweep().status();
}

StatusOr<int> TusService::Sweep() {
  std::vector<UploadRecord> overdue;
  {
    RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
    RFS_ASSIGN_OR_RETURN(overdue, UploadStore(lease.db()).ListExpired(Now()));
  }
  int expired = 0;
  for (const UploadRecord& r : overdue) {
    Status error;
    auto u = Lookup(r.id, &error);
    if (!u) continue;
    std::unique_lock write(u->write, std::try_to_lock);
    if (!write.owns_lock()) continue;  // A chunk is arriving.
    if (ExpireIfOverdue(*u, Now())) {
      ++expired;
    } else if (u->Snapshot().state == UploadState::kReceiving) {
      PersistProgress(u->Snapshot());  // The database's expiry was behind.
    }
  }
  return expired;
}

void TusService::StartSweeper() {
  sweeper_.Start(std::chrono::milliseconds(
                     static_cast<int64_t>(options_.sweep_interval_s * 1000)),
                 [this] {
                   auto swept = Sweep();
                   if (!swept.ok()) {
                     spdlog::warn("upload sweep: {}",
                                  swept.status().ToString());
                   }
                 });
}

void TusService::StopSweeper() { sweeper_.Stop(); }

}  // namespace rfs::server::tus
