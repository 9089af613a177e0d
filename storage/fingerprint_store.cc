#include "storage/fingerprint_store.h"

#include <string>
#include <utility>

namespace rfs::storage {
namespace {

constexpr std::string_view kSelect =
    "SELECT m.key, s.survey_id, m.run, m.name, m.frame, m.state, m.job, "
    "m.options_json, m.summary_json, m.site_count, m.ap_count, m.version, "
    "m.created_at_ns, m.finished_at_ns FROM fingerprint_maps m JOIN surveys "
    "s ON s.key = m.survey";

StatusOr<FingerprintMapRecord> ReadMap(const Statement& s) {
  FingerprintMapRecord r;
  r.id = s.ColumnInt64(0);
  r.survey_id = SurveyId(std::string(s.ColumnText(1)));
  if (!s.ColumnIsNull(2)) r.run = RunId(s.ColumnInt64(2));
  r.name = std::string(s.ColumnText(3));
  r.frame = std::string(s.ColumnText(4));
  RFS_ASSIGN_OR_RETURN(r.state, ParseJobState(s.ColumnText(5)));
  if (!s.ColumnIsNull(6)) r.job = JobId(s.ColumnInt64(6));
  r.options_json = std::string(s.ColumnText(7));
  r.summary_json = std::string(s.ColumnText(8));
  r.site_count = s.ColumnInt64(9);
  r.ap_count = s.ColumnInt64(10);
  r.version = s.ColumnInt64(11);
  r.created_at = Time::FromNs(s.ColumnInt64(12));
  if (!s.ColumnIsNull(13)) r.finished_at = Time::FromNs(s.ColumnInt64(13));
  return r;
}

Status ExpectChanged(Database& db, int64_t id) {
  if (db.Changes() == 0) {
    return NotFoundError("no fingerprint map " + std::to_string(id));
  }
  return Status::Ok();
}

}  // namespace

StatusOr<int64_t> FingerprintStore::Insert(const NewFingerprintMap& map,
                                           Time now) {
  if (map.name.empty() || map.name.size() > 200) {
    return InvalidArgumentError("must have 1 to 200 characters", "name");
  }
  if (map.frame != "map" && map.frame != "building") {
    return InvalidArgumentError("must be map or building", "frame");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement survey,
      db_.Prepare("SELECT key FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(survey.Bind(1, map.survey_id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, survey.Step());
  if (!found) return NotFoundError("no survey '" + map.survey_id.value() + "'");
  const int64_t survey_key = survey.ColumnInt64(0);
  if (map.run) {
    RFS_ASSIGN_OR_RETURN(
        Statement run,
        db_.Prepare("SELECT 1 FROM runs WHERE key = ? AND survey = ?"));
    RFS_RETURN_IF_ERROR(run.BindAll(map.run->value(), survey_key));
    RFS_ASSIGN_OR_RETURN(const bool has_run, run.Step());
    if (!has_run) {
      return NotFoundError("no run " + std::to_string(map.run->value()) +
                           " of survey '" + map.survey_id.value() + "'");
    }
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO fingerprint_maps (survey, run, name, frame, "
                  "state, job, options_json, created_at_ns) VALUES (?, ?, ?, "
                  "?, 'queued', ?, ?, ?) RETURNING key"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, survey_key));
  RFS_RETURN_IF_ERROR(map.run ? stmt.Bind(2, map.run->value())
                              : stmt.BindNull(2));
  RFS_RETURN_IF_ERROR(stmt.Bind(3, map.name));
  RFS_RETURN_IF_ERROR(stmt.Bind(4, map.frame));
  RFS_RETURN_IF_ERROR(map.job ? stmt.Bind(5, map.job->value())
                              : stmt.BindNull(5));
  RFS_RETURN_IF_ERROR(stmt.Bind(6, map.options_json));
  RFS_RETURN_IF_ERROR(stmt.Bind(7, now.ns()));
  return stmt.RunReturningInt64();
}

StatusOr<std::optional<FingerprintMapRecord>> FingerprintStore::Find(
    int64_t id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare(std::string(kSelect) + " WHERE m.key = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<FingerprintMapRecord>();
  RFS_ASSIGN_OR_RETURN(FingerprintMapRecord r, ReadMap(stmt));
  return std::optional<FingerprintMapRecord>(std::move(r));
}

StatusOr<std::vector<FingerprintMapRecord>> FingerprintStore::List(
    std::optional<JobState> state) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare(std::string(kSelect) +
                                   (state ? " WHERE m.state = ? ORDER BY m.key"
                                          : " ORDER BY m.key")));
  if (state) RFS_RETURN_IF_ERROR(stmt.Bind(1, JobStateName(*state)));
  std::vector<FingerprintMapRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(FingerprintMapRecord r, ReadMap(stmt));
    out.push_back(std::move(r));
  }
  return out;
}

Status FingerprintStore::SetJob(int64_t id, JobId job) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE fingerprint_maps SET job = ? WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(job.value(), id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(db_, id);
}

Status FingerprintStore::SetState(int64_t id, JobState state) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE fingerprint_maps SET state = ? WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(JobStateName(state), id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(db_, id);
}

Status FingerprintStore::SaveContent(int64_t id,
                                     const FingerprintMapContent& content,
                                     Time now) {
  if (content.cbor.empty()) {
    return InvalidArgumentError("must not be empty", "cbor");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare(
          "UPDATE fingerprint_maps SET map_cbor = ?, site_count = ?, "
          "ap_count = ?, summary_json = ?, state = 'done', "
          "finished_at_ns = ?, version = (SELECT coalesce(max(version), "
          "0) + 1 FROM fingerprint_maps) WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindBlobNoCopy(1, content.cbor));
  RFS_RETURN_IF_ERROR(stmt.Bind(2, content.site_count));
  RFS_RETURN_IF_ERROR(stmt.Bind(3, content.ap_count));
  RFS_RETURN_IF_ERROR(stmt.Bind(4, content.summary_json));
  RFS_RETURN_IF_ERROR(stmt.Bind(5, now.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(6, id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(db_, id);
}

StatusOr<std::optional<std::string>> FingerprintStore::LoadCbor(int64_t id) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT map_cbor FROM fingerprint_maps WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return NotFoundError("no fingerprint map " + std::to_string(id));
  if (stmt.ColumnIsNull(0)) return std::optional<std::string>();
  return std::optional<std::string>(std::string(stmt.ColumnBlob(0)));
}

StatusOr<std::pair<int64_t, int64_t>> FingerprintStore::ChangeToken() {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT coalesce(max(version), 0), count(*) FROM "
                  "fingerprint_maps WHERE state = 'done'"));
  RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  if (!row) return std::pair<int64_t, int64_t>(0, 0);
  return std::pair<int64_t, int64_t>(stmt.ColumnInt64(0), stmt.ColumnInt64(1));
}

}  // namespace rfs::storage
