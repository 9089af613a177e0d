#ifndef RFS_SERVER_TUS_TUS_SERVICE_H_
#define RFS_SERVER_TUS_TUS_SERVICE_H_

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "core/status.h"
#include "server/db_pool.h"
#include "server/http/http_server.h"
#include "server/http/metrics.h"
#include "server/jobs/job_runner.h"
#include "server/periodic_task.h"
#include "storage/upload_store.h"

namespace rfs::server::tus {

struct TusOptions {
  // Largest Upload-Length accepted (413 above; announced as Tus-Max-Size).
  uint64_t max_upload_bytes = 64ull << 30;
  // Largest PATCH body (413 above).
  uint64_t max_chunk_bytes = 64ull << 20;
  // An upload expires this long after its last accepted chunk (or its
  // creation): later requests get 410 and its bytes are deleted.
  double upload_lifetime_s = 24 * 3600;
  // fdatasync the spool file before a PATCH is acknowledged, so that an
  // acknowledged offset survives a power loss. Off only for benchmarks.
  bool fsync_chunks = true;
  // How often overdue uploads are looked for.
  double sweep_interval_s = 30;
  int ingest_max_attempts = 3;
};

// Parsed Upload-Metadata: "key base64value,key2 base64value2".
// nullopt for a malformed header (bad base64, empty or repeated key).
std::optional<std::map<std::string, std::string>> ParseUploadMetadata(
    std::string_view header);

// The tus 1.0.0 resumable upload protocol under /api/v1/uploads: core,
// creation, checksum (sha1, sha256), termination and expiration, plus JSON
// views of uploads (GET). Bytes go to DATA/spool/uploads/<id>.part; a
// finished upload is checked against its declared SHA-256 and becomes an
// ingest job. docs/api.md describes the statuses and the durability rules.
// Thread-safe.
class TusService {
 public:
  // `runner` (for live job progress and to wake workers) must outlive this.
  TusService(DbPool& pool,
             http::Metrics& metrics,
             jobs::JobRunner& runner,
             TusOptions options);
  ~TusService();

  // At startup, before serving: every receiving upload's spool file is cut
  // back to the offset persisted for it (bytes past it were never
  // acknowledged as synced), uploads whose bytes are all there are finished,
  // and overdue ones expire.
  Status Recover();

  void AddRoutes(http::HttpServer& server);

  // Expires receiving uploads past their expiry; returns how many.
  StatusOr<int> Sweep();
  void StartSweeper();
  void StopSweeper();

  const TusOptions& options() const { return options_; }

 private:
  struct Upload;
  std::shared_ptr<Upload> Lookup(const std::string& id, Status* error);
  void Forget(const std::string& id);
  std::filesystem::path SpoolFile(const std::string& id) const;

  void HandleOptions(http::Exchange& ex);
  void HandleCreate(http::Exchange& ex);
  void HandleHead(http::Exchange& ex);
  void HandlePatch(http::Exchange& ex, const httplib::ContentReader& content);
  // The steps of a PATCH. Each answers the request itself when it returns
  // false; `refuse_after` reads the body away before an early answer.
  struct PatchRequest;
  struct ChunkWrite;
  bool ParsePatch(http::Exchange& ex,
                  const std::function<void()>& refuse_after,
                  PatchRequest& p);
  // With `write` held: the upload is there, receiving and at p's offset.
  bool AdmitPatch(http::Exchange& ex,
                  Upload& u,
                  const PatchRequest& p,
                  const std::function<void()>& refuse_after,
                  storage::UploadRecord& r);
  void ReceiveChunk(int fd,
                    Upload& u,
                    const storage::UploadRecord& r,
                    const PatchRequest& p,
                    const httplib::ContentReader& content,
                    ChunkWrite& w);
  bool CheckChunk(http::Exchange& ex,
                  int fd,
                  const storage::UploadRecord& r,
                  const PatchRequest& p,
                  ChunkWrite& w);
  void CommitChunk(http::Exchange& ex, Upload& u, ChunkWrite& w);
  void HandleDelete(http::Exchange& ex);
  void HandleGet(http::Exchange& ex);
  void HandleList(http::Exchange& ex);

  // Resolves {id} for the request: the upload when it exists and the token
  // may see it, otherwise writes the error (404, 410) and returns null.
  std::shared_ptr<Upload> Resolve(http::Exchange& ex, bool write);
  // Receiving and past its expiry: marks it expired (caller holds `write`).
  bool ExpireIfOverdue(Upload& u, Time now);
  // All bytes are in: checks the whole file's SHA-256 and makes the ingest
  // job (caller holds `write`). Ok with the job, or the error to answer.
  StatusOr<JobId> Finalize(Upload& u);
  // Best-effort write of the acknowledged offset and expiry.
  void PersistProgress(const storage::UploadRecord& r);
  void SetUploadHeaders(httplib::Response& res, const storage::UploadRecord& r);

  DbPool& pool_;
  http::Metrics& metrics_;
  jobs::JobRunner& runner_;
  const TusOptions options_;

  std::mutex registry_mu_;
  std::map<std::string, std::shared_ptr<Upload>> uploads_;

  // A connection with a short busy timeout for progress writes, which are
  // skipped (and done with the next chunk) while an ingest holds the lock.
  std::mutex progress_mu_;
  std::optional<storage::Database> progress_db_;

  PeriodicTask sweeper_;
};

}  // namespace rfs::server::tus

#endif  // RFS_SERVER_TUS_TUS_SERVICE_H_
