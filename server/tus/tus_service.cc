#include "server/tus/tus_service.h"

#include <fcntl.h>
#include <openssl/evp.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/encoding.h"
#include "core/text.h"
#include "core/time.h"
#include "server/api/render.h"
#include "server/http/params.h"
#include "server/jobs/ingest_job.h"
#include "storage/job_store.h"
#include "storage/sha256.h"

namespace rfs::server::tus {

using storage::UploadRecord;
using storage::UploadState;
using storage::UploadStore;

namespace {

constexpr const char* kTusVersion = "1.0.0";
// Received bytes are written in pieces of this size, and the kernel is asked
// to start writing each piece back at once (sync_file_range), so that the
// fdatasync before the acknowledgement finds little left to do: the disk
// works while the rest of the chunk arrives.
constexpr size_t kWriteBuffer = 256 << 10;

struct FdCloser {
  int fd = -1;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

Status PWriteAll(int fd, std::string_view bytes, uint64_t offset) {
  while (!bytes.empty()) {
    const ssize_t n =
        ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno == ENOSPC ? ResourceExhaustedError("the disk is full")
                             : IoError(std::string("write failed: ") +
                                       std::strerror(errno));
    }
    bytes.remove_prefix(static_cast<size_t>(n));
    offset += static_cast<uint64_t>(n);
  }
  return Status::Ok();
}

// A chunk digest over OpenSSL's EVP interface.
class Digest {
 public:
  explicit Digest(const EVP_MD* md) : ctx_(EVP_MD_CTX_new()) {
    EVP_DigestInit_ex(ctx_, md, nullptr);
  }
  // A digest that goes on from `other`'s state.
  explicit Digest(const Digest& other, int /*copy*/) : ctx_(EVP_MD_CTX_new()) {
    EVP_MD_CTX_copy_ex(ctx_, other.ctx_);
  }
  ~Digest() { EVP_MD_CTX_free(ctx_); }
  Digest(const Digest&) = delete;
  Digest& operator=(const Digest&) = delete;
  void Update(const char* data, size_t n) { EVP_DigestUpdate(ctx_, data, n); }
  std::string Final() {
    unsigned char out[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    EVP_DigestFinal_ex(ctx_, out, &len);
    return std::string(reinterpret_cast<char*>(out), len);
  }

 private:
  EVP_MD_CTX* ctx_;
};

struct Checksum {
  std::string algorithm;
  const EVP_MD* md = nullptr;
  std::string digest;  // Raw bytes.
};

std::string Lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

bool CanSee(const auth::Principal& who, const UploadRecord& r, bool write) {
  if (who.is_admin()) return true;
  if (r.owner_token && *r.owner_token == who.token_key) return true;
  return !write && who.scope == auth::TokenScope::kAnalyst;
}

}  // namespace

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

struct TusService::Upload {
  // Held by whoever changes the bytes or the state: a PATCH (a second
  // writer gets 423), termination, finishing, expiry.
  std::mutex write;
  mutable std::mutex mu;
  UploadRecord record;  // offset_bytes is the acknowledged offset.
  bool deleted = false;
  // SHA-256 of the first `hashed_bytes` bytes, kept while chunks arrive in
  // order, so that the finished upload need not be read again to check it.
  // Lost at a restart (the file is hashed then). Guarded by `write`.
  std::unique_ptr<Digest> whole;
  int64_t hashed_bytes = 0;

  UploadRecord Snapshot() const {
    std::lock_guard lock(mu);
    return record;
  }
  template <typename F>
  void Update(F f) {
    std::lock_guard lock(mu);
    f(record);
  }
};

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
    auto db = storage::Database::Open(
        pool_.root() / storage::DataDir::kDatabaseName, fast);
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
  sweeper_ = std::thread([this] {
    std::unique_lock lock(sweeper_mu_);
    while (!sweeper_stop_) {
      sweeper_wake_.wait_for(lock,
                             std::chrono::milliseconds(static_cast<int64_t>(
                                 options_.sweep_interval_s * 1000)),
                             [&] { return sweeper_stop_; });
      if (sweeper_stop_) break;
      lock.unlock();
      auto swept = Sweep();
      if (!swept.ok()) {
        spdlog::warn("upload sweep: {}", swept.status().ToString());
      }
      lock.lock();
    }
  });
}

void TusService::StopSweeper() {
  {
    std::lock_guard lock(sweeper_mu_);
    sweeper_stop_ = true;
  }
  sweeper_wake_.notify_all();
  if (sweeper_.joinable()) sweeper_.join();
}

namespace {

// 412 unless the request speaks tus 1.0.0.
bool CheckTusVersion(http::Exchange& ex) {
  ex.res.set_header("Tus-Resumable", kTusVersion);
  if (ex.req.get_header_value("Tus-Resumable") == kTusVersion) return true;
  ex.res.set_header("Tus-Version", kTusVersion);
  ex.Error(412,
           http::code::kTusVersion,
           "this server speaks tus " + std::string(kTusVersion) +
               "; send Tus-Resumable: " + kTusVersion,
           {{"supported", {kTusVersion}}});
  return false;
}

void NotFound(http::Exchange& ex, const std::string& id) {
  ex.Error(404, http::code::kNotFound, "no upload '" + id + "'");
}

// 410 for uploads that cannot take bytes any more.
bool AnswerGone(http::Exchange& ex, const UploadRecord& r) {
  if (r.state == UploadState::kExpired) {
    ex.Error(410,
             http::code::kUploadExpired,
             "upload " + r.id + " expired on " + HttpDate(r.expires_at),
             {{"expired_at", Rfc3339(r.expires_at)}});
    return true;
  }
  if (r.state == UploadState::kFailed) {
    nlohmann::json details = api::ParseStored(r.error_json);
    ex.Error(410,
             http::code::kUploadFailed,
             "upload " + r.id + " failed; start a new one",
             {{"error", details}});
    return true;
  }
  return false;
}

}  // namespace

std::shared_ptr<TusService::Upload> TusService::Resolve(http::Exchange& ex,
                                                        bool write) {
  const std::string id = ex.PathParam(1);
  if (!storage::IsUploadId(id)) {
    NotFound(ex, id);
    return nullptr;
  }
  Status error;
  auto u = Lookup(id, &error);
  if (!error.ok()) {
    ex.StatusError(error);
    return nullptr;
  }
  if (!u || !CanSee(ex.principal, u->Snapshot(), write)) {
    NotFound(ex, id);
    return nullptr;
  }
  return u;
}

void TusService::HandleOptions(http::Exchange& ex) {
  ex.res.status = 204;
  ex.res.set_header("Tus-Resumable", kTusVersion);
  ex.res.set_header("Tus-Version", kTusVersion);
  ex.res.set_header("Tus-Extension",
                    "creation,checksum,termination,expiration");
  ex.res.set_header("Tus-Max-Size", std::to_string(options_.max_upload_bytes));
  ex.res.set_header("Tus-Checksum-Algorithm", "sha1,sha256");
}

void TusService::HandleCreate(http::Exchange& ex) {
  if (!CheckTusVersion(ex)) return;
  if (ex.req.has_header("Upload-Defer-Length")) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Defer-Length is not supported: declare Upload-Length",
             {{"header", "Upload-Defer-Length"}});
    return;
  }
  const auto length =
      ParseNonNegative(ex.req.get_header_value("Upload-Length"));
  if (!length || *length < 1) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Length must be a positive integer",
             {{"header", "Upload-Length"}});
    return;
  }
  if (static_cast<uint64_t>(*length) > options_.max_upload_bytes) {
    ex.Error(413,
             http::code::kPayloadTooLarge,
             "Upload-Length " + std::to_string(*length) +
                 " is more than the server accepts",
             {{"limit_bytes", options_.max_upload_bytes}});
    return;
  }
  const std::string raw_metadata = ex.req.get_header_value("Upload-Metadata");
  const auto metadata = ParseUploadMetadata(raw_metadata);
  if (!metadata) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Metadata is malformed: 'key base64value' pairs "
             "separated by commas",
             {{"header", "Upload-Metadata"}});
    return;
  }
  for (const char* key : {"filename", "sha256"}) {
    if (!metadata->contains(key) || metadata->at(key).empty()) {
      ex.Error(400,
               http::code::kInvalidArgument,
               std::string("Upload-Metadata must carry '") + key + "'",
               {{"header", "Upload-Metadata"}, {"key", key}});
      return;
    }
  }
  // Stored text is UTF-8 by construction: listings print it as JSON.
  for (const auto& [key, value] : *metadata) {
    if (!IsValidUtf8(value)) {
      ex.Error(400,
               http::code::kInvalidArgument,
               "the Upload-Metadata value of '" + EscapeBytes(key) +
                   "' is not UTF-8: '" + EscapeBytes(value) + "'",
               {{"header", "Upload-Metadata"}, {"key", EscapeBytes(key)}});
      return;
    }
  }
  const std::string sha256 = Lower(metadata->at("sha256"));
  if (!storage::IsSha256Hex(sha256)) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "the 'sha256' metadata must be 64 hex digits (the SHA-256 of "
             "the whole bundle)",
             {{"header", "Upload-Metadata"}, {"key", "sha256"}});
    return;
  }
  if (!ex.body.empty()) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "creation-with-upload is not supported: send the bytes with "
             "PATCH",
             {{"header", "Content-Length"}});
    return;
  }
  auto id = RandomHex(16);
  if (!id.ok()) return ex.StatusError(id.status());
  const Time now = Now();
  UploadRecord r;
  r.id = *id;
  r.length_bytes = *length;
  r.sha256 = sha256;
  r.filename = std::string(TruncateUtf8(metadata->at("filename"), 255));
  r.metadata = raw_metadata;
  r.owner_token = ex.principal.token_key;
  r.created_at = now;
  r.updated_at = now;
  r.expires_at = now + Duration::FromSeconds(options_.upload_lifetime_s);
  const auto path = SpoolFile(r.id);
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    return ex.StatusError(IoError(
        std::string("cannot create the spool file: ") + std::strerror(errno)));
  }
  ::close(fd);
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  if (Status s = UploadStore(lease->db()).Insert(r); !s.ok()) {
    std::filesystem::remove(path, ec);
    return ex.StatusError(s);
  }
  auto u = std::make_shared<Upload>();
  u->record = r;
  {
    std::lock_guard lock(registry_mu_);
    uploads_[r.id] = u;
  }
  metrics_.CountUploadEvent("created");
  ex.res.set_header("Location", "/api/v1/uploads/" + r.id);
  SetUploadHeaders(ex.res, r);
  ex.Json(201, api::UploadJson(r, std::nullopt, std::nullopt));
}

void TusService::HandleHead(http::Exchange& ex) {
  if (!CheckTusVersion(ex)) return;
  auto u = Resolve(ex, false);
  if (!u) return;
  {
    std::unique_lock write(u->write, std::try_to_lock);
    if (write.owns_lock()) {
      if (u->deleted) return NotFound(ex, u->Snapshot().id);
      ExpireIfOverdue(*u, Now());
      const UploadRecord r = u->Snapshot();
      if (r.state == UploadState::kReceiving &&
          r.offset_bytes == r.length_bytes) {
        auto job = Finalize(*u);
        if (!job.ok() && job.status().code() != StatusCode::kDataLoss) {
          return ex.StatusError(job.status());
        }
      }
    }
  }
  const UploadRecord r = u->Snapshot();
  if (AnswerGone(ex, r)) return;
  ex.res.status = 200;
  ex.res.set_header("Cache-Control", "no-store");
  if (!r.metadata.empty()) ex.res.set_header("Upload-Metadata", r.metadata);
  SetUploadHeaders(ex.res, r);
}

void TusService::HandlePatch(http::Exchange& ex,
                             const httplib::ContentReader& content) {
  const uint64_t max_chunk = options_.max_chunk_bytes;
  auto refuse_after = [&] {
    http::DiscardBody(ex.req, ex.res, content, max_chunk);
  };
  if (!CheckTusVersion(ex)) return refuse_after();
  auto u = Resolve(ex, true);
  if (!u) return refuse_after();
  const std::string type = ex.req.get_header_value("Content-Type");
  if (type.substr(0, type.find(';')) != "application/offset+octet-stream") {
    refuse_after();
    return ex.Error(415,
                    http::code::kUnsupportedMediaType,
                    "a PATCH body must be application/offset+octet-stream",
                    {{"header", "Content-Type"}});
  }
  const auto offset =
      ParseNonNegative(ex.req.get_header_value("Upload-Offset"));
  if (!offset) {
    refuse_after();
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "Upload-Offset must be a non-negative integer",
                    {{"header", "Upload-Offset"}});
  }
  std::optional<Checksum> checksum;
  if (ex.req.has_header("Upload-Checksum")) {
    const std::string h = ex.req.get_header_value("Upload-Checksum");
    const size_t space = h.find(' ');
    Checksum c;
    c.algorithm = Lower(h.substr(0, space));
    if (c.algorithm == "sha1") c.md = EVP_sha1();
    if (c.algorithm == "sha256") c.md = EVP_sha256();
    std::optional<std::string> digest;
    if (space != std::string::npos) digest = Base64Decode(h.substr(space + 1));
    if (c.md == nullptr || !digest ||
        digest->size() != static_cast<size_t>(EVP_MD_size(c.md))) {
      refuse_after();
      return ex.Error(
          400,
          http::code::kInvalidArgument,
          c.md == nullptr
              ? "checksum algorithm '" + c.algorithm + "' is not supported"
              : "the Upload-Checksum digest is not base64 of " +
                    std::to_string(EVP_MD_size(c.md)) + " bytes",
          {{"header", "Upload-Checksum"}, {"supported", {"sha1", "sha256"}}});
    }
    c.digest = std::move(*digest);
    checksum = std::move(c);
  }
  const std::optional<uint64_t> length = http::ContentLength(ex.req);
  if (length && *length > max_chunk) {
    ex.res.set_header("Connection", "close");
    return ex.Error(
        413,
        http::code::kPayloadTooLarge,
        "a chunk may have at most " + std::to_string(max_chunk) + " bytes",
        {{"limit_bytes", max_chunk}});
  }

  std::unique_lock write(u->write, std::try_to_lock);
  if (!write.owns_lock()) {
    refuse_after();
    return ex.Error(423,
                    http::code::kUploadLocked,
                    "another request is writing to upload " + u->Snapshot().id +
                        "; retry after it ends");
  }
  if (u->deleted) {
    refuse_after();
    return NotFound(ex, u->Snapshot().id);
  }
  ExpireIfOverdue(*u, Now());
  UploadRecord r = u->Snapshot();
  if (AnswerGone(ex, r)) return refuse_after();
  if (r.state == UploadState::kComplete) {
    refuse_after();
    if (static_cast<int64_t>(*offset) == r.length_bytes &&
        length.value_or(0) == 0) {
      SetUploadHeaders(ex.res, r);
      ex.res.status = 204;
      return;
    }
    ex.res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
    return ex.Error(409,
                    http::code::kOffsetMismatch,
                    "upload " + r.id + " is complete",
                    {{"expected", r.offset_bytes}, {"got", *offset}});
  }
  if (static_cast<int64_t>(*offset) != r.offset_bytes) {
    refuse_after();
    ex.res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
    return ex.Error(409,
                    http::code::kOffsetMismatch,
                    "Upload-Offset is " + std::to_string(*offset) +
                        " but the upload is at " +
                        std::to_string(r.offset_bytes),
                    {{"expected", r.offset_bytes}, {"got", *offset}});
  }
  const uint64_t remaining =
      static_cast<uint64_t>(r.length_bytes - r.offset_bytes);
  if (length && *length > remaining) {
    refuse_after();
    return ex.Error(413,
                    http::code::kPayloadTooLarge,
                    "the chunk runs past Upload-Length: " +
                        std::to_string(remaining) + " bytes remain",
                    {{"remaining_bytes", remaining}});
  }

  const auto path = SpoolFile(r.id);
  FdCloser fd{::open(path.c_str(), O_WRONLY | O_CREAT, 0600)};
  if (fd.fd < 0 || ::ftruncate(fd.fd, r.offset_bytes) != 0) {
    refuse_after();
    return ex.StatusError(IoError(std::string("cannot open the spool file: ") +
                                  std::strerror(errno)));
  }
  std::optional<Digest> digest;
  if (checksum) digest.emplace(checksum->md);
  if (!u->whole && r.offset_bytes == 0) {
    u->whole = std::make_unique<Digest>(EVP_sha256());
    u->hashed_bytes = 0;
  }
  std::unique_ptr<Digest> running;
  if (u->whole && u->hashed_bytes == r.offset_bytes) {
    running = std::make_unique<Digest>(*u->whole, 0);
  }
  // Per thread and kept: a fresh buffer per request costs a page fault per
  // 4 KiB of it.
  thread_local std::string buffer;
  buffer.clear();
  buffer.reserve(kWriteBuffer);
  const uint64_t start = static_cast<uint64_t>(r.offset_bytes);
  uint64_t received = 0;
  uint64_t flushed = 0;
  bool too_long = false;
  Status io;
  const bool whole = content([&](const char* data, size_t n) {
    if (received + n > remaining || received + n > max_chunk) {
      too_long = true;
      return false;
    }
    if (digest) digest->Update(data, n);
    if (running) running->Update(data, n);
    buffer.append(data, n);
    received += n;
    if (buffer.size() >= kWriteBuffer) {
      io = PWriteAll(fd.fd, buffer, start + flushed);
      if (!io.ok()) return false;
      if (options_.fsync_chunks) {
        ::sync_file_range(fd.fd,
                          static_cast<off_t>(start + flushed),
                          static_cast<off_t>(buffer.size()),
                          SYNC_FILE_RANGE_WRITE);
      }
      flushed += buffer.size();
      buffer.clear();
    }
    return true;
  });
  if (io.ok() && !buffer.empty()) {
    io = PWriteAll(fd.fd, buffer, start + flushed);
    if (io.ok()) flushed += buffer.size();
  }
  auto discard = [&] {
    if (::ftruncate(fd.fd, r.offset_bytes) != 0) {
      spdlog::warn("upload {}: cannot cut a refused chunk off", r.id);
    }
  };
  if (!io.ok() || too_long) {
    discard();
    ex.res.set_header("Connection", "close");
    if (too_long) {
      return ex.Error(
          413,
          http::code::kPayloadTooLarge,
          "the chunk runs past Upload-Length or the chunk limit",
          {{"remaining_bytes", remaining}, {"limit_bytes", max_chunk}});
    }
    return ex.StatusError(io);
  }
  if (!whole && checksum) {
    // A partial chunk cannot be verified: nothing of it is kept.
    discard();
    ex.res.set_header("Connection", "close");
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "the chunk ended early; nothing of it was kept");
  }
  if (whole && checksum && digest->Final() != checksum->digest) {
    discard();
    metrics_.CountUploadEvent("chunk_checksum_failed");
    return ex.Error(460,
                    http::code::kChecksumMismatch,
                    "the chunk's " + checksum->algorithm +
                        " does not match Upload-Checksum; it was discarded",
                    {{"scope", "chunk"}, {"algorithm", checksum->algorithm}});
  }
  if (options_.fsync_chunks && received > 0 && ::fdatasync(fd.fd) != 0) {
    discard();
    return ex.StatusError(
        IoError(std::string("fdatasync failed: ") + std::strerror(errno)));
  }
  const Time now = Now();
  if (running) {
    u->whole = std::move(running);
    u->hashed_bytes = r.offset_bytes + static_cast<int64_t>(received);
  }
  u->Update([&](UploadRecord& rec) {
    rec.offset_bytes += static_cast<int64_t>(received);
    rec.updated_at = now;
    rec.expires_at = now + Duration::FromSeconds(options_.upload_lifetime_s);
  });
  metrics_.AddUploadBytes(received);
  r = u->Snapshot();
  if (!whole) {
    // The connection broke; the bytes that did arrive are kept (tus: store
    // as much as possible), the client finds the offset with HEAD.
    PersistProgress(r);
    ex.res.set_header("Connection", "close");
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "the chunk ended early; " + std::to_string(received) +
                        " bytes were kept");
  }
  if (r.offset_bytes == r.length_bytes) {
    auto job = Finalize(*u);
    r = u->Snapshot();
    if (!job.ok()) {
      if (job.status().code() == StatusCode::kDataLoss) {
        return ex.Error(460,
                        http::code::kChecksumMismatch,
                        job.status().message(),
                        {{"scope", "upload"},
                         {"expected", r.sha256},
                         {"error", api::ParseStored(r.error_json)}});
      }
      ex.res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
      return ex.StatusError(job.status());
    }
  } else {
    PersistProgress(r);
  }
  SetUploadHeaders(ex.res, r);
  ex.res.status = 204;
}

void TusService::HandleDelete(http::Exchange& ex) {
  if (!CheckTusVersion(ex)) return;
  auto u = Resolve(ex, true);
  if (!u) return;
  std::unique_lock write(u->write, std::try_to_lock);
  if (!write.owns_lock()) {
    return ex.Error(423,
                    http::code::kUploadLocked,
                    "a request is writing to upload " + u->Snapshot().id);
  }
  const UploadRecord r = u->Snapshot();
  if (u->deleted) return NotFound(ex, r.id);
  if (r.state == UploadState::kComplete) {
    return ex.Error(
        409,
        http::code::kConflict,
        "upload " + r.id +
            " is complete and its bundle belongs to ingest job " +
            std::to_string(r.job ? r.job->value() : 0) +
            "; cancel the job instead",
        {{"job_id",
          r.job ? nlohmann::json(r.job->value()) : nlohmann::json(nullptr)}});
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  if (Status s = UploadStore(lease->db()).Delete(r.id); !s.ok()) {
    return ex.StatusError(s);
  }
  std::error_code ec;
  std::filesystem::remove(SpoolFile(r.id), ec);
  u->deleted = true;
  Forget(r.id);
  metrics_.CountUploadEvent("terminated");
  ex.res.status = 204;
}

void TusService::HandleGet(http::Exchange& ex) {
  auto u = Resolve(ex, false);
  if (!u) return;
  {
    std::unique_lock write(u->write, std::try_to_lock);
    if (write.owns_lock() && !u->deleted) {
      ExpireIfOverdue(*u, Now());
      const UploadRecord r = u->Snapshot();
      if (r.state == UploadState::kReceiving &&
          r.offset_bytes == r.length_bytes) {
        (void)Finalize(*u);
      }
    }
  }
  const UploadRecord r = u->Snapshot();
  std::optional<storage::JobRecord> job;
  if (r.job) {
    auto lease = pool_.Acquire();
    if (!lease.ok()) return ex.StatusError(lease.status());
    auto found = storage::JobStore(lease->db()).Find(*r.job);
    if (!found.ok()) return ex.StatusError(found.status());
    job = std::move(*found);
  }
  ex.Json(200,
          api::UploadJson(
              r, job, r.job ? runner_.LiveProgress(*r.job) : std::nullopt));
}

void TusService::HandleList(http::Exchange& ex) {
  const auto paging = http::QueryPaging(ex);
  if (!paging) return;
  storage::UploadFilter f;
  f.limit = paging->limit;
  f.offset = paging->offset;
  if (auto state = ex.Query("state")) {
    auto parsed = storage::ParseUploadState(*state);
    if (!parsed.ok()) {
      return ex.Error(400,
                      http::code::kInvalidArgument,
                      parsed.status().message(),
                      {{"parameter", "state"}});
    }
    f.state = *parsed;
  }
  if (auto sha = ex.Query("sha256")) {
    f.sha256 = Lower(*sha);
    if (!storage::IsSha256Hex(f.sha256)) {
      return ex.Error(400,
                      http::code::kInvalidArgument,
                      "sha256 must be 64 hex digits",
                      {{"parameter", "sha256"}});
    }
  }
  if (!ex.principal.is_admin() &&
      ex.principal.scope != auth::TokenScope::kAnalyst) {
    f.owner_token = ex.principal.token_key;
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto list = UploadStore(lease->db()).List(f);
  if (!list.ok()) return ex.StatusError(list.status());
  nlohmann::json items = nlohmann::json::array();
  storage::JobStore jobs(lease->db());
  for (UploadRecord& r : *list) {
    {
      std::lock_guard lock(registry_mu_);
      auto it = uploads_.find(r.id);
      if (it != uploads_.end()) r = it->second->Snapshot();
    }
    std::optional<storage::JobRecord> job;
    if (r.job) {
      auto found = jobs.Find(*r.job);
      if (found.ok()) job = std::move(*found);
    }
    items.push_back(api::UploadJson(r, job, std::nullopt));
  }
  ex.Json(200, {{"uploads", items}, {"limit", f.limit}, {"offset", f.offset}});
}

void TusService::AddRoutes(http::HttpServer& server) {
  using auth::TokenScope;
  const auth::ScopeSet writers{TokenScope::kUpload};
  const auth::ScopeSet readers{TokenScope::kUpload, TokenScope::kAnalyst};
  const std::string base = "/api/v1/uploads";
  const std::string one = base + "/{id}";
  server.Add({"OPTIONS",
              base,
              auth::ScopeSet::Any(),
              [this](http::Exchange& ex) { HandleOptions(ex); },
              nullptr});
  // Creation carries no JSON: a body is refused by the handler itself.
  http::Route create{"POST",
                     base,
                     writers,
                     [this](http::Exchange& ex) { HandleCreate(ex); },
                     nullptr};
  create.json_body = false;
  server.Add(std::move(create));
  server.Add({"GET",
              base,
              readers,
              [this](http::Exchange& ex) { HandleList(ex); },
              nullptr});
  server.Add({"HEAD",
              one,
              readers,
              [this](http::Exchange& ex) { HandleHead(ex); },
              nullptr});
  server.Add({"GET",
              one,
              readers,
              [this](http::Exchange& ex) { HandleGet(ex); },
              nullptr});
  server.Add({"PATCH",
              one,
              writers,
              nullptr,
              [this](http::Exchange& ex, const httplib::ContentReader& c) {
                HandlePatch(ex, c);
              }});
  server.Add({"DELETE",
              one,
              writers,
              [this](http::Exchange& ex) { HandleDelete(ex); },
              nullptr});
}

}  // namespace rfs::server::tus
