#include "server/api/api.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <map>
#include <set>

#include "core/time.h"
#include "core/version.h"
#include "server/api/render.h"
#include "server/http/params.h"
#include "server/runs/export.h"
#include "server/runs/run_job.h"
#include "server/runs/survey_inputs.h"
#include "storage/data_dir.h"
#include "storage/job_store.h"
#include "storage/run_store.h"
#include "storage/schema.h"
#include "storage/survey_store.h"

namespace rfs::server::api {
namespace {

using auth::TokenScope;
using storage::JobState;

// The row key of a survey: SurveyStore::CountStreams takes it.
StatusOr<std::optional<int64_t>> SurveyKey(storage::Database& db,
                                           const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(
      storage::Statement stmt,
      db.Prepare("SELECT key FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<int64_t>();
  return std::optional<int64_t>(stmt.ColumnInt64(0));
}

void SurveyNotFound(http::Exchange& ex, const std::string& id) {
  ex.Error(404, http::code::kNotFound, "no survey '" + id + "'");
}

std::optional<JobId> ParseJobId(http::Exchange& ex) {
  const auto id = ParseNonNegative(ex.PathParam(1));
  if (!id) {
    ex.Error(404, http::code::kNotFound, "no job '" + ex.PathParam(1) + "'");
    return std::nullopt;
  }
  return JobId(*id);
}

// Uploaders see only the jobs their own uploads made.
bool CanSeeJob(const auth::Principal& who, const storage::JobRecord& job) {
  if (who.is_admin() || who.scope == TokenScope::kAnalyst) return true;
  return job.owner_token && *job.owner_token == who.token_key;
}

void CollectLeaves(const nlohmann::json& v,
                   const std::string& prefix,
                   std::vector<std::pair<std::string, nlohmann::json>>& out) {
  if (v.is_object() && !v.empty()) {
    for (const auto& [key, child] : v.items()) {
      std::string escaped;
      for (char c : key) {
        if (c == '~') {
          escaped += "~0";
        } else if (c == '/') {
          escaped += "~1";
        } else {
          escaped += c;
        }
      }
      CollectLeaves(child, prefix + "/" + escaped, out);
    }
    return;
  }
  out.emplace_back(prefix, v);
}

}  // namespace

std::vector<std::pair<std::string, nlohmann::json>> Leaves(
    const nlohmann::json& value) {
  std::vector<std::pair<std::string, nlohmann::json>> out;
  CollectLeaves(value, "", out);
  return out;
}

Api::Api(DbPool& pool,
         jobs::JobRunner& runner,
         const slam::VariantCatalog& variants,
         http::Metrics& metrics,
         bool tls)
    : pool_(pool),
      runner_(runner),
      variants_(variants),
      metrics_(metrics),
      tls_(tls),
      started_(std::chrono::steady_clock::now()) {}

void Api::Health(http::Exchange& ex) {
  ex.Json(200,
          {{"status", "ok"},
           {"version", std::string(VersionString())},
           {"commit", std::string(GitCommit())},
           {"schema_version", storage::LatestSchemaVersion()},
           {"tls", tls_},
           {"uptime_s",
            std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                          started_)
                .count()}});
}

void Api::Healthz(http::Exchange& ex) { ex.Json(200, {{"status", "ok"}}); }

Status Api::CheckReady() {
  // The database: a connection from the pool answers a query that reads the
  // schema (a missing, locked-out or corrupt file fails here).
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  RFS_ASSIGN_OR_RETURN(const int version, storage::SchemaVersion(lease.db()));
  if (version != storage::LatestSchemaVersion()) {
    return FailedPreconditionError(
        "the database is at schema version " + std::to_string(version) +
        ", this build serves " +
        std::to_string(storage::LatestSchemaVersion()));
  }
  // The data directory: the frame store and the spool must be writable (a
  // file system remounted read-only, or gone, fails here).
  const storage::StoreLocation& store = pool_.location();
  for (const auto& dir : {store.ObjectsDir(), pool_.root() / "spool"}) {
    if (dir.empty()) continue;  // Objects in S3.
    if (::access(dir.c_str(), W_OK | X_OK) != 0) {
      return IoError(std::string("not writable: ") + std::strerror(errno),
                     dir.string());
    }
  }
  return Status::Ok();
}

void Api::Readyz(http::Exchange& ex) {
  if (Status s = CheckReady(); !s.ok()) {
    // The reason is the operator's: the log has it, the answer does not.
    spdlog::warn("/readyz: not ready: {}", s.ToString());
    ex.res.set_header("Retry-After", "1");
    return ex.Json(503, {{"status", "unavailable"}});
  }
  ex.Json(200, {{"status", "ready"}});
}

void Api::MetricsText(http::Exchange& ex) {
  ex.res.status = 200;
  ex.res.set_content(metrics_.Render(), "text/plain; version=0.0.4");
}

std::optional<int64_t> Api::DataVersion() {
  // SQLite's counter of other connections' commits; PostgreSQL has none
  // that cheap, so its lists are not cached.
  if (!pool_.location().embedded_db()) return std::nullopt;
  std::lock_guard lock(list_cache_.mu);
  if (!list_cache_.probe) {
    storage::OpenOptions o;
    o.create_if_missing = false;
    auto db = pool_.location().OpenDatabase(o);
    if (!db.ok()) return std::nullopt;
    list_cache_.probe.emplace(std::move(*db));
  }
  auto v = list_cache_.probe->QueryInt64("PRAGMA data_version");
  if (!v.ok()) return std::nullopt;
  return *v;
}

void Api::ListSurveys(http::Exchange& ex) {
  const auto paging = http::QueryPaging(ex);
  if (!paging) return;
  const std::pair<int, int> key{paging->limit, paging->offset};
  const std::optional<int64_t> version = DataVersion();
  if (version) {
    std::lock_guard lock(list_cache_.mu);
    auto it = list_cache_.pages.find(key);
    if (it != list_cache_.pages.end() && it->second.version == *version) {
      ex.res.status = 200;
      ex.res.set_content(it->second.body, "application/json");
      return;
    }
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  // One read transaction: the page and the total agree.
  auto tx = storage::Transaction::Begin(lease->db(),
                                        storage::Transaction::Mode::kDeferred);
  if (!tx.ok()) return ex.StatusError(tx.status());
  auto list = storage::SurveyStore(lease->db())
                  .ListSummaries(paging->limit, paging->offset);
  if (!list.ok()) return ex.StatusError(list.status());
  auto total = storage::SurveyStore(lease->db()).CountSurveys();
  if (!total.ok()) return ex.StatusError(total.status());
  (void)tx->Commit();
  std::string body = "{\"surveys\":[";
  body.reserve(512 * list->size() + 128);
  for (size_t i = 0; i < list->size(); ++i) {
    if (i > 0) body += ',';
    AppendSurveyJson(body, (*list)[i]);
  }
  const int64_t next = paging->offset + static_cast<int64_t>(list->size());
  body += "],\"total\":" + std::to_string(*total) +
          ",\"limit\":" + std::to_string(paging->limit) +
          ",\"offset\":" + std::to_string(paging->offset) +
          ",\"next_offset\":" +
          (next < *total ? std::to_string(next) : std::string("null")) + "}";
  if (version) {
    // Rendered after the version was read: it holds every commit before it.
    std::lock_guard lock(list_cache_.mu);
    if (list_cache_.pages.size() >= 256) list_cache_.pages.clear();
    list_cache_.pages[key] = {*version, body};
  }
  ex.res.status = 200;
  ex.res.set_content(std::move(body), "application/json");
}

void Api::GetSurvey(http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  if (!ValidateSurveyId(id).ok()) return SurveyNotFound(ex, id);
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto tx = storage::Transaction::Begin(lease->db(),
                                        storage::Transaction::Mode::kDeferred);
  if (!tx.ok()) return ex.StatusError(tx.status());
  storage::SurveyStore store(lease->db());
  auto survey = store.Find(SurveyId(id));
  if (!survey.ok()) return ex.StatusError(survey.status());
  if (!survey->has_value()) return SurveyNotFound(ex, id);
  auto key = SurveyKey(lease->db(), SurveyId(id));
  if (!key.ok()) return ex.StatusError(key.status());
  if (!key->has_value()) return SurveyNotFound(ex, id);
  auto counts = store.CountStreams(**key);
  if (!counts.ok()) return ex.StatusError(counts.status());
  (void)tx->Commit();
  nlohmann::json body = SurveyJson(**survey);
  body["streams"] = StreamsJson(*counts);
  body["manifest"] = ParseStored((*survey)->manifest_json);
  ex.Json(200, body);
}

void Api::DeleteSurvey(http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  if (!ValidateSurveyId(id).ok()) return SurveyNotFound(ex, id);
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  const Status deleted = storage::SurveyStore(lease->db()).Delete(SurveyId(id));
  if (deleted.code() == StatusCode::kNotFound) return SurveyNotFound(ex, id);
  if (!deleted.ok()) return ex.StatusError(deleted);
  ex.res.status = 204;
}

void Api::ListSurveyRuns(http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  if (!ValidateSurveyId(id).ok()) return SurveyNotFound(ex, id);
  const auto paging = http::QueryPaging(ex);
  if (!paging) return;
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto runs = storage::RunStore(lease->db())
                  .ListBySurvey(SurveyId(id), paging->limit, paging->offset);
  if (!runs.ok() && runs.status().code() == StatusCode::kNotFound) {
    return SurveyNotFound(ex, id);
  }
  if (!runs.ok()) return ex.StatusError(runs.status());
  nlohmann::json items = nlohmann::json::array();
  for (const auto& r : *runs) items.push_back(RunJson(r));
  ex.Json(200,
          {{"survey_id", id},
           {"runs", items},
           {"limit", paging->limit},
           {"offset", paging->offset}});
}

void Api::ListJobs(http::Exchange& ex) {
  const auto paging = http::QueryPaging(ex);
  if (!paging) return;
  storage::JobFilter f;
  f.limit = paging->limit;
  f.offset = paging->offset;
  if (!http::QueryEnum(ex, "state", storage::ParseJobState, f.state)) return;
  if (auto kind = ex.Query("kind")) f.kind = *kind;
  if (!ex.principal.is_admin() && ex.principal.scope != TokenScope::kAnalyst) {
    f.owner_token = ex.principal.token_key;
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::JobStore store(lease->db());
  auto list = store.List(f);
  if (!list.ok()) return ex.StatusError(list.status());
  auto total = store.Count(f);
  if (!total.ok()) return ex.StatusError(total.status());
  nlohmann::json items = nlohmann::json::array();
  for (const auto& j : *list) {
    items.push_back(JobJson(j, runner_.LiveProgress(j.id)));
  }
  ex.Json(200,
          {{"jobs", items},
           {"total", *total},
           {"limit", f.limit},
           {"offset", f.offset}});
}

void Api::GetJob(http::Exchange& ex) {
  const auto id = ParseJobId(ex);
  if (!id) return;
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto job = storage::JobStore(lease->db()).Find(*id);
  if (!job.ok()) return ex.StatusError(job.status());
  if (!job->has_value() || !CanSeeJob(ex.principal, **job)) {
    return ex.Error(
        404, http::code::kNotFound, "no job " + std::to_string(id->value()));
  }
  ex.Json(200, JobJson(**job, runner_.LiveProgress(*id)));
}

void Api::CancelJob(http::Exchange& ex) {
  const auto id = ParseJobId(ex);
  if (!id) return;
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::JobStore store(lease->db());
  auto outcome = store.RequestCancel(*id, Now());
  if (!outcome.ok() && outcome.status().code() == StatusCode::kNotFound) {
    return ex.Error(
        404, http::code::kNotFound, "no job " + std::to_string(id->value()));
  }
  if (!outcome.ok()) return ex.StatusError(outcome.status());
  if (*outcome == storage::JobStore::CancelOutcome::kRequested) {
    runner_.Cancel(*id);
  }
  auto job = store.Find(*id);
  if (!job.ok() || !job->has_value()) {
    return ex.StatusError(job.ok() ? InternalError("the job vanished")
                                   : job.status());
  }
  const nlohmann::json body = JobJson(**job, runner_.LiveProgress(*id));
  switch (*outcome) {
    case storage::JobStore::CancelOutcome::kCancelled:
      return ex.Json(200, body);
    case storage::JobStore::CancelOutcome::kRequested:
      return ex.Json(202, body);
    case storage::JobStore::CancelOutcome::kAlreadyDone:
      return ex.Error(409,
                      http::code::kConflict,
                      "job " + std::to_string(id->value()) + " is already " +
                          std::string(storage::JobStateName((*job)->state)),
                      {{"state", storage::JobStateName((*job)->state)}});
  }
}

void Api::CreateRun(http::Exchange& ex) {
  const nlohmann::json spec = nlohmann::json::parse(ex.body, nullptr, false);
  auto bad = [&](std::string message, std::string field) {
    ex.Error(
        400,
        http::code::kInvalidArgument,
        std::move(message),
        {{"field",
          field.empty() ? nlohmann::json(nullptr) : nlohmann::json(field)}});
  };
  if (spec.is_discarded() || !spec.is_object()) {
    return bad("the body must be a JSON object (a pipeline spec)", "");
  }
  static const std::set<std::string> kKeys = {
      "survey_id", "variant", "options", "seed"};
  for (const auto& [key, value] : spec.items()) {
    if (!kKeys.contains(key)) {
      return bad("unknown field '" + key +
                     "'; a spec has survey_id, variant, options, seed",
                 key);
    }
  }
  if (!spec.contains("survey_id") || !spec["survey_id"].is_string()) {
    return bad("'survey_id' must be a string", "survey_id");
  }
  if (!spec.contains("variant") || !spec["variant"].is_string()) {
    return bad("'variant' must be a string", "variant");
  }
  int64_t seed = 0;
  if (spec.contains("seed")) {
    if (!spec["seed"].is_number_integer() || spec["seed"].get<int64_t>() < 0) {
      return bad("'seed' must be a non-negative integer", "seed");
    }
    seed = spec["seed"].get<int64_t>();
  }
  nlohmann::json options = nlohmann::json::object();
  if (spec.contains("options")) {
    if (!spec["options"].is_object()) {
      return bad("'options' must be an object", "options");
    }
    options = spec["options"];
  }
  const std::string variant_name = spec["variant"].get<std::string>();
  const slam::Variant* variant = variants_.Find(variant_name);
  if (variant == nullptr) {
    return ex.Error(
        422,
        http::code::kUnknownVariant,
        "no pipeline variant '" + variant_name +
            "' is registered in this server",
        {{"variant", variant_name}, {"registered", VariantNames()}});
  }
  auto effective = runs::EffectiveOptions(*variant, options);
  if (!effective.ok()) {
    const std::string field = effective.status().context().empty()
                                  ? std::string("options")
                                  : "options." + effective.status().context();
    return bad(effective.status().message(), field);
  }
  const std::string survey_id = spec["survey_id"].get<std::string>();
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::Database& db = lease->db();
  auto enqueued = runs::EnqueueRun(db,
                                   *variant,
                                   SurveyId(survey_id),
                                   *effective,
                                   seed,
                                   ex.principal.token_key,
                                   Now());
  if (!enqueued.ok() && enqueued.status().code() == StatusCode::kNotFound) {
    return SurveyNotFound(ex, survey_id);
  }
  if (!enqueued.ok() &&
      enqueued.status().code() == StatusCode::kInvalidArgument) {
    return bad(enqueued.status().message(),
               "options." + enqueued.status().context());
  }
  if (!enqueued.ok()) return ex.StatusError(enqueued.status());
  const RunId* run_id = &enqueued->run;
  runner_.Notify();
  auto created = storage::RunStore(db).Find(*run_id);
  if (!created.ok() || !created->has_value()) {
    return ex.StatusError(created.ok() ? InternalError("the run vanished")
                                       : created.status());
  }
  ex.res.set_header("Location",
                    "/api/v1/runs/" + std::to_string(run_id->value()));
  ex.Json(201, RunJson(**created));
}

void Api::GetRun(http::Exchange& ex) {
  const auto id = ParseNonNegative(ex.PathParam(1));
  if (!id) {
    return ex.Error(
        404, http::code::kNotFound, "no run '" + ex.PathParam(1) + "'");
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto run = storage::RunStore(lease->db()).Find(RunId(*id));
  if (!run.ok()) return ex.StatusError(run.status());
  if (!run->has_value()) {
    return ex.Error(
        404, http::code::kNotFound, "no run " + std::to_string(*id));
  }
  nlohmann::json body = RunJson(**run);
  auto artifacts = storage::RunStore(lease->db()).Artifacts(RunId(*id));
  if (!artifacts.ok()) return ex.StatusError(artifacts.status());
  nlohmann::json items = nlohmann::json::array();
  for (const auto& a : *artifacts) {
    items.push_back(
        {{"name", a.name},
         {"media_type", a.media_type},
         {"size_bytes", a.size_bytes},
         {"url",
          "/api/v1/runs/" + std::to_string(*id) + "/artifacts/" + a.name}});
  }
  body["artifacts"] = std::move(items);
  if ((*run)->job) {
    auto job = storage::JobStore(lease->db()).Find(*(*run)->job);
    if (job.ok() && job->has_value()) {
      body["job"] = JobJson(**job, runner_.LiveProgress((*job)->id));
      // The job is the truth about progress until the run kinds write back.
      body["state"] = storage::JobStateName((*job)->state);
    }
  }
  ex.Json(200, body);
}

void Api::CompareRuns(http::Exchange& ex) {
  const std::optional<std::string> ids_text = ex.Query("ids");
  std::vector<int64_t> ids;
  if (ids_text) {
    size_t pos = 0;
    while (pos <= ids_text->size()) {
      size_t end = ids_text->find(',', pos);
      if (end == std::string::npos) end = ids_text->size();
      const auto id = ParseNonNegative(ids_text->substr(pos, end - pos));
      if (!id) {
        ids.clear();
        break;
      }
      ids.push_back(*id);
      pos = end + 1;
    }
  }
  if (ids.size() < 2 || ids.size() > 8) {
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "'ids' must list 2 to 8 run ids separated by commas",
                    {{"parameter", "ids"}});
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::RunStore store(lease->db());
  std::vector<storage::RunRecord> runs;
  nlohmann::json missing = nlohmann::json::array();
  for (int64_t id : ids) {
    auto run = store.Find(RunId(id));
    if (!run.ok()) return ex.StatusError(run.status());
    if (!run->has_value()) {
      missing.push_back(id);
    } else {
      runs.push_back(std::move(**run));
    }
  }
  if (!missing.empty()) {
    return ex.Error(404,
                    http::code::kNotFound,
                    "some runs do not exist",
                    {{"missing", missing}});
  }
  // Where the effective specs differ, option by option.
  std::map<std::string, std::vector<nlohmann::json>> by_path;
  for (size_t i = 0; i < runs.size(); ++i) {
    for (auto& [path, value] : Leaves(ParseStored(runs[i].spec_json))) {
      auto& values = by_path[path];
      values.resize(runs.size(), nullptr);
      values[i] = value;
    }
  }
  nlohmann::json differences = nlohmann::json::array();
  for (auto& [path, values] : by_path) {
    values.resize(runs.size(), nullptr);
    bool same = true;
    for (const auto& v : values) same = same && v == values.front();
    if (!same) differences.push_back({{"path", path}, {"values", values}});
  }
  nlohmann::json items = nlohmann::json::array();
  bool same_survey = true;
  for (const auto& r : runs) {
    items.push_back(RunJson(r));
    same_survey = same_survey && r.survey_id == runs.front().survey_id;
  }
  ex.Json(200,
          {{"runs", items},
           {"same_survey", same_survey},
           {"differences", differences}});
}

std::vector<std::string> Api::VariantNames() const {
  std::vector<std::string> out;
  for (const slam::Variant* v : variants_.All()) out.push_back(v->name);
  return out;
}

void Api::ListVariants(http::Exchange& ex) {
  nlohmann::json items = nlohmann::json::array();
  for (const slam::Variant* v : variants_.All()) {
    items.push_back(runs::VariantJson(*v));
  }
  ex.Json(200, {{"variants", std::move(items)}});
}

namespace {

// The ?format= of a trajectory download: tum (default), csv or json.
std::optional<std::string> TrajectoryFormatParam(http::Exchange& ex) {
  const std::string format = ex.Query("format").value_or("tum");
  if (format != "tum" && format != "csv" && format != "json") {
    ex.Error(400,
             http::code::kInvalidArgument,
             "'format' must be tum, csv or json",
             {{"parameter", "format"}});
    return std::nullopt;
  }
  return format;
}

void WriteTrajectory(http::Exchange& ex,
                     const std::vector<storage::RunPose>& poses,
                     const std::string& format,
                     const std::vector<std::string>& header,
                     nlohmann::json about) {
  if (format == "json") {
    nlohmann::json items = nlohmann::json::array();
    for (const auto& p : poses) {
      const Eigen::Vector3d& t = p.frame_T_base.translation();
      const Eigen::Vector3d x =
          p.frame_T_base.rotation() * Eigen::Vector3d::UnitX();
      items.push_back(
          {p.t.ns(), t.x(), t.y(), std::atan2(x.y(), x.x()), p.source});
    }
    about["columns"] = {"t_ns", "x_m", "y_m", "theta_rad", "source"};
    about["poses"] = std::move(items);
    return ex.Json(200, about);
  }
  const auto f = format == "csv" ? runs::TrajectoryFormat::kCsv
                                 : runs::TrajectoryFormat::kTum;
  ex.res.status = 200;
  ex.res.set_content(runs::FormatTrajectory(poses, f, header),
                     format == "csv" ? "text/csv" : "text/plain");
}

}  // namespace

void Api::GetRunTrajectory(http::Exchange& ex) {
  const auto id = ParseNonNegative(ex.PathParam(1));
  if (!id) {
    return ex.Error(
        404, http::code::kNotFound, "no run '" + ex.PathParam(1) + "'");
  }
  const auto format = TrajectoryFormatParam(ex);
  if (!format) return;
  auto frame = storage::ParsePoseFrame(ex.Query("frame").value_or("map"));
  if (!frame.ok()) {
    return ex.Error(400,
                    http::code::kInvalidArgument,
                    "'frame' must be map or building",
                    {{"parameter", "frame"}});
  }
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::RunStore store(lease->db());
  auto run = store.Find(RunId(*id));
  if (!run.ok()) return ex.StatusError(run.status());
  if (!run->has_value()) {
    return ex.Error(
        404, http::code::kNotFound, "no run " + std::to_string(*id));
  }
  auto poses = store.Poses(RunId(*id), *frame);
  if (!poses.ok()) return ex.StatusError(poses.status());
  if (poses->empty()) {
    return ex.Error(404,
                    http::code::kNotFound,
                    "run " + std::to_string(*id) +
                        " has no trajectory in the " +
                        std::string(storage::PoseFrameName(*frame)) + " frame" +
                        ((*run)->state == JobState::kDone
                             ? std::string()
                             : std::string(" (it is not done)")),
                    {{"state", storage::JobStateName((*run)->state)}});
  }
  const std::string frame_name(storage::PoseFrameName(*frame));
  WriteTrajectory(
      ex,
      *poses,
      *format,
      {"rfsurvey run " + std::to_string(*id) + ", variant " + (*run)->variant +
           ", survey " + (*run)->survey_id.value(),
       "frame: " + frame_name + " (map_T_base or building_T_base)"},
      {{"run_id", *id}, {"frame", frame_name}});
}

void Api::GetRunArtifact(http::Exchange& ex) {
  const auto id = ParseNonNegative(ex.PathParam(1));
  if (!id) {
    return ex.Error(
        404, http::code::kNotFound, "no run '" + ex.PathParam(1) + "'");
  }
  const std::string name = ex.PathParam(2);
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  auto artifact = storage::RunStore(lease->db()).FindArtifact(RunId(*id), name);
  if (!artifact.ok() && artifact.status().code() == StatusCode::kNotFound) {
    return ex.Error(
        404, http::code::kNotFound, "no run " + std::to_string(*id));
  }
  if (!artifact.ok()) return ex.StatusError(artifact.status());
  if (!artifact->has_value()) {
    return ex.Error(
        404,
        http::code::kNotFound,
        "run " + std::to_string(*id) + " has no artifact '" + name + "'",
        {{"artifact", name}});
  }
  ex.res.status = 200;
  ex.res.set_content(std::move((*artifact)->bytes), (*artifact)->media_type);
}

void Api::GetSurveyGroundTruth(http::Exchange& ex) {
  const std::string id = ex.PathParam(1);
  if (!ValidateSurveyId(id).ok()) return SurveyNotFound(ex, id);
  const auto format = TrajectoryFormatParam(ex);
  if (!format) return;
  auto lease = pool_.Acquire();
  if (!lease.ok()) return ex.StatusError(lease.status());
  storage::SurveyStore store(lease->db());
  auto survey = store.Find(SurveyId(id));
  if (!survey.ok()) return ex.StatusError(survey.status());
  if (!survey->has_value()) return SurveyNotFound(ex, id);
  std::vector<GroundTruthPose> gt;
  Status s = store.ForEach<streams::GroundTruth>(
      SurveyId(id), {}, [&gt](std::span<const GroundTruthPose> batch) {
        gt.insert(gt.end(), batch.begin(), batch.end());
        return Status::Ok();
      });
  if (!s.ok()) return ex.StatusError(s);
  if (gt.empty()) {
    return ex.Error(404,
                    http::code::kNotFound,
                    "survey '" + id + "' has no ground truth",
                    {{"survey_id", id}});
  }
  WriteTrajectory(ex,
                  runs::GroundTruthPoses(gt),
                  *format,
                  {"ground truth of survey " + id,
                   "frame: the manifest's groundtruth.frame (building for the "
                   "simulator)"},
                  {{"survey_id", id}, {"frame", "groundtruth"}});
}

void Api::AddRoutes(http::HttpServer& server) {
  const auth::ScopeSet any = auth::ScopeSet::Any();
  const auth::ScopeSet analyst{TokenScope::kAnalyst};
  const auth::ScopeSet admin{TokenScope::kAdmin};
  const auth::ScopeSet own_jobs{TokenScope::kUpload, TokenScope::kAnalyst};
  auto h = [this](void (Api::*f)(http::Exchange&)) {
    return [this, f](http::Exchange& ex) { (this->*f)(ex); };
  };
  server.Add({"GET", "/api/v1/health", any, h(&Api::Health), nullptr});
  for (auto [path, probe] : {std::pair{"/healthz", &Api::Healthz},
                             std::pair{"/readyz", &Api::Readyz}}) {
    http::Route route{"GET", path, {}, h(probe), nullptr};
    route.public_access = true;
    server.Add(std::move(route));
  }
  server.Add({"GET", "/metrics", analyst, h(&Api::MetricsText), nullptr});
  server.Add(
      {"GET", "/api/v1/surveys", analyst, h(&Api::ListSurveys), nullptr});
  server.Add(
      {"GET", "/api/v1/surveys/{id}", analyst, h(&Api::GetSurvey), nullptr});
  server.Add({"DELETE",
              "/api/v1/surveys/{id}",
              admin,
              h(&Api::DeleteSurvey),
              nullptr});
  server.Add({"GET",
              "/api/v1/surveys/{id}/runs",
              analyst,
              h(&Api::ListSurveyRuns),
              nullptr});
  server.Add({"GET", "/api/v1/jobs", own_jobs, h(&Api::ListJobs), nullptr});
  server.Add({"GET", "/api/v1/jobs/{id}", own_jobs, h(&Api::GetJob), nullptr});
  server.Add(
      {"DELETE", "/api/v1/jobs/{id}", analyst, h(&Api::CancelJob), nullptr});
  server.Add({"POST", "/api/v1/runs", analyst, h(&Api::CreateRun), nullptr});
  server.Add(
      {"GET", "/api/v1/runs/compare", analyst, h(&Api::CompareRuns), nullptr});
  server.Add({"GET", "/api/v1/runs/{id}", analyst, h(&Api::GetRun), nullptr});
  server.Add({"GET",
              "/api/v1/runs/{id}/trajectory",
              analyst,
              h(&Api::GetRunTrajectory),
              nullptr});
  server.Add({"GET",
              "/api/v1/runs/{id}/artifacts/{name}",
              analyst,
              h(&Api::GetRunArtifact),
              nullptr});
  server.Add(
      {"GET", "/api/v1/variants", analyst, h(&Api::ListVariants), nullptr});
  server.Add({"GET",
              "/api/v1/surveys/{id}/groundtruth",
              analyst,
              h(&Api::GetSurveyGroundTruth),
              nullptr});
}

}  // namespace rfs::server::api
