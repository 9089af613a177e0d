#ifndef RFS_SERVER_JOBS_INGEST_JOB_H_
#define RFS_SERVER_JOBS_INGEST_JOB_H_

#include <filesystem>
#include <string>

#include "ingest/bundle_reader.h"
#include "server/jobs/job_runner.h"

namespace rfs::server::jobs {

inline constexpr const char* kIngestKind = "ingest";

struct IngestJobOptions {
  ingest::BundleLimits limits;
  int max_attempts = 3;
};

// The "ingest" job kind: stores an uploaded bundle with
// rfs::ingest::IngestBundle. Params:
//   {"upload_id": "...", "bundle": "spool/uploads/<id>.part" (relative to the
//    data directory), "sha256": "<hex of the whole bundle>"}
// Result: {"survey_id", "already_present", "bundle_sha256", "bundle_bytes",
// "frames", "wifi_scans", "duration_s"}. An invalid bundle fails with code
// "invalid_bundle" and the validation problems in details; the same survey
// id with other content fails with "conflict". Cancellation (and shutdown)
// is honoured at every image the ingest stores: the transaction then rolls
// back and the images it added are removed. The bundle file is deleted once
// the job is done, failed or cancelled. One ingest runs at a time (it holds
// SQLite's write lock while it reads the bundle).
JobKind MakeIngestJobKind(const std::filesystem::path& data_dir,
                          const IngestJobOptions& options);

// Where an upload's bytes are spooled, relative to the data directory.
std::filesystem::path UploadSpoolPath(const std::string& upload_id);

}  // namespace rfs::server::jobs

#endif  // RFS_SERVER_JOBS_INGEST_JOB_H_
