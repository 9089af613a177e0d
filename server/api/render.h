#ifndef RFS_SERVER_API_RENDER_H_
#define RFS_SERVER_API_RENDER_H_

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "core/status.h"
#include "server/jobs/job_runner.h"
#include "storage/job_store.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"
#include "storage/upload_store.h"

namespace rfs::server::api {

// The JSON shapes of the API's resources (docs/api.md and docs/openapi.yaml
// describe each field). Sensor times are integer nanoseconds (`*_ns`);
// server event times are RFC 3339 strings.

nlohmann::json JobJson(const storage::JobRecord& job,
                       const std::optional<jobs::JobRunner::Live>& live);

nlohmann::json SurveyJson(const storage::SurveyRecord& survey);
// The same object as SurveyJson, appended as text without building a JSON
// document (the survey list renders dozens per request).
void AppendSurveyJson(std::string& out, const storage::SurveyRecord& survey);

// Row counts by table name (the stream table decides the names), and the
// landmarks.
nlohmann::json StreamsJson(const storage::StreamCounts& counts);

nlohmann::json RunJson(const storage::RunRecord& run);

// The upload with its ingest job (when it has one): `status` folds the two
// into one word a client can wait on: receiving, queued, ingesting,
// ingested, failed, cancelled or expired.
nlohmann::json UploadJson(const storage::UploadRecord& upload,
                          const std::optional<storage::JobRecord>& job,
                          const std::optional<jobs::JobRunner::Live>& live);

// Parses a stored JSON column, or null when it is empty or malformed.
nlohmann::json ParseStored(const std::string& text);

}  // namespace rfs::server::api

#endif  // RFS_SERVER_API_RENDER_H_
