#include "server/api/render.h"

#include "core/time.h"
#include "server/http/json_text.h"

namespace rfs::server::api {
namespace {

nlohmann::json OptionalTime(const std::optional<Time>& t) {
  return t ? nlohmann::json(Rfc3339(*t)) : nlohmann::json(nullptr);
}

}  // namespace

nlohmann::json ParseStored(const std::string& text) {
  if (text.empty()) return nullptr;
  auto parsed = nlohmann::json::parse(text, nullptr, false);
  return parsed.is_discarded() ? nlohmann::json(nullptr) : parsed;
}

nlohmann::json JobJson(const storage::JobRecord& job,
                       const std::optional<jobs::JobRunner::Live>& live) {
  const bool running = job.state == storage::JobState::kRunning;
  return {{"id", job.id.value()},
          {"kind", job.kind},
          {"state", storage::JobStateName(job.state)},
          {"progress", running && live ? live->progress : job.progress},
          {"stage", running && live ? live->stage : job.stage},
          {"attempts", job.attempts},
          {"max_attempts", job.max_attempts},
          {"cancel_requested", job.cancel_requested},
          {"params", ParseStored(job.params_json)},
          {"result", ParseStored(job.result_json)},
          {"error", ParseStored(job.error_json)},
          {"created_at", Rfc3339(job.created_at)},
          {"started_at", OptionalTime(job.started_at)},
          {"finished_at", OptionalTime(job.finished_at)},
          {"heartbeat_at", OptionalTime(job.heartbeat_at)},
          {"url", "/api/v1/jobs/" + std::to_string(job.id.value())}};
}

void AppendSurveyJson(std::string& out, const storage::SurveyRecord& s) {
  using http::AppendJsonNumber;
  using http::AppendJsonString;
  auto key = [&out](std::string_view k) {
    out += out.back() == '{' ? "" : ",";
    AppendJsonString(out, k);
    out += ':';
  };
  auto integer = [&](std::string_view k, int64_t v) {
    key(k);
    out += std::to_string(v);
  };
  auto text = [&](std::string_view k, std::string_view v) {
    key(k);
    AppendJsonString(out, v);
  };
  out += '{';
  text("id", s.id.value());
  text("robot_id", s.robot_id);
  text("building", s.building);
  text("floor", s.floor);
  integer("start_time_ns", s.start_time.ns());
  integer("end_time_ns", s.end_time.ns());
  key("duration_s");
  AppendJsonNumber(out, s.duration_s);
  integer("frame_count", s.frame_count);
  integer("odometry_count", s.odometry_count);
  integer("wifi_scan_count", s.wifi_scan_count);
  integer("distinct_bssids", s.distinct_bssids);
  integer("landmark_count", s.landmark_count);
  integer("scan_count", s.scan_count);
  key("distance_m");
  AppendJsonNumber(out, s.distance_m);
  key("has_groundtruth");
  out += s.has_groundtruth ? "true" : "false";
  text("bundle_sha256", s.bundle_sha256);
  integer("bundle_bytes", s.bundle_bytes);
  text("ingested_at", Rfc3339(s.ingested_at));
  text("url", "/api/v1/surveys/" + s.id.value());
  out += '}';
}

nlohmann::json SurveyJson(const storage::SurveyRecord& s) {
  std::string text;
  AppendSurveyJson(text, s);
  return nlohmann::json::parse(text);
}

nlohmann::json StreamsJson(const storage::StreamCounts& c) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [table, rows] : c.rows) out[table] = rows;
  out["landmarks"] = c.landmarks;
  return out;
}

nlohmann::json RunJson(const storage::RunRecord& r) {
  return {{"id", r.id.value()},
          {"survey_id", r.survey_id.value()},
          {"variant", r.variant},
          {"spec", ParseStored(r.spec_json)},
          {"seed", r.seed},
          {"state", storage::JobStateName(r.state)},
          {"job_id", r.job ? nlohmann::json(r.job->value()) : nullptr},
          {"created_at", Rfc3339(r.created_at)},
          {"finished_at",
           r.finished_at ? nlohmann::json(Rfc3339(*r.finished_at)) : nullptr},
          {"source_run",
           r.source_run ? nlohmann::json(r.source_run->value()) : nullptr},
          {"code_version", r.code_version},
          {"summary", ParseStored(r.summary_json)},
          {"metrics", ParseStored(r.metrics_json)},
          {"url", "/api/v1/runs/" + std::to_string(r.id.value())}};
}

nlohmann::json UploadJson(const storage::UploadRecord& u,
                          const std::optional<storage::JobRecord>& job,
                          const std::optional<jobs::JobRunner::Live>& live) {
  std::string status{storage::UploadStateName(u.state)};
  nlohmann::json survey_id = nullptr;
  nlohmann::json error = ParseStored(u.error_json);
  if (u.state == storage::UploadState::kComplete && job) {
    switch (job->state) {
      case storage::JobState::kQueued:
        status = "queued";
        break;
      case storage::JobState::kRunning:
        status = "ingesting";
        break;
      case storage::JobState::kDone: {
        status = "ingested";
        const nlohmann::json result = ParseStored(job->result_json);
        if (result.is_object() && result.contains("survey_id")) {
          survey_id = result["survey_id"];
        }
        break;
      }
      case storage::JobState::kFailed:
        status = "failed";
        error = ParseStored(job->error_json);
        break;
      case storage::JobState::kCancelled:
        status = "cancelled";
        break;
    }
  }
  return {{"id", u.id},
          {"filename", u.filename},
          {"length", u.length_bytes},
          {"offset", u.offset_bytes},
          {"sha256", u.sha256},
          {"state", storage::UploadStateName(u.state)},
          {"status", status},
          {"survey_id", survey_id},
          {"error", error},
          {"created_at", Rfc3339(u.created_at)},
          {"expires_at",
           u.state == storage::UploadState::kReceiving
               ? nlohmann::json(Rfc3339(u.expires_at))
               : nlohmann::json(nullptr)},
          {"completed_at", OptionalTime(u.completed_at)},
          {"job", job ? JobJson(*job, live) : nlohmann::json(nullptr)},
          {"url", "/api/v1/uploads/" + u.id}};
}

}  // namespace rfs::server::api
