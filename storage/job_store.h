#ifndef RFS_STORAGE_JOB_STORE_H_
#define RFS_STORAGE_JOB_STORE_H_

#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "core/time.h"
#include "storage/database.h"

namespace rfs::storage {

// queued -> running -> done | failed | cancelled; running -> queued when a
// job is retried, released at shutdown or found orphaned.
enum class JobState { kQueued, kRunning, kDone, kFailed, kCancelled };

std::string_view JobStateName(JobState state);
StatusOr<JobState> ParseJobState(std::string_view name);
// Done, failed and cancelled jobs never change again.
inline bool IsTerminal(JobState s) {
  return s == JobState::kDone || s == JobState::kFailed ||
         s == JobState::kCancelled;
}

// One row of `jobs`. JSON columns are stored as text; the store does not
// parse them (the server owns their shape).
struct JobRecord {
  JobId id;
  std::string kind;
  std::string params_json;
  JobState state = JobState::kQueued;
  double progress = 0;  // 0..1
  std::string stage;    // What the job is doing, for people.
  int attempts = 0;     // Times it was claimed (a release does not count).
  int max_attempts = 1;
  bool cancel_requested = false;
  std::string worker;  // Who holds it while running; empty otherwise.
  std::optional<Time> heartbeat_at;
  std::string result_json;  // Empty until done.
  std::string error_json;   // The last error; kept when a retry succeeds.
  std::optional<int64_t> owner_token;  // The token that caused the job.
  Time created_at;
  std::optional<Time> started_at;  // Of the last attempt.
  std::optional<Time> finished_at;
  Time not_before;  // A queued job is not claimed before this.
  friend bool operator==(const JobRecord&, const JobRecord&) = default;
};

struct NewJob {
  std::string kind;
  std::string params_json = "{}";
  int max_attempts = 3;
  std::optional<int64_t> owner_token;
};

struct JobFilter {
  std::optional<JobState> state;
  std::string kind;  // Empty: every kind.
  std::optional<int64_t> owner_token;
  int limit = 50;
  int offset = 0;
};

// What RequeueOrphans did.
struct RequeueSummary {
  std::vector<JobId> requeued;
  std::vector<JobId> failed;     // They had used all their attempts.
  std::vector<JobId> cancelled;  // A cancel was pending.
};

// The persistent job queue in a Database. Every transition is one UPDATE
// guarded by the state it expects, so several connections (and processes)
// may claim and finish jobs concurrently without a lost update: a transition
// whose guard no longer holds changes nothing and reports
// kFailedPrecondition. Holds a reference to `db`, which must outlive the
// store; not thread-safe, like the Database. May run inside a caller's
// transaction (Enqueue with the row that refers to the job, for instance).
class JobStore {
 public:
  explicit JobStore(Database& db) : db_(db) {}

  // Adds a queued job. kInvalidArgument for an empty kind or max_attempts <
  // 1.
  StatusOr<JobId> Enqueue(const NewJob& job, Time now);

  StatusOr<std::optional<JobRecord>> Find(JobId id);
  // Newest first. kInvalidArgument for a negative limit or offset.
  StatusOr<std::vector<JobRecord>> List(const JobFilter& filter);
  // Jobs that match the filter, ignoring its limit and offset.
  StatusOr<int64_t> Count(const JobFilter& filter);
  // Number of jobs per (kind, state), for metrics.
  StatusOr<std::map<std::pair<std::string, JobState>, int64_t>>
  CountByKindAndState();

  // Atomically moves the oldest queued job of one of `kinds` whose
  // not_before has passed to running, owned by `worker`, and counts an
  // attempt. nullopt when there is none (also for an empty `kinds`).
  StatusOr<std::optional<JobRecord>> Claim(std::span<const std::string> kinds,
                                           std::string_view worker,
                                           Time now);
  // Claims this one job when it is queued (nullopt otherwise): a command that
  // runs the job it just queued, in its own process.
  StatusOr<std::optional<JobRecord>> ClaimById(JobId id,
                                               std::string_view worker,
                                               Time now);

  // Records that `worker` still runs the job. kFailedPrecondition when the
  // job is no longer running under `worker`.
  Status Heartbeat(JobId id,
                   std::string_view worker,
                   double progress,
                   std::string_view stage,
                   Time now);

  // Ends a running job of `worker` as done, failed or cancelled (anything
  // else is kInvalidArgument). kFailedPrecondition when the job is no longer
  // running under `worker` (it was requeued as orphaned, for instance).
  Status Finish(JobId id,
                std::string_view worker,
                JobState final_state,
                std::string_view result_json,
                std::string_view error_json,
                Time now);

  // Puts a running job of `worker` back in the queue after a failure that
  // may pass: it is claimed again not before `not_before`.
  Status Retry(JobId id,
               std::string_view worker,
               std::string_view error_json,
               Time not_before);

  // Puts a running job of `worker` back in the queue without counting the
  // attempt (the worker is shutting down).
  Status Release(JobId id, std::string_view worker);

  enum class CancelOutcome {
    kCancelled,    // It was queued; it is now cancelled.
    kRequested,    // It is running; its worker will stop it.
    kAlreadyDone,  // It had finished (done, failed or cancelled).
  };
  // kNotFound for an unknown job.
  StatusOr<CancelOutcome> RequestCancel(JobId id, Time now);

  // Of `ids`, the running jobs whose cancellation was requested.
  StatusOr<std::vector<JobId>> CancelRequested(std::span<const JobId> ids);

  // Requeues running jobs whose worker is gone: those whose heartbeat is
  // older than `heartbeat_before` (every running job with nullopt), except
  // those of `except_worker` (the caller's own live jobs). A job that used
  // all its attempts fails instead, and one whose cancel was requested is
  // cancelled.
  StatusOr<RequeueSummary> RequeueOrphans(std::optional<Time> heartbeat_before,
                                          std::string_view except_worker,
                                          Time now);

 private:
  Status ExpectChanged(JobId id, std::string_view what);

  Database& db_;
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_JOB_STORE_H_
