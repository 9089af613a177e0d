#ifndef RFS_STORAGE_UPLOAD_STORE_H_
#define RFS_STORAGE_UPLOAD_STORE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"

namespace rfs::storage {

// receiving -> complete (all bytes verified, an ingest job made) | failed
// (the whole-bundle checksum did not match) | expired (not finished in
// time). Terminated uploads are deleted, not kept in a state.
enum class UploadState { kReceiving, kComplete, kFailed, kExpired };

std::string_view UploadStateName(UploadState state);
StatusOr<UploadState> ParseUploadState(std::string_view name);

// One row of `uploads`: a resumable (tus) upload of a bundle. The bytes live
// in a spool file the server names after `id`; the row says how far they are
// known good.
struct UploadRecord {
  std::string id;  // 32 lower-case hex digits, chosen by the server.
  int64_t length_bytes = 0;
  // The offset last persisted: never past the bytes the server verified and
  // synced, but possibly behind them (it is written lazily).
  int64_t offset_bytes = 0;
  std::string sha256;    // Of the whole bundle, as the client declared it.
  std::string filename;  // From the client's metadata, for people.
  std::string metadata;  // The Upload-Metadata header, verbatim.
  UploadState state = UploadState::kReceiving;
  std::optional<int64_t> owner_token;
  std::optional<JobId> job;  // The ingest job, once complete.
  std::string error_json;    // Why it failed.
  Time created_at;
  Time updated_at;
  Time expires_at;
  std::optional<Time> completed_at;
  friend bool operator==(const UploadRecord&, const UploadRecord&) = default;
};

struct UploadFilter {
  std::optional<UploadState> state;
  std::string sha256;  // Empty: any.
  std::optional<int64_t> owner_token;
  int limit = 50;
  int offset = 0;
};

// Resumable uploads in a Database. Holds a reference to `db`, which must
// outlive the store; not thread-safe, like the Database. Calls may run
// inside a caller's transaction (MarkComplete with the job it creates).
class UploadStore {
 public:
  explicit UploadStore(Database& db) : db_(db) {}

  // kInvalidArgument for a malformed id or hash or a length < 1;
  // kAlreadyExists for a taken id.
  Status Insert(const UploadRecord& record);

  StatusOr<std::optional<UploadRecord>> Find(std::string_view id);
  // Newest first.
  StatusOr<std::vector<UploadRecord>> List(const UploadFilter& filter);

  // Persists progress of a receiving upload. kFailedPrecondition when it is
  // not receiving; kInvalidArgument for an offset outside 0..length.
  Status SaveProgress(std::string_view id,
                      int64_t offset_bytes,
                      Time expires_at,
                      Time now);
  // receiving -> complete with its ingest job; the offset becomes the
  // length. kFailedPrecondition when it is not receiving.
  Status MarkComplete(std::string_view id, JobId job, Time now);
  // receiving -> failed, with the reason.
  Status MarkFailed(std::string_view id, std::string_view error_json, Time now);
  // receiving -> expired.
  Status MarkExpired(std::string_view id, Time now);
  // Receiving uploads whose expiry is before `now`, oldest first.
  StatusOr<std::vector<UploadRecord>> ListExpired(Time now);
  // The upload made for this ingest job, if any.
  StatusOr<std::optional<UploadRecord>> FindByJob(JobId job);
  // Removes the row (termination). kNotFound when absent.
  Status Delete(std::string_view id);

 private:
  Status Transition(std::string_view id,
                    std::string_view sql_set,
                    std::string_view what,
                    Time now);
  // Ok when the last UPDATE changed the upload; otherwise kNotFound, or
  // kFailedPrecondition "upload <id> cannot <action>: it is <state>".
  Status CheckTransitioned(std::string_view id, std::string_view action);

  Database& db_;
};

// True for 32 lower-case hex digits (an upload id).
bool IsUploadId(std::string_view id);

}  // namespace rfs::storage

#endif  // RFS_STORAGE_UPLOAD_STORE_H_
