#include "storage/job_store.h"

#include <string>

namespace rfs::storage {
namespace {

constexpr std::string_view kColumns =
    "key, kind, params_json, state, progress, stage, attempts, max_attempts, "
    "cancel_requested, worker, heartbeat_at_ns, result_json, error_json, "
    "owner_token, created_at_ns, started_at_ns, finished_at_ns, "
    "not_before_ns";

std::optional<Time> OptionalTime(const Statement& s, int column) {
  if (s.ColumnIsNull(column)) return std::nullopt;
  return Time::FromNs(s.ColumnInt64(column));
}

StatusOr<JobRecord> ReadJob(const Statement& s) {
  JobRecord r;
  r.id = JobId(s.ColumnInt64(0));
  r.kind = std::string(s.ColumnText(1));
  r.params_json = std::string(s.ColumnText(2));
  RFS_ASSIGN_OR_RETURN(r.state, ParseJobState(s.ColumnText(3)));
  r.progress = s.ColumnDouble(4);
  r.stage = std::string(s.ColumnText(5));
  r.attempts = static_cast<int>(s.ColumnInt64(6));
  r.max_attempts = static_cast<int>(s.ColumnInt64(7));
  r.cancel_requested = s.ColumnInt64(8) != 0;
  r.worker = std::string(s.ColumnText(9));
  r.heartbeat_at = OptionalTime(s, 10);
  r.result_json = std::string(s.ColumnText(11));
  r.error_json = std::string(s.ColumnText(12));
  if (!s.ColumnIsNull(13)) r.owner_token = s.ColumnInt64(13);
  r.created_at = Time::FromNs(s.ColumnInt64(14));
  r.started_at = OptionalTime(s, 15);
  r.finished_at = OptionalTime(s, 16);
  r.not_before = Time::FromNs(s.ColumnInt64(17));
  return r;
}

StatusOr<std::vector<JobRecord>> ReadJobs(Statement& stmt) {
  std::vector<JobRecord> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(JobRecord r, ReadJob(stmt));
    out.push_back(std::move(r));
  }
  return out;
}

// " WHERE ..." for a filter, with its parameters in order.
struct Where {
  std::string sql;
  std::vector<std::string> text_args;
  std::optional<int64_t> owner;
};

Where FilterClause(const JobFilter& f) {
  Where w;
  std::vector<std::string> terms;
  if (f.state) {
    terms.push_back("state = ?");
    w.text_args.push_back(std::string(JobStateName(*f.state)));
  }
  if (!f.kind.empty()) {
    terms.push_back("kind = ?");
    w.text_args.push_back(f.kind);
  }
  if (f.owner_token) {
    terms.push_back("owner_token = ?");
    w.owner = f.owner_token;
  }
  for (size_t i = 0; i < terms.size(); ++i) {
    w.sql += (i == 0 ? " WHERE " : " AND ") + terms[i];
  }
  return w;
}

Status BindFilter(Statement& stmt, const Where& w) {
  int index = 0;
  for (const std::string& a : w.text_args) {
    RFS_RETURN_IF_ERROR(stmt.Bind(++index, a));
  }
  if (w.owner) RFS_RETURN_IF_ERROR(stmt.Bind(++index, *w.owner));
  return Status::Ok();
}

Status BindOptionalText(Statement& stmt, int index, std::string_view text) {
  return text.empty() ? stmt.BindNull(index) : stmt.Bind(index, text);
}

// The job a claiming UPDATE ... RETURNING gave, or nullopt when it claimed
// none. Steps to the end so that the UPDATE completes before the statement
// goes.
StatusOr<std::optional<JobRecord>> ReadClaimed(Statement& stmt) {
  RFS_ASSIGN_OR_RETURN(const bool claimed, stmt.Step());
  if (!claimed) return std::optional<JobRecord>();
  RFS_ASSIGN_OR_RETURN(JobRecord r, ReadJob(stmt));
  RFS_ASSIGN_OR_RETURN(const bool more, stmt.Step());
  if (more) return InternalError("claim returned more than one job");
  return std::optional<JobRecord>(std::move(r));
}

}  // namespace

std::string_view JobStateName(JobState state) {
  switch (state) {
    case JobState::kQueued:
      return "queued";
    case JobState::kRunning:
      return "running";
    case JobState::kDone:
      return "done";
    case JobState::kFailed:
      return "failed";
    case JobState::kCancelled:
      return "cancelled";
  }
  return "queued";
}

StatusOr<JobState> ParseJobState(std::string_view name) {
  for (JobState s : {JobState::kQueued,
                     JobState::kRunning,
                     JobState::kDone,
                     JobState::kFailed,
                     JobState::kCancelled}) {
    if (JobStateName(s) == name) return s;
  }
  return InvalidArgumentError(
      "'" + std::string(name) +
          "' is not one of queued, running, done, failed, cancelled",
      "job state");
}

StatusOr<JobId> JobStore::Enqueue(const NewJob& job, Time now) {
  if (job.kind.empty() || job.kind.size() > 64) {
    return InvalidArgumentError("must be 1 to 64 characters", "job kind");
  }
  if (job.max_attempts < 1) {
    return InvalidArgumentError("must be at least 1", "max_attempts");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("INSERT INTO jobs (kind, params_json, state, max_attempts, "
                  "owner_token, created_at_ns) VALUES (?, ?, 'queued', ?, ?, "
                  "?) RETURNING key"));
  RFS_RETURN_IF_ERROR(
      stmt.BindAll(job.kind, job.params_json, job.max_attempts));
  RFS_RETURN_IF_ERROR(job.owner_token ? stmt.Bind(4, *job.owner_token)
                                      : stmt.BindNull(4));
  RFS_RETURN_IF_ERROR(stmt.Bind(5, now.ns()));
  RFS_ASSIGN_OR_RETURN(const int64_t key, stmt.RunReturningInt64());
  return JobId(key);
}

StatusOr<std::optional<JobRecord>> JobStore::Find(JobId id) {
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT " + std::string(kColumns) +
                                   " FROM jobs WHERE key = ?"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, id.value()));
  RFS_ASSIGN_OR_RETURN(const bool found, stmt.Step());
  if (!found) return std::optional<JobRecord>();
  RFS_ASSIGN_OR_RETURN(JobRecord r, ReadJob(stmt));
  return std::optional<JobRecord>(std::move(r));
}

StatusOr<std::vector<JobRecord>> JobStore::List(const JobFilter& filter) {
  if (filter.limit < 0 || filter.offset < 0) {
    return InvalidArgumentError("limit and offset must not be negative");
  }
  const Where w = FilterClause(filter);
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT " + std::string(kColumns) + " FROM jobs" + w.sql +
                  " ORDER BY key DESC LIMIT ? OFFSET ?"));
  RFS_RETURN_IF_ERROR(BindFilter(stmt, w));
  const int next = static_cast<int>(w.text_args.size()) + (w.owner ? 1 : 0) + 1;
  RFS_RETURN_IF_ERROR(stmt.Bind(next, filter.limit));
  RFS_RETURN_IF_ERROR(stmt.Bind(next + 1, filter.offset));
  return ReadJobs(stmt);
}

StatusOr<int64_t> JobStore::Count(const JobFilter& filter) {
  const Where w = FilterClause(filter);
  RFS_ASSIGN_OR_RETURN(Statement stmt,
                       db_.Prepare("SELECT COUNT(*) FROM jobs" + w.sql));
  RFS_RETURN_IF_ERROR(BindFilter(stmt, w));
  RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
  return row ? stmt.ColumnInt64(0) : 0;
}

StatusOr<std::map<std::pair<std::string, JobState>, int64_t>>
JobStore::CountByKindAndState() {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT kind, state, COUNT(*) FROM jobs GROUP BY kind, "
                  "state"));
  std::map<std::pair<std::string, JobState>, int64_t> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    RFS_ASSIGN_OR_RETURN(const JobState state,
                         ParseJobState(stmt.ColumnText(1)));
    out[{std::string(stmt.ColumnText(0)), state}] = stmt.ColumnInt64(2);
  }
  return out;
}

StatusOr<std::optional<JobRecord>> JobStore::Claim(
    std::span<const std::string> kinds, std::string_view worker, Time now) {
  if (kinds.empty()) return std::optional<JobRecord>();
  std::string placeholders;
  for (size_t i = 0; i < kinds.size(); ++i) {
    placeholders += i == 0 ? "?" : ", ?";
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare(
          "UPDATE jobs SET state = 'running', worker = ?1, attempts = "
          "attempts + 1, started_at_ns = ?2, heartbeat_at_ns = ?2, progress "
          "= 0, stage = '', finished_at_ns = NULL WHERE state = 'queued' AND "
          "key = (SELECT key FROM jobs WHERE state = 'queued' AND "
          "not_before_ns <= ?2 AND kind IN (" +
          placeholders + ") ORDER BY key LIMIT 1) RETURNING " +
          std::string(kColumns)));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, worker));
  RFS_RETURN_IF_ERROR(stmt.Bind(2, now.ns()));
  for (size_t i = 0; i < kinds.size(); ++i) {
    RFS_RETURN_IF_ERROR(stmt.Bind(static_cast<int>(i) + 3, kinds[i]));
  }
  return ReadClaimed(stmt);
}

StatusOr<std::optional<JobRecord>> JobStore::ClaimById(JobId id,
                                                       std::string_view worker,
                                                       Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE jobs SET state = 'running', worker = ?1, attempts = "
                  "attempts + 1, started_at_ns = ?2, heartbeat_at_ns = ?2, "
                  "progress = 0, stage = '', finished_at_ns = NULL WHERE key = "
                  "?3 AND state = 'queued' RETURNING " +
                  std::string(kColumns)));
  RFS_RETURN_IF_ERROR(stmt.BindAll(worker, now.ns(), id.value()));
  return ReadClaimed(stmt);
}

Status JobStore::ExpectChanged(JobId id, std::string_view what) {
  if (db_.Changes() > 0) return Status::Ok();
  return FailedPreconditionError(
      "job " + std::to_string(id.value()) + " cannot " + std::string(what) +
      ": it is not running under this worker any more");
}

Status JobStore::Heartbeat(JobId id,
                           std::string_view worker,
                           double progress,
                           std::string_view stage,
                           Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE jobs SET heartbeat_at_ns = ?, progress = ?, stage = "
                  "? WHERE key = ? AND worker = ? AND state = 'running'"));
  const double clamped = progress < 0 ? 0 : (progress > 1 ? 1 : progress);
  RFS_RETURN_IF_ERROR(
      stmt.BindAll(now.ns(), clamped, stage, id.value(), worker));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(id, "record a heartbeat");
}

Status JobStore::Finish(JobId id,
                        std::string_view worker,
                        JobState final_state,
                        std::string_view result_json,
                        std::string_view error_json,
                        Time now) {
  if (!IsTerminal(final_state)) {
    return InvalidArgumentError("a job finishes as done, failed or cancelled");
  }
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE jobs SET state = ?, result_json = ?, error_json = "
                  "coalesce(?, error_json), finished_at_ns = ?, progress = "
                  "CASE WHEN ? = 'done' THEN 1 ELSE progress END, worker = "
                  "NULL WHERE key = ? AND worker = ? AND state = 'running'"));
  RFS_RETURN_IF_ERROR(stmt.Bind(1, JobStateName(final_state)));
  RFS_RETURN_IF_ERROR(BindOptionalText(stmt, 2, result_json));
  RFS_RETURN_IF_ERROR(BindOptionalText(stmt, 3, error_json));
  RFS_RETURN_IF_ERROR(stmt.Bind(4, now.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(5, JobStateName(final_state)));
  RFS_RETURN_IF_ERROR(stmt.Bind(6, id.value()));
  RFS_RETURN_IF_ERROR(stmt.Bind(7, worker));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(id, "finish");
}

Status JobStore::Retry(JobId id,
                       std::string_view worker,
                       std::string_view error_json,
                       Time not_before) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE jobs SET state = 'queued', worker = NULL, "
                  "error_json = ?, not_before_ns = ? WHERE key = ? AND worker "
                  "= ? AND state = 'running'"));
  RFS_RETURN_IF_ERROR(BindOptionalText(stmt, 1, error_json));
  RFS_RETURN_IF_ERROR(stmt.Bind(2, not_before.ns()));
  RFS_RETURN_IF_ERROR(stmt.Bind(3, id.value()));
  RFS_RETURN_IF_ERROR(stmt.Bind(4, worker));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(id, "be retried");
}

Status JobStore::Release(JobId id, std::string_view worker) {
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("UPDATE jobs SET state = 'queued', worker = NULL, attempts "
                  "= CASE WHEN attempts > 0 THEN attempts - 1 ELSE 0 END, "
                  "progress = 0, stage = '' WHERE key = ? AND worker = ? AND "
                  "state = 'running'"));
  RFS_RETURN_IF_ERROR(stmt.BindAll(id.value(), worker));
  RFS_RETURN_IF_ERROR(stmt.Run());
  return ExpectChanged(id, "be released");
}

StatusOr<JobStore::CancelOutcome> JobStore::RequestCancel(JobId id, Time now) {
  RFS_ASSIGN_OR_RETURN(
      Statement queued,
      db_.Prepare("UPDATE jobs SET state = 'cancelled', finished_at_ns = ? "
                  "WHERE key = ? AND state = 'queued'"));
  RFS_RETURN_IF_ERROR(queued.BindAll(now.ns(), id.value()));
  RFS_RETURN_IF_ERROR(queued.Run());
  if (db_.Changes() > 0) return CancelOutcome::kCancelled;
  RFS_ASSIGN_OR_RETURN(
      Statement running,
      db_.Prepare("UPDATE jobs SET cancel_requested = 1 WHERE key = ? AND "
                  "state = 'running'"));
  RFS_RETURN_IF_ERROR(running.Bind(1, id.value()));
  RFS_RETURN_IF_ERROR(running.Run());
  if (db_.Changes() > 0) return CancelOutcome::kRequested;
  RFS_ASSIGN_OR_RETURN(std::optional<JobRecord> job, Find(id));
  if (!job) {
    return NotFoundError("no job " + std::to_string(id.value()));
  }
  return CancelOutcome::kAlreadyDone;
}

StatusOr<std::vector<JobId>> JobStore::CancelRequested(
    std::span<const JobId> ids) {
  std::vector<JobId> out;
  if (ids.empty()) return out;
  std::string placeholders;
  for (size_t i = 0; i < ids.size(); ++i) placeholders += i == 0 ? "?" : ", ?";
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      db_.Prepare("SELECT key FROM jobs WHERE cancel_requested = 1 AND state "
                  "= 'running' AND key IN (" +
                  placeholders + ") ORDER BY key"));
  for (size_t i = 0; i < ids.size(); ++i) {
    RFS_RETURN_IF_ERROR(stmt.Bind(static_cast<int>(i) + 1, ids[i].value()));
  }
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, stmt.Step());
    if (!row) break;
    out.push_back(JobId(stmt.ColumnInt64(0)));
  }
  return out;
}

StatusOr<RequeueSummary> JobStore::RequeueOrphans(
    std::optional<Time> heartbeat_before,
    std::string_view except_worker,
    Time now) {
  std::optional<Transaction> tx;
  if (!db_.InTransaction()) {
    RFS_ASSIGN_OR_RETURN(Transaction t, Transaction::Begin(db_));
    tx.emplace(std::move(t));
  }
  RFS_ASSIGN_OR_RETURN(
      Statement select,
      db_.Prepare("SELECT key, attempts, max_attempts, cancel_requested FROM "
                  "jobs WHERE state = 'running' AND coalesce(worker, '') != ? "
                  "AND (CAST(? AS BIGINT) IS NULL OR coalesce(heartbeat_at_ns, "
                  "0) < ?) ORDER BY key"));
  RFS_RETURN_IF_ERROR(select.Bind(1, except_worker));
  if (heartbeat_before) {
    RFS_RETURN_IF_ERROR(select.Bind(2, heartbeat_before->ns()));
    RFS_RETURN_IF_ERROR(select.Bind(3, heartbeat_before->ns()));
  } else {
    RFS_RETURN_IF_ERROR(select.BindNull(2));
    RFS_RETURN_IF_ERROR(select.BindNull(3));
  }
  RequeueSummary summary;
  struct Orphan {
    JobId id;
    bool exhausted;
    bool cancel;
  };
  std::vector<Orphan> orphans;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool row, select.Step());
    if (!row) break;
    orphans.push_back({JobId(select.ColumnInt64(0)),
                       select.ColumnInt64(1) >= select.ColumnInt64(2),
                       select.ColumnInt64(3) != 0});
  }
  RFS_ASSIGN_OR_RETURN(
      Statement requeue,
      db_.Prepare("UPDATE jobs SET state = 'queued', worker = NULL, progress "
                  "= 0, stage = '' WHERE key = ?"));
  RFS_ASSIGN_OR_RETURN(
      Statement end,
      db_.Prepare("UPDATE jobs SET state = ?, worker = NULL, finished_at_ns = "
                  "?, error_json = ? WHERE key = ?"));
  for (const Orphan& o : orphans) {
    if (o.cancel || o.exhausted) {
      const std::string error =
          o.cancel ? R"({"code":"cancelled","message":"cancelled while its )"
                     R"(worker was gone","details":{}})"
                   : R"({"code":"worker_lost","message":"the worker running )"
                     R"(this job stopped without finishing it on every )"
                     R"(attempt","details":{}})";
      end.Reset();
      RFS_RETURN_IF_ERROR(end.BindAll(o.cancel
                                          ? JobStateName(JobState::kCancelled)
                                          : JobStateName(JobState::kFailed),
                                      now.ns(),
                                      error,
                                      o.id.value()));
      RFS_RETURN_IF_ERROR(end.Run());
      (o.cancel ? summary.cancelled : summary.failed).push_back(o.id);
    } else {
      requeue.Reset();
      RFS_RETURN_IF_ERROR(requeue.Bind(1, o.id.value()));
      RFS_RETURN_IF_ERROR(requeue.Run());
      summary.requeued.push_back(o.id);
    }
  }
  if (tx) RFS_RETURN_IF_ERROR(tx->Commit());
  return summary;
}

}  // namespace rfs::storage
