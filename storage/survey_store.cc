#include "storage/survey_store.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <utility>

namespace rfs::storage {
namespace {

// Columns of `surveys` in the order SurveyRecord lists them; statements bind
// and read them as ?1..?19 and columns 0..18.
constexpr std::string_view kSurveyColumns =
    "survey_id, bundle_sha256, manifest_json, robot_id, building, floor, "
    "start_time_ns, end_time_ns, duration_s, frame_count, odometry_count, "
    "wifi_scan_count, distinct_bssids, landmark_count, scan_count, "
    "distance_m, has_groundtruth, bundle_bytes, ingested_at_ns";

Status BindSurvey(Statement& stmt, const SurveyRecord& r) {
  return stmt.BindAll(r.id.value(),
                      r.bundle_sha256,
                      r.manifest_json,
                      r.robot_id,
                      r.building,
                      r.floor,
                      r.start_time.ns(),
                      r.end_time.ns(),
                      r.duration_s,
                      r.frame_count,
                      r.odometry_count,
                      r.wifi_scan_count,
                      r.distinct_bssids,
                      r.landmark_count,
                      r.scan_count,
                      r.distance_m,
                      r.has_groundtruth ? 1 : 0,
                      r.bundle_bytes,
                      r.ingested_at.ns());
}

SurveyRecord ReadSurvey(const Statement& s) {
  SurveyRecord r;
  r.id = SurveyId(std::string(s.ColumnText(0)));
  r.bundle_sha256 = std::string(s.ColumnText(1));
  r.manifest_json = std::string(s.ColumnText(2));
  r.robot_id = std::string(s.ColumnText(3));
  r.building = std::string(s.ColumnText(4));
  r.floor = std::string(s.ColumnText(5));
  r.start_time = Time::FromNs(s.ColumnInt64(6));
  r.end_time = Time::FromNs(s.ColumnInt64(7));
  r.duration_s = s.ColumnDouble(8);
  r.frame_count = s.ColumnInt64(9);
  r.odometry_count = s.ColumnInt64(10);
  r.wifi_scan_count = s.ColumnInt64(11);
  r.distinct_bssids = s.ColumnInt64(12);
  r.landmark_count = s.ColumnInt64(13);
  r.scan_count = s.ColumnInt64(14);
  r.distance_m = s.ColumnDouble(15);
  r.has_groundtruth = s.ColumnInt64(16) != 0;
  r.bundle_bytes = s.ColumnInt64(17);
  r.ingested_at = Time::FromNs(s.ColumnInt64(18));
  return r;
}

StatusOr<std::vector<SurveyRecord>> ReadSurveys(Statement& stmt) {
  std::vector<SurveyRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) break;
    out.push_back(ReadSurvey(stmt));
  }
  return out;
}

// A page of `columns` (kSurveyColumns or a stand-in list of the same arity)
// of the surveys ordered by ingest time, then id.
StatusOr<std::vector<SurveyRecord>> ListPage(Database& db,
                                             std::string_view columns,
                                             int limit,
                                             int offset) {
  if (limit < 0 || offset < 0) {
    return InvalidArgumentError("limit and offset must be >= 0, got " +
                                std::to_string(limit) + " and " +
                                std::to_string(offset));
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db.Prepare("SELECT " + std::string(columns) +
                 " FROM surveys ORDER BY ingested_at_ns, survey_id"
                 " LIMIT ? OFFSET ?"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(limit, offset));
  return ReadSurveys(stmt);
}

// Prepares `sql` once and runs it for every element, binding with `bind`;
// errors name the element's position.
template <typename T, typename BindFn>
Status InsertEach(Database& db,
                  std::string_view sql,
                  std::string_view what,
                  std::span<const T> items,
                  BindFn bind) {
  if (items.empty()) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(Statement stmt, db.Prepare(sql));
  for (size_t i = 0; i < items.size(); ++i) {
    Status s = bind(stmt, items[i]);
    if (s.ok()) s = stmt.Run();
    stmt.Reset();
    if (!s.ok())
      return s.WithContext(std::string(what) + "[" + std::to_string(i) + "]");
  }
  return Status::Ok();
}

}  // namespace

Status SurveyStore::CheckReadArguments(TimeRange range,
                                       size_t batch_size,
                                       bool has_callback) {
  if (batch_size == 0) return InvalidArgumentError("batch_size must be > 0");
  if (range.from > range.to) {
    return InvalidArgumentError("time range is reversed: from " +
                                FormatSeconds(range.from) + " > to " +
                                FormatSeconds(range.to));
  }
  if (!has_callback) return InvalidArgumentError("no batch callback given");
  return Status::Ok();
}

Status SurveyStore::RequireTransaction(std::string_view what) const {
  if (db_.InTransaction()) return Status::Ok();
  return FailedPreconditionError(
      std::string(what) +
      " must run inside a Transaction held by the caller, so that a survey "
      "is written all or nothing");
}

StatusOr<int64_t> SurveyStore::KeyOf(const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT key FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
  if (!has_row) return NotFoundError("no survey '" + id.value() + "'");
  return stmt.ColumnInt64(0);
}

// --- Surveys ----------------------------------------------------------------

StatusOr<std::optional<SurveyRecord>> SurveyStore::Find(const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT " + std::string(kSurveyColumns) +
                                   " FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
  if (!has_row) return std::optional<SurveyRecord>();
  return std::optional<SurveyRecord>(ReadSurvey(stmt));
}

StatusOr<std::vector<SurveyRecord>> SurveyStore::FindByBundle(
    const std::string& bundle_sha256) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT " + std::string(kSurveyColumns) +
                                   " FROM surveys WHERE bundle_sha256 = ?"
                                   " ORDER BY ingested_at_ns, survey_id"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, bundle_sha256));
  return ReadSurveys(stmt);
}

StatusOr<std::vector<SurveyRecord>> SurveyStore::List(int limit, int offset) {
  return ListPage(db_, kSurveyColumns, limit, offset);
}

StatusOr<std::vector<SurveyRecord>> SurveyStore::ListSummaries(int limit,
                                                               int offset) {
  // kSurveyColumns with manifest_json read as '', so that ReadSurvey's column
  // numbers still hold.
  std::string columns(kSurveyColumns);
  constexpr std::string_view kManifest = "manifest_json";
  columns.replace(columns.find(kManifest), kManifest.size(), "''");
  return ListPage(db_, columns, limit, offset);
}

StatusOr<int64_t> SurveyStore::CountSurveys() {
  return db_.QueryInt64("SELECT COUNT(*) FROM surveys");
}

Status SurveyStore::Delete(const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("DELETE FROM surveys WHERE survey_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0)
    return NotFoundError("no survey '" + id.value() + "' to delete");
  return Status::Ok();
}

StatusOr<int64_t> SurveyStore::InsertSurvey(const SurveyRecord& record) {
  RFS_RETURN_IF_ERROR(RequireTransaction("InsertSurvey"));
  RFS_RETURN_IF_ERROR(ValidateSurveyId(record.id.value()));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO surveys (" + std::string(kSurveyColumns) +
                  ") VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11,"
                  " ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19) RETURNING key"));
  RFS_RETURN_IF_ERROR(BindSurvey(stmt, record));
  auto key = stmt.RunReturningInt64();
  if (!key.ok() && key.status().code() == StatusCode::kAlreadyExists) {
    return AlreadyExistsError("survey '" + record.id.value() +
                              "' already exists (" + key.status().message() +
                              ")");
  }
  return key;
}

Status SurveyStore::UpdateSurvey(int64_t survey_key,
                                 const SurveyRecord& record) {
  RFS_RETURN_IF_ERROR(RequireTransaction("UpdateSurvey"));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare(
          "UPDATE surveys SET bundle_sha256 = ?2, manifest_json = ?3,"
          " robot_id = ?4, building = ?5, floor = ?6, start_time_ns = ?7,"
          " end_time_ns = ?8, duration_s = ?9, frame_count = ?10,"
          " odometry_count = ?11, wifi_scan_count = ?12,"
          " distinct_bssids = ?13, landmark_count = ?14, scan_count = ?15,"
          " distance_m = ?16, has_groundtruth = ?17, bundle_bytes = ?18,"
          " ingested_at_ns = ?19 WHERE survey_id = ?1 AND key = ?20"));
  RFS_RETURN_IF_ERROR(BindSurvey(stmt, record));
  RFS_RETURN_IF_ERROR(stmt.Bind(20, survey_key));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0) {
    return NotFoundError("no survey '" + record.id.value() + "' with key " +
                         std::to_string(survey_key) + " to update");
  }
  return Status::Ok();
}

StatusOr<StreamCounts> SurveyStore::CountStreams(int64_t survey_key) {
  return CountStreamsOf<streams::BuiltinStreams>(survey_key);
}

StatusOr<bool> SurveyStore::IsFrameObjectReferenced(const std::string& sha256) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT EXISTS (SELECT 1 FROM frames WHERE rgb_sha256 = ?1)"
                  " OR EXISTS (SELECT 1 FROM frames WHERE depth_sha256 = ?1)"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, sha256));
  RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
  if (!has_row) return InternalError("EXISTS query returned no row");
  return stmt.ColumnInt64(0) != 0;
}

Status SurveyStore::AppendLandmarks(int64_t survey_key,
                                    std::span<const StoredLandmark> landmarks) {
  RFS_RETURN_IF_ERROR(RequireTransaction("AppendLandmarks"));
  return InsertEach(db_,
                    "INSERT INTO landmarks (survey, landmark_id, text, x_m,"
                    " y_m, theta_rad, size_m) VALUES (?, ?, ?, ?, ?, ?, ?)",
                    "landmarks",
                    landmarks,
                    [&](Statement& s, const StoredLandmark& l) {
                      return s.BindAll(survey_key,
                                       l.id.value(),
                                       l.text,
                                       l.x_m,
                                       l.y_m,
                                       l.theta_rad,
                                       l.size_m);
                    });
}

// --- Landmarks
// ----------------------------------------------------------------

StatusOr<std::vector<StoredLandmark>> SurveyStore::Landmarks(
    const SurveyId& id) {
  RFS_ASSIGN_OR_RETURN(const int64_t key, KeyOf(id));
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT landmark_id, text, x_m, y_m, theta_rad, size_m"
                  " FROM landmarks WHERE survey = ? ORDER BY landmark_id"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, key));
  std::vector<StoredLandmark> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) break;
    RFS_ASSIGN_OR_RETURN(const int landmark_id,
                         IntFromSql(stmt.ColumnInt64(0), "landmark id"));
    out.push_back(StoredLandmark{LandmarkId(landmark_id),
                                 std::string(stmt.ColumnText(1)),
                                 stmt.ColumnDouble(2),
                                 stmt.ColumnDouble(3),
                                 stmt.ColumnDouble(4),
                                 stmt.ColumnOptionalDouble(5)});
  }
  return out;
}

}  // namespace rfs::storage
