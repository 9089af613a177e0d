// The tus 1.0 routes: creation, HEAD, PATCH (checksum extension),
// termination, and the upload listings.
#include <fcntl.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "core/encoding.h"
#include "core/text.h"
#include "core/time.h"
#include "server/api/render.h"
#include "server/http/params.h"
#include "server/tus/internal/tus_internal.h"
#include "server/tus/tus_service.h"
#include "storage/sha256.h"

namespace rfs::server::tus {

using internal::Checksum;
using internal::Digest;
using internal::FdCloser;
using internal::kTusVersion;
using internal::kWriteBuffer;
using internal::Lower;
using internal::PWriteAll;
using storage::UploadRecord;
using storage::UploadState;
using storage::UploadStore;

namespace {

bool CanSee(const auth::Principal& who, const UploadRecord& r, bool write) {
  if (who.is_admin()) return true;
  if (r.owner_token && *r.owner_token == who.token_key) return true;
  return !write && who.scope == auth::TokenScope::kAnalyst;
}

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

// A creation request's Upload-Length, checked: 400 without one, 413 above
// the server's limit; nullopt once the error is answered.
std::optional<int64_t> ReadUploadLength(http::Exchange& ex,
                                        uint64_t max_upload_bytes) {
  if (ex.req.has_header("Upload-Defer-Length")) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Defer-Length is not supported: declare Upload-Length",
             {{"header", "Upload-Defer-Length"}});
    return std::nullopt;
  }
  const auto length =
      ParseNonNegative(ex.req.get_header_value("Upload-Length"));
  if (!length || *length < 1) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Length must be a positive integer",
             {{"header", "Upload-Length"}});
    return std::nullopt;
  }
  if (static_cast<uint64_t>(*length) > max_upload_bytes) {
    ex.Error(413,
             http::code::kPayloadTooLarge,
             "Upload-Length " + std::to_string(*length) +
                 " is more than the server accepts",
             {{"limit_bytes", max_upload_bytes}});
    return std::nullopt;
  }
  return length;
}

// 400 unless the metadata carries a filename and the bundle's SHA-256, all
// in UTF-8.
bool CheckUploadMetadata(http::Exchange& ex,
                         const std::map<std::string, std::string>& metadata) {
  for (const char* key : {"filename", "sha256"}) {
    if (!metadata.contains(key) || metadata.at(key).empty()) {
      ex.Error(400,
               http::code::kInvalidArgument,
               std::string("Upload-Metadata must carry '") + key + "'",
               {{"header", "Upload-Metadata"}, {"key", key}});
      return false;
    }
  }
  // Stored text is UTF-8 by construction: listings print it as JSON.
  for (const auto& [key, value] : metadata) {
    if (!IsValidUtf8(value)) {
      ex.Error(400,
               http::code::kInvalidArgument,
               "the Upload-Metadata value of '" + EscapeBytes(key) +
                   "' is not UTF-8: '" + EscapeBytes(value) + "'",
               {{"header", "Upload-Metadata"}, {"key", EscapeBytes(key)}});
      return false;
    }
  }
  if (!storage::IsSha256Hex(Lower(metadata.at("sha256")))) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "the 'sha256' metadata must be 64 hex digits (the SHA-256 of "
             "the whole bundle)",
             {{"header", "Upload-Metadata"}, {"key", "sha256"}});
    return false;
  }
  return true;
}

// What a creation request declares.
struct CreateRequest {
  int64_t length_bytes = 0;
  std::string raw_metadata;
  std::map<std::string, std::string> metadata;
};

// A creation request's headers and body, checked; nullopt once the error
// is answered.
std::optional<CreateRequest> ReadCreateRequest(http::Exchange& ex,
                                               uint64_t max_upload_bytes) {
  const std::optional<int64_t> length = ReadUploadLength(ex, max_upload_bytes);
  if (!length) return std::nullopt;
  CreateRequest out;
  out.length_bytes = *length;
  out.raw_metadata = ex.req.get_header_value("Upload-Metadata");
  auto metadata = ParseUploadMetadata(out.raw_metadata);
  if (!metadata) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Metadata is malformed: 'key base64value' pairs "
             "separated by commas",
             {{"header", "Upload-Metadata"}});
    return std::nullopt;
  }
  if (!CheckUploadMetadata(ex, *metadata)) return std::nullopt;
  if (!ex.body.empty()) {
    ex.Error(400,
             http::code::kInvalidArgument,
             "creation-with-upload is not supported: send the bytes with "
             "PATCH",
             {{"header", "Content-Length"}});
    return std::nullopt;
  }
  out.metadata = std::move(*metadata);
  return out;
}

UploadRecord NewUploadRecord(const std::string& id,
                             const CreateRequest& request,
                             const auth::Principal& owner,
                             Time now,
                             double lifetime_s) {
  UploadRecord r;
  r.id = id;
  r.length_bytes = request.length_bytes;
  r.sha256 = Lower(request.metadata.at("sha256"));
  r.filename = std::string(TruncateUtf8(request.metadata.at("filename"), 255));
  r.metadata = request.raw_metadata;
  r.owner_token = owner.token_key;
  r.created_at = now;
  r.updated_at = now;
  r.expires_at = now + Duration::FromSeconds(lifetime_s);
  return r;
}

// The upload's empty spool file; O_EXCL, so two uploads never share one.
Status CreateSpoolFile(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path(), ec);
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0) {
    return IoError(std::string("cannot create the spool file: ") +
                   std::strerror(errno));
  }
  ::close(fd);
  return Status::Ok();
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
  const std::optional<CreateRequest> request =
      ReadCreateRequest(ex, options_.max_upload_bytes);
  if (!request) return;
  auto id = RandomHex(16);
  if (!id.ok()) return ex.StatusError(id.status());
  const UploadRecord r = NewUploadRecord(
      *id, *request, ex.principal, Now(), options_.upload_lifetime_s);
  const auto path = SpoolFile(r.id);
  if (Status s = CreateSpoolFile(path); !s.ok()) return ex.StatusError(s);
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  if (Status s = UploadStore(lease->db()).Insert(r); !s.ok()) {
    std::error_code ec;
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

// A PATCH's headers, checked.
struct TusService::PatchRequest {
  uint64_t offset = 0;
  std::optional<Checksum> checksum;
  std::optional<uint64_t> length;  // Content-Length, when given.
};

// What arrived of a chunk, written to the spool file after the acknowledged
// offset.
struct TusService::ChunkWrite {
  bool whole = false;  // The body arrived to its end.
  bool too_long = false;
  uint64_t received = 0;
  Status io;
  std::optional<Digest> digest;     // Of the chunk, for Upload-Checksum.
  std::unique_ptr<Digest> running;  // Of the upload so far, in order.
};

namespace {

// Parses Upload-Checksum ("sha1 <base64>" or "sha256 <base64>"); writes the
// 400 itself.
std::optional<Checksum> ParseChecksum(http::Exchange& ex) {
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
    ex.Error(
        400,
        http::code::kInvalidArgument,
        c.md == nullptr
            ? "checksum algorithm '" + c.algorithm + "' is not supported"
            : "the Upload-Checksum digest is not base64 of " +
                  std::to_string(EVP_MD_size(c.md)) + " bytes",
        {{"header", "Upload-Checksum"}, {"supported", {"sha1", "sha256"}}});
    return std::nullopt;
  }
  c.digest = std::move(*digest);
  return c;
}

}  // namespace

bool TusService::ParsePatch(http::Exchange& ex,
                            const std::function<void()>& refuse_after,
                            PatchRequest& p) {
  const uint64_t max_chunk = options_.max_chunk_bytes;
  const std::string type = ex.req.get_header_value("Content-Type");
  if (type.substr(0, type.find(';')) != "application/offset+octet-stream") {
    refuse_after();
    ex.Error(415,
             http::code::kUnsupportedMediaType,
             "a PATCH body must be application/offset+octet-stream",
             {{"header", "Content-Type"}});
    return false;
  }
  const auto offset =
      ParseNonNegative(ex.req.get_header_value("Upload-Offset"));
  if (!offset) {
    refuse_after();
    ex.Error(400,
             http::code::kInvalidArgument,
             "Upload-Offset must be a non-negative integer",
             {{"header", "Upload-Offset"}});
    return false;
  }
  p.offset = *offset;
  if (ex.req.has_header("Upload-Checksum")) {
    p.checksum = ParseChecksum(ex);
    if (!p.checksum) {
      refuse_after();
      return false;
    }
  }
  p.length = http::ContentLength(ex.req);
  if (p.length && *p.length > max_chunk) {
    ex.res.set_header("Connection", "close");
    ex.Error(413,
             http::code::kPayloadTooLarge,
             "a chunk may have at most " + std::to_string(max_chunk) + " bytes",
             {{"limit_bytes", max_chunk}});
    return false;
  }
  return true;
}

bool TusService::AdmitPatch(http::Exchange& ex,
                            Upload& u,
                            const PatchRequest& p,
                            const std::function<void()>& refuse_after,
                            UploadRecord& r) {
  if (u.deleted) {
    refuse_after();
    NotFound(ex, u.Snapshot().id);
    return false;
  }
  ExpireIfOverdue(u, Now());
  r = u.Snapshot();
  if (AnswerGone(ex, r)) {
    refuse_after();
    return false;
  }
  if (r.state == UploadState::kComplete) {
    refuse_after();
    if (static_cast<int64_t>(p.offset) == r.length_bytes &&
        p.length.value_or(0) == 0) {
      SetUploadHeaders(ex.res, r);
      ex.res.status = 204;
      return false;
    }
    ex.res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
    ex.Error(409,
             http::code::kOffsetMismatch,
             "upload " + r.id + " is complete",
             {{"expected", r.offset_bytes}, {"got", p.offset}});
    return false;
  }
  if (static_cast<int64_t>(p.offset) != r.offset_bytes) {
    refuse_after();
    ex.res.set_header("Upload-Offset", std::to_string(r.offset_bytes));
    ex.Error(409,
             http::code::kOffsetMismatch,
             "Upload-Offset is " + std::to_string(p.offset) +
                 " but the upload is at " + std::to_string(r.offset_bytes),
             {{"expected", r.offset_bytes}, {"got", p.offset}});
    return false;
  }
  const uint64_t remaining =
      static_cast<uint64_t>(r.length_bytes - r.offset_bytes);
  if (p.length && *p.length > remaining) {
    refuse_after();
    ex.Error(413,
             http::code::kPayloadTooLarge,
             "the chunk runs past Upload-Length: " + std::to_string(remaining) +
                 " bytes remain",
             {{"remaining_bytes", remaining}});
    return false;
  }
  return true;
}

void TusService::ReceiveChunk(int fd,
                              Upload& u,
                              const UploadRecord& r,
                              const PatchRequest& p,
                              const httplib::ContentReader& content,
                              ChunkWrite& w) {
  const uint64_t max_chunk = options_.max_chunk_bytes;
  const uint64_t remaining =
      static_cast<uint64_t>(r.length_bytes - r.offset_bytes);
  if (p.checksum) w.digest.emplace(p.checksum->md);
  if (!u.whole && r.offset_bytes == 0) {
    u.whole = std::make_unique<Digest>(EVP_sha256());
    u.hashed_bytes = 0;
  }
  if (u.whole && u.hashed_bytes == r.offset_bytes) {
    w.running = std::make_unique<Digest>(*u.whole, 0);
  }
  // Per thread and kept: a fresh buffer per request costs a page fault per
  // 4 KiB of it.
  thread_local std::string buffer;
  buffer.clear();
  buffer.reserve(kWriteBuffer);
  const uint64_t start = static_cast<uint64_t>(r.offset_bytes);
  uint64_t flushed = 0;
  w.whole = content([&](const char* data, size_t n) {
    if (w.received + n > remaining || w.received + n > max_chunk) {
      w.too_long = true;
      return false;
    }
    if (w.digest) w.digest->Update(data, n);
    if (w.running) w.running->Update(data, n);
    buffer.append(data, n);
    w.received += n;
    if (buffer.size() >= kWriteBuffer) {
      w.io = PWriteAll(fd, buffer, start + flushed);
      if (!w.io.ok()) return false;
      if (options_.fsync_chunks) {
        ::sync_file_range(fd,
                          static_cast<off_t>(start + flushed),
                          static_cast<off_t>(buffer.size()),
                          SYNC_FILE_RANGE_WRITE);
      }
      flushed += buffer.size();
      buffer.clear();
    }
    return true;
  });
  if (w.io.ok() && !buffer.empty()) {
    w.io = PWriteAll(fd, buffer, start + flushed);
  }
}

// Whether the chunk may be kept; otherwise it is cut off the spool file and
// the error answered.
bool TusService::CheckChunk(http::Exchange& ex,
                            int fd,
                            const UploadRecord& r,
                            const PatchRequest& p,
                            ChunkWrite& w) {
  auto discard = [&] {
    if (::ftruncate(fd, r.offset_bytes) != 0) {
      spdlog::warn("upload {}: cannot cut a refused chunk off", r.id);
    }
  };
  if (!w.io.ok() || w.too_long) {
    discard();
    ex.res.set_header("Connection", "close");
    if (w.too_long) {
      ex.Error(413,
               http::code::kPayloadTooLarge,
               "the chunk runs past Upload-Length or the chunk limit",
               {{"remaining_bytes", r.length_bytes - r.offset_bytes},
                {"limit_bytes", options_.max_chunk_bytes}});
    } else {
      ex.StatusError(w.io);
    }
    return false;
  }
  if (!w.whole && p.checksum) {
    // A partial chunk cannot be verified: nothing of it is kept.
    discard();
    ex.res.set_header("Connection", "close");
    ex.Error(400,
             http::code::kInvalidArgument,
             "the chunk ended early; nothing of it was kept");
    return false;
  }
  if (w.whole && p.checksum && w.digest->Final() != p.checksum->digest) {
    discard();
    metrics_.CountUploadEvent("chunk_checksum_failed");
    ex.Error(460,
             http::code::kChecksumMismatch,
             "the chunk's " + p.checksum->algorithm +
                 " does not match Upload-Checksum; it was discarded",
             {{"scope", "chunk"}, {"algorithm", p.checksum->algorithm}});
    return false;
  }
  if (options_.fsync_chunks && w.received > 0 && ::fdatasync(fd) != 0) {
    discard();
    ex.StatusError(
        IoError(std::string("fdatasync failed: ") + std::strerror(errno)));
    return false;
  }
  return true;
}

// The kept chunk moves the acknowledged offset; the last one finishes the
// upload.
void TusService::CommitChunk(http::Exchange& ex, Upload& u, ChunkWrite& w) {
  const Time now = Now();
  const int64_t before = u.Snapshot().offset_bytes;
  if (w.running) {
    u.whole = std::move(w.running);
    u.hashed_bytes = before + static_cast<int64_t>(w.received);
  }
  u.Update([&](UploadRecord& rec) {
    rec.offset_bytes += static_cast<int64_t>(w.received);
    rec.updated_at = now;
    rec.expires_at = now + Duration::FromSeconds(options_.upload_lifetime_s);
  });
  metrics_.AddUploadBytes(w.received);
  UploadRecord r = u.Snapshot();
  if (!w.whole) {
    // The connection broke; the bytes that did arrive are kept (tus: store
    // as much as possible), the client finds the offset with HEAD.
    PersistProgress(r);
    ex.res.set_header("Connection", "close");
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "the chunk ended early; " + std::to_string(w.received) +
                        " bytes were kept");
  }
  if (r.offset_bytes == r.length_bytes) {
    auto job = Finalize(u);
    r = u.Snapshot();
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

void TusService::HandlePatch(http::Exchange& ex,
                             const httplib::ContentReader& content) {
  const std::function<void()> refuse_after = [&] {
    http::DiscardBody(ex.req, ex.res, content, options_.max_chunk_bytes);
  };
  if (!CheckTusVersion(ex)) return refuse_after();
  auto u = Resolve(ex, true);
  if (!u) return refuse_after();
  PatchRequest p;
  if (!ParsePatch(ex, refuse_after, p)) return;

  std::unique_lock write(u->write, std::try_to_lock);
  if (!write.owns_lock()) {
    refuse_after();
    return ex.Error(423,
                    http::code::kUploadLocked,
                    "another request is writing to upload " + u->Snapshot().id +
                        "; retry after it ends");
  }
  UploadRecord r;
  if (!AdmitPatch(ex, *u, p, refuse_after, r)) return;
  const auto path = SpoolFile(r.id);
  FdCloser fd{::open(path.c_str(), O_WRONLY | O_CREAT, 0600)};
  if (fd.fd < 0 || ::ftruncate(fd.fd, r.offset_bytes) != 0) {
    refuse_after();
    return ex.StatusError(IoError(std::string("cannot open the spool file: ") +
                                  std::strerror(errno)));
  }
  ChunkWrite w;
  ReceiveChunk(fd.fd, *u, r, p, content, w);
  if (!CheckChunk(ex, fd.fd, r, p, w)) return;
  CommitChunk(ex, *u, w);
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
  if (!http::QueryEnum(ex, "state", storage::ParseUploadState, f.state)) return;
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
