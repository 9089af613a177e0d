#ifndef RFS_SERVER_UPLOAD_UPLOAD_CLIENT_H_
#define RFS_SERVER_UPLOAD_UPLOAD_CLIENT_H_

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "core/status.h"

namespace rfs::server::upload {

// Where an upload is, for a progress display.
struct UploadProgress {
  std::string phase;  // "hashing", "uploading", "retrying", "ingesting"
  uint64_t acknowledged_bytes = 0;  // The server's offset.
  uint64_t total_bytes = 0;
  double rate_bytes_per_s = 0;  // Acknowledged bytes over this session.
  double eta_s = -1;            // -1 when unknown.
  std::string note;             // The last problem, when retrying.
};

struct UploadClientOptions {
  std::string server_url;  // "http://host:port" or "https://host:port".
  std::string token;       // A bearer token with the upload scope.
  // Bytes per PATCH. After a failed chunk the next one is half as long
  // (down to min_chunk_bytes) and after two good ones twice as long again
  // (up to chunk_bytes), so that a link that drops every few megabytes still
  // gets whole chunks through.
  uint64_t chunk_bytes = 8ull << 20;
  uint64_t min_chunk_bytes = 256ull << 10;
  // Waits between retries: initial, doubling per failure, at most max.
  double initial_backoff_s = 0.2;
  double max_backoff_s = 10;
  // Gives up (unavailable) when no request has succeeded for this long.
  double give_up_after_s = 300;
  double connect_timeout_s = 10;
  // Per socket read or write; the last PATCH waits for the server to check
  // the whole bundle's SHA-256, so keep it generous.
  double io_timeout_s = 120;
  // Wait until the server reports the survey ingested (or the ingest failed).
  bool wait_for_ingest = true;
  double poll_interval_s = 0.5;
  // Give up waiting for the ingest after this long; 0 waits for ever.
  double ingest_timeout_s = 0;
  // For https: a CA bundle to trust (a private CA or a self-signed server),
  // or no verification at all.
  std::string ca_cert_file;
  bool verify_tls = true;
  // Called after every acknowledged chunk and every retry.
  std::function<void(const UploadProgress&)> on_progress;
};

struct UploadResult {
  // Ok when the bundle was uploaded and (with wait_for_ingest) ingested.
  // kInvalidArgument when the server refused the bundle or a request
  // (bad bundle, too large, a token without the upload scope: the message
  // says which); kAlreadyExists when the survey id is taken by another
  // bundle; kDataLoss when the bundle changed while it was uploaded;
  // kFailedPrecondition when the token was refused; kCancelled when an
  // operator cancelled the ingest.
  Status status;
  // The server could not be reached for give_up_after_s (status is then
  // kFailedPrecondition too).
  bool unavailable = false;
  std::string upload_url;
  std::string upload_id;
  std::optional<int64_t> job_id;
  std::string survey_id;
  bool already_present = false;  // The server had this survey already.
  bool resumed = false;          // An earlier unfinished upload was continued.
  uint64_t length_bytes = 0;
  uint64_t sent_bytes = 0;    // Including chunks sent again.
  double upload_seconds = 0;  // From the first byte to the last one acked.
  int failures = 0;           // Requests that failed and were retried.
  int restarts = 0;           // Uploads started over from byte 0.
};

// Uploads a survey bundle to rfsurvey serve with the tus protocol (creation
// + checksum): SHA-256 of the bundle first, then chunks with a per-chunk
// Upload-Checksum; after any failure (connection cut, timeout, server
// restart, 409, 423, 5xx) it asks the server for the offset again (HEAD) and
// goes on from there, with bounded exponential backoff. An unfinished upload
// of the same bundle by the same token is found and continued. An upload the
// server lost (expired, deleted) starts over. Blocks until done; the
// calling thread does the work.
UploadResult UploadBundle(const std::filesystem::path& bundle,
                          const UploadClientOptions& options);

}  // namespace rfs::server::upload

#endif  // RFS_SERVER_UPLOAD_UPLOAD_CLIENT_H_
