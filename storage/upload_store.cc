#include "storage/upload_store.h"

#include <string>

#include "storage/sha256.h"

namespace rfs::storage {
namespace {

constexpr std::string_view kColumns =
    "upload_id, length_bytes, offset_bytes, sha256, filename, metadata, "
    "state, owner_token, job, error_json, created_at_ns, updated_at_ns, "
    "expires_at_ns, completed_at_ns";

StatusOr<UploadRecord> ReadUpload(const Statement& s) {
  UploadRecord r;
  r.id = std::string(s.ColumnText(0));
  r.length_bytes = s.ColumnInt64(1);
  r.offset_bytes = s.ColumnInt64(2);
  r.sha256 = std::string(s.ColumnText(3));
  r.filename = std::string(s.ColumnText(4));
  r.metadata = std::string(s.ColumnText(5));
  RFS_ASSIGN_OR_RETURN(r.state, ParseUploadState(s.ColumnText(6)));
  if (!s.ColumnIsNull(7)) r.owner_token = s.ColumnInt64(7);
  if (!s.ColumnIsNull(8)) r.job = JobId(s.ColumnInt64(8));
  r.error_json = std::string(s.ColumnText(9));
  r.created_at = Time::FromNs(s.ColumnInt64(10));
  r.updated_at = Time::FromNs(s.ColumnInt64(11));
  r.expires_at = Time::FromNs(s.ColumnInt64(12));
  if (!s.ColumnIsNull(13)) r.completed_at = Time::FromNs(s.ColumnInt64(13));
  return r;
}

StatusOr<std::vector<UploadRecord>> ReadUploads(Statement& stmt) {
  std::vector<UploadRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(UploadRecord r, ReadUpload(stmt));
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace

bool IsUploadId(std::string_view id) {
  if (id.size() != 32) return false;
  for (char c : id) {
    if (!((c >= '0' && c <= '9') || (c >= 'a' && c <= 'f'))) return false;
  }
  return true;
}

std::string_view UploadStateName(UploadState state) {
  switch (state) {
    case UploadState::kReceiving:
      return "receiving";
    case UploadState::kComplete:
      return "complete";
    case UploadState::kFailed:
      return "failed";
    case UploadState::kExpired:
      return "expired";
  }
  return "receiving";
}

StatusOr<UploadState> ParseUploadState(std::string_view name) {
  for (UploadState s : {UploadState::kReceiving,
                        UploadState::kComplete,
                        UploadState::kFailed,
                        UploadState::kExpired}) {
    if (UploadStateName(s) == name) return s;
  }
  return InvalidArgumentError(
      "'" + std::string(name) +
          "' is not one of receiving, complete, failed, expired",
      "upload state");
}

Status UploadStore::Insert(const UploadRecord& r) {
  if (!IsUploadId(r.id)) {
    return InvalidArgumentError("not 32 lower-case hex digits", "upload id");
  }
  if (!IsSha256Hex(r.sha256)) {
    return InvalidArgumentError("not 64 lower-case hex digits", "sha256");
  }
  if (r.length_bytes < 1) {
    return InvalidArgumentError("must be at least 1", "length_bytes");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO uploads (" + std::string(kColumns) +
                  ") VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(r.id,
                                   r.length_bytes,
                                   r.offset_bytes,
                                   r.sha256,
                                   r.filename,
                                   r.metadata,
                                   UploadStateName(r.state)));
  RFS_RETURN_IF_ERROR(r.owner_token ? stmt.Bind(8, *r.owner_token)
                                    : stmt.BindNull(8));
  RFS_RETURN_IF_ERROR(r.job ? stmt.Bind(9, r.job->value()) : stmt.BindNull(9));
  RFS_RETURN_IF_ERROR(r.error_json.empty() ? stmt.BindNull(10)
                                           : stmt.Bind(10, r.error_json));
  RFS_RETURN_IF_ERROR(stmt.Bind(11, r.created_at.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(12, r.updated_at.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(13, r.expires_at.ns()));
  RFS_RETURN_IF_ERROR(r.completed_at ? stmt.Bind(14, r.completed_at->ns())
                                     : stmt.BindNull(14));
  return stmt.Run();
}

StatusOr<std::optional<UploadRecord>> UploadStore::Find(std::string_view id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT " + std::string(kColumns) +
                                   " FROM uploads WHERE upload_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<UploadRecord>();
  RFS_ASSIGN_OR_RETURN(UploadRecord r, ReadUpload(stmt));
  return std::optional<UploadRecord>(std::move(r));
}

StatusOr<std::optional<UploadRecord>> UploadStore::FindByJob(JobId job) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT " + std::string(kColumns) +
                                   " FROM uploads WHERE job = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, job.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<UploadRecord>();
  RFS_ASSIGN_OR_RETURN(UploadRecord r, ReadUpload(stmt));
  return std::optional<UploadRecord>(std::move(r));
}

StatusOr<std::vector<UploadRecord>> UploadStore::List(
    const UploadFilter& filter) {
  if (filter.limit < 0 || filter.offset < 0) {
    return InvalidArgumentError("limit and offset must not be negative");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT " + std::string(kColumns) +
                  " FROM uploads WHERE (CAST(?1 AS TEXT) IS NULL OR state = ?1)"
                  " AND (CAST(?2 AS TEXT) IS NULL OR sha256 = ?2) AND (CAST(?3"
                  " AS BIGINT) IS NULL OR owner_token = ?3) ORDER BY key DESC"
                  " LIMIT ?4 OFFSET ?5"));
  RFS_RETURN_IF_ERROR(filter.state
                          ? stmt.Bind(1, UploadStateName(*filter.state))
                          : stmt.BindNull(1));
  RFS_RETURN_IF_ERROR(filter.sha256.empty() ? stmt.BindNull(2)
                                            : stmt.Bind(2, filter.sha256));
  RFS_RETURN_IF_ERROR(filter.owner_token ? stmt.Bind(3, *filter.owner_token)
                                         : stmt.BindNull(3));
  RFS_RETURN_IF_ERROR(stmt.Bind(4, filter.limit));
  RFS_RETURN_IF_ERROR(stmt.Bind(5, filter.offset));
  return ReadUploads(stmt);
}

Status UploadStore::SaveProgress(std::string_view id,
                                 int64_t offset_bytes,
                                 Time expires_at,
                                 Time now) {
  if (offset_bytes < 0) {
    return InvalidArgumentError("must not be negative", "offset_bytes");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE uploads SET offset_bytes = ?, expires_at_ns = ?, "
                  "updated_at_ns = ? WHERE upload_id = ? AND state = "
                  "'receiving' AND ? <= length_bytes"));
  RFS_RETURN_IF_ERROR(
      stmt.BindAll(offset_bytes, expires_at.ns(), now.ns(), id, offset_bytes));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() > 0) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(std::optional<UploadRecord> r, Find(id));
  if (!r) return NotFoundError("no upload " + std::string(id));
  if (r->state != UploadState::kReceiving) {
    return FailedPreconditionError("upload " + std::string(id) + " is " +
                                   std::string(UploadStateName(r->state)));
  }
  return InvalidArgumentError("offset " + std::to_string(offset_bytes) +
                              " is past the upload's length " +
                              std::to_string(r->length_bytes));
}

Status UploadStore::Transition(std::string_view id,
                               std::string_view sql_set,
                               std::string_view what,
                               Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE uploads SET " + std::string(sql_set) +
                  ", updated_at_ns = ?1 WHERE upload_id = ?2 AND state = "
                  "'receiving'"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, now.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(2, id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return CheckTransitioned(id, "be " + std::string(what));
}

Status UploadStore::CheckTransitioned(std::string_view id,
                                      std::string_view action) {
  if (db_.Changes() > 0) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(std::optional<UploadRecord> r, Find(id));
  if (!r) return NotFoundError("no upload " + std::string(id));
  return FailedPreconditionError("upload " + std::string(id) + " cannot " +
                                 std::string(action) + ": it is " +
                                 std::string(UploadStateName(r->state)));
}

Status UploadStore::MarkComplete(std::string_view id, JobId job, Time now) {
  return Transition(id,
                    "state = 'complete', offset_bytes = length_bytes, "
                    "completed_at_ns = ?1, job = " +
                        std::to_string(job.value()),
                    "completed",
                    now);
}

Status UploadStore::MarkFailed(std::string_view id,
                               std::string_view error_json,
                               Time now) {
  // The error is bound as a parameter: it is text from elsewhere.
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE uploads SET state = 'failed', error_json = ?, "
                  "updated_at_ns = ? WHERE upload_id = ? AND state = "
                  "'receiving'"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(error_json, now.ns(), id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return CheckTransitioned(id, "fail");
}

Status UploadStore::MarkExpired(std::string_view id, Time now) {
  return Transition(id, "state = 'expired'", "expired", now);
}

StatusOr<std::vector<UploadRecord>> UploadStore::ListExpired(Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT " + std::string(kColumns) +
                  " FROM uploads WHERE state = 'receiving' AND expires_at_ns "
                  "< ? ORDER BY expires_at_ns"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, now.ns()));
  return ReadUploads(stmt);
}

Status UploadStore::Delete(std::string_view id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("DELETE FROM uploads WHERE upload_id = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id));
  RFS_RETURN_IF_ERROR(stmt.Run());
  if (db_.Changes() == 0) return NotFoundError("no upload " + std::string(id));
  return Status::Ok();
}

}  // namespace rfs::storage
