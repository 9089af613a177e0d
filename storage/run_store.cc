#include "storage/run_store.h"

#include <cmath>
#include <string>

namespace rfs::storage {
namespace {

constexpr std::string_view kSelect =
    "SELECT r.key, s.survey_id, r.variant, r.spec_json, r.seed, r.state, "
    "r.job, r.created_at_ns, r.source_run, r.code_version, r.summary_json, "
    "r.metrics_json, r.finished_at_ns FROM runs r JOIN surveys s ON s.key = "
    "r.survey";

StatusOr<RunRecord> ReadRun(const Statement& s) {
  RunRecord r;
  r.id = RunId(s.ColumnInt64(0));
  r.survey_id = SurveyId(std::string(s.ColumnText(1)));
  r.variant = std::string(s.ColumnText(2));
  r.spec_json = std::string(s.ColumnText(3));
  r.seed = s.ColumnInt64(4);
  RFS_ASSIGN_OR_RETURN(r.state, ParseJobState(s.ColumnText(5)));
  if (!s.ColumnIsNull(6)) r.job = JobId(s.ColumnInt64(6));
  r.created_at = Time::FromNs(s.ColumnInt64(7));
  if (!s.ColumnIsNull(8)) r.source_run = RunId(s.ColumnInt64(8));
  r.code_version = std::string(s.ColumnText(9));
  r.summary_json = std::string(s.ColumnText(10));
  r.metrics_json = std::string(s.ColumnText(11));
  if (!s.ColumnIsNull(12)) r.finished_at = Time::FromNs(s.ColumnInt64(12));
  return r;
}

Status ExpectRun(Database& db, RunId id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db.Prepare("SELECT 1 FROM runs WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return NotFoundError("no run " + std::to_string(id.value()));
  return Status::Ok();
}

Status CheckPoses(const std::vector<RunPose>& poses, std::string_view what) {
  for (size_t i = 0; i < poses.size(); ++i) {
    const Rigid3d& p = poses[i].frame_T_base;
    const std::string where = std::string(what) + "[" + std::to_string(i) + "]";
    if (!p.translation().allFinite() || !p.rotation().coeffs().allFinite()) {
      return InvalidArgumentError("pose is not finite", where);
    }
    if (i > 0 && poses[i].t <= poses[i - 1].t) {
      return InvalidArgumentError("time does not increase", where);
    }
  }
  return Status::Ok();
}

StatusOr<int64_t> SurveyKey(Database& db, const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db.Prepare("SELECT key FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return NotFoundError("no survey '" + id.value() + "'");
  return stmt.ColumnInt64(0);
}

}  // namespace

std::string_view PoseFrameName(PoseFrame frame) {
  return frame == PoseFrame::kMap ? "map" : "building";
}

StatusOr<PoseFrame> ParsePoseFrame(std::string_view name) {
  if (name == "map") return PoseFrame::kMap;
  if (name == "building") return PoseFrame::kBuilding;
  return InvalidArgumentError("unknown frame '" + std::string(name) +
                              "' (map or building)");
}

StatusOr<RunId> RunStore::Insert(const NewRun& run, Time now) {
  if (run.variant.empty()) {
    return InvalidArgumentError("must not be empty", "variant");
  }
  if (run.spec_json.empty()) {
    return InvalidArgumentError("must not be empty", "spec_json");
  }
  RFS_ASSIGN_OR_RETURN(const int64_t survey, SurveyKey(db_, run.survey_id));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO runs (survey, variant, spec_json, seed, state, "
                  "job, created_at_ns, source_run) VALUES (?, ?, ?, ?, "
                  "'queued', ?, ?, ?) RETURNING key"));
  RFS_RETURN_IF_ERROR(
      stmt.BindAll(survey, run.variant, run.spec_json, run.seed));
  RFS_RETURN_IF_ERROR(run.job ? stmt.Bind(5, run.job->value())
                              : stmt.BindNull(5));
  RFS_RETURN_IF_ERROR(stmt.Bind(6, now.ns()));
  RFS_RETURN_IF_ERROR(run.source_run ? stmt.Bind(7, run.source_run->value())
                                     : stmt.BindNull(7));
  RFS_ASSIGN_OR_RETURN(const int64_t key, stmt.RunReturningInt64());
  return RunId(key);
}

StatusOr<std::optional<RunRecord>> RunStore::Find(RunId id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare(std::string(kSelect) + " WHERE r.key = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<RunRecord>();
  RFS_ASSIGN_OR_RETURN(RunRecord r, ReadRun(stmt));
  return std::optional<RunRecord>(std::move(r));
}

StatusOr<std::vector<RunRecord>> RunStore::ListBySurvey(const SurveyId& survey,
                                                        int limit,
                                                        int offset) {
  if (limit < 0 || offset < 0) {
    return InvalidArgumentError("limit and offset must not be negative");
  }
  RFS_ASSIGN_OR_RETURN(const int64_t key, SurveyKey(db_, survey));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare(std::string(kSelect) +
                  " WHERE r.survey = ? ORDER BY r.key LIMIT ? OFFSET ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(key, limit, offset));
  std::vector<RunRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(RunRecord r, ReadRun(stmt));
    out.push_back(std::move(r));
  }
  return out;
}

Status RunStore::SetState(RunId id, JobState state) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("UPDATE runs SET state = ? WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(JobStateName(state), id.value()));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0) {
    return NotFoundError("no run " + std::to_string(id.value()));
  }
  return Status::Ok();
}

Status RunStore::SetJob(RunId id, JobId job) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("UPDATE runs SET job = ? WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(job.value(), id.value()));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0) {
    return NotFoundError("no run " + std::to_string(id.value()));
  }
  return Status::Ok();
}

Status RunStore::SaveResults(RunId id, const RunResults& results, Time now) {
  RFS_RETURN_IF_ERROR(ExpectRun(db_, id));
  RFS_RETURN_IF_ERROR(CheckPoses(results.map_poses, "map_poses"));
  RFS_RETURN_IF_ERROR(CheckPoses(results.building_poses, "building_poses"));
  for (const char* table : {"run_poses", "run_artifacts"}) {
    RFS_ASSIGN_OR_RETURN(
        Statement del,
        db_.Prepare(std::string("DELETE FROM ") + table + " WHERE run = ?"));
    RFS_RETURN_IF_ERROR(del.Bind(1, id.value()));
    RFS_RETURN_IF_ERROR(del.Run());
  }
  RFS_ASSIGN_OR_RETURN(
      Statement pose,
      db_.Prepare("INSERT INTO run_poses (run, frame, seq, t_ns, x, y, z, qx, "
                  "qy, qz, qw, source) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
                  "?, ?)"));
  for (PoseFrame frame : {PoseFrame::kMap, PoseFrame::kBuilding}) {
    const auto& poses =
        frame == PoseFrame::kMap ? results.map_poses : results.building_poses;
    for (size_t i = 0; i < poses.size(); ++i) {
      const Eigen::Vector3d& p = poses[i].frame_T_base.translation();
      const Eigen::Quaterniond& q = poses[i].frame_T_base.rotation();
      pose.Reset();
      RFS_RETURN_IF_ERROR(pose.BindAll(id.value(),
                                       PoseFrameName(frame),
                                       static_cast<int64_t>(i),
                                       poses[i].t.ns(),
                                       p.x(),
                                       p.y(),
                                       p.z(),
                                       q.x(),
                                       q.y(),
                                       q.z(),
                                       q.w(),
                                       std::string_view(poses[i].source)));
      RFS_RETURN_IF_ERROR(pose.Run());
    }
  }
  RFS_ASSIGN_OR_RETURN(
      Statement art,
      db_.Prepare("INSERT INTO run_artifacts (run, name, media_type, bytes) "
                  "VALUES (?, ?, ?, ?)"));
  for (const RunArtifact& a : results.artifacts) {
    if (a.name.empty() || a.name.size() > 128) {
      return InvalidArgumentError("an artifact name has 1 to 128 bytes",
                                  "artifacts");
    }
    art.Reset();
    RFS_RETURN_IF_ERROR(art.BindAll(
        id.value(), std::string_view(a.name), std::string_view(a.media_type)));
    RFS_RETURN_IF_ERROR(art.BindBlobNoCopy(4, a.bytes));
    RFS_RETURN_IF_ERROR(art.Run());
  }
  RFS_ASSIGN_OR_RETURN(
      Statement upd,
      db_.Prepare("UPDATE runs SET state = 'done', summary_json = ?, "
                  "metrics_json = ?, code_version = ?, finished_at_ns = ? "
                  "WHERE key = ?"));
  RFS_RETURN_IF_ERROR(upd.BindAll(std::string_view(results.summary_json),
                                  std::string_view(results.metrics_json),
                                  std::string_view(results.code_version),
                                  now.ns(),
                                  id.value()));
  return upd.Run();
}

StatusOr<std::vector<RunPose>> RunStore::Poses(RunId id, PoseFrame frame) {
  RFS_RETURN_IF_ERROR(ExpectRun(db_, id));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT t_ns, x, y, z, qx, qy, qz, qw, source FROM "
                  "run_poses WHERE run = ? AND frame = ? ORDER BY seq"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(id.value(), PoseFrameName(frame)));
  std::vector<RunPose> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RunPose p;
    p.t = Time::FromNs(stmt.ColumnInt64(0));
    p.frame_T_base = Rigid3d(
        Eigen::Vector3d(
            stmt.ColumnDouble(1), stmt.ColumnDouble(2), stmt.ColumnDouble(3)),
        Eigen::Quaterniond(stmt.ColumnDouble(7),
                           stmt.ColumnDouble(4),
                           stmt.ColumnDouble(5),
                           stmt.ColumnDouble(6)));
    p.source = std::string(stmt.ColumnText(8));
    out.push_back(std::move(p));
  }
  return out;
}

StatusOr<std::vector<RunArtifactInfo>> RunStore::Artifacts(RunId id) {
  RFS_RETURN_IF_ERROR(ExpectRun(db_, id));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT name, media_type, length(bytes) FROM run_artifacts "
                  "WHERE run = ? ORDER BY name"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  std::vector<RunArtifactInfo> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    out.push_back({std::string(stmt.ColumnText(0)),
                   std::string(stmt.ColumnText(1)),
                   stmt.ColumnInt64(2)});
  }
  return out;
}

StatusOr<std::optional<RunArtifact>> RunStore::FindArtifact(
    RunId id, std::string_view name) {
  RFS_RETURN_IF_ERROR(ExpectRun(db_, id));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT media_type, bytes FROM run_artifacts WHERE run = ? "
                  "AND name = ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(id.value(), name));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<RunArtifact>();
  RunArtifact a;
  a.name = std::string(name);
  a.media_type = std::string(stmt.ColumnText(0));
  a.bytes = std::string(stmt.ColumnBlob(1));
  return std::optional<RunArtifact>(std::move(a));
}

}  // namespace rfs::storage
