#ifndef RFS_SERVER_JOBS_JOB_RUNNER_H_
#define RFS_SERVER_JOBS_JOB_RUNNER_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "server/db_pool.h"
#include "storage/job_store.h"

namespace rfs::server::jobs {

// What a running job sees: its parameters, a stop flag it must poll between
// units of work, and a way to report progress. Thread-safe.
class JobContext {
 public:
  struct Shared;
  explicit JobContext(std::shared_ptr<Shared> shared) : s_(std::move(shared)) {}

  JobId id() const;
  int attempt() const;  // 1 for the first.
  const nlohmann::json& params() const;
  std::optional<int64_t> owner_token() const;
  DbPool& pool() const;

  // True once the job should stop: its cancellation was requested or the
  // server is shutting down. A job that sees it returns kCancelled (or its
  // result, when it has finished anyway).
  bool stop_requested() const;
  // Progress 0..1 and a stage message ("storing images"): visible at once
  // through the API, and written to the database with the next heartbeat.
  void SetProgress(double fraction, std::string stage);
  // Overrides the error code the job's failure is reported with (default: one
  // derived from the Status code) and adds details.
  void SetError(std::string code, nlohmann::json details);

 private:
  friend class JobRunner;
  std::shared_ptr<Shared> s_;
};

// A kind of job, registered by the module that owns the work (ingest now;
// SLAM runs and fingerprint maps in their issues).
struct JobKind {
  std::string name;
  // Jobs of this kind running at once in one server; 0 for no limit beyond
  // the worker count. The ingest holds SQLite's write lock for a whole
  // bundle, so it has 1.
  int max_concurrency = 0;
  int max_attempts = 3;
  // Does the work; returns the result (stored as the job's result JSON) or
  // an error. kIoError, kInternal and a busy database are retried with
  // exponential backoff until max_attempts; other errors fail the job;
  // kCancelled after stop_requested() cancels it (or, at shutdown, puts it
  // back in the queue).
  std::function<StatusOr<nlohmann::json>(JobContext&)> run;
  // Called once the job is done, failed or cancelled in this server: the
  // place to delete its inputs. May be empty.
  std::function<void(const storage::JobRecord&)> on_terminal;
};

// The job kinds of a server. Not thread-safe: register before the runner
// starts.
class JobKindRegistry {
 public:
  // kInvalidArgument for a kind without a name or run function,
  // kAlreadyExists for a name taken.
  Status Register(JobKind kind);
  const JobKind* Find(std::string_view name) const;
  std::vector<std::string> Names() const;

 private:
  std::map<std::string, JobKind, std::less<>> kinds_;
};

struct RunnerOptions {
  int workers = 2;  // 0: jobs are queued but never run here.
  // Idle workers look for jobs this often (jobs enqueued by this server wake
  // them at once through Notify; the poll finds other processes' jobs).
  double poll_interval_s = 1.0;
  double heartbeat_interval_s = 1.0;
  // A running job of another worker whose heartbeat is older than this is
  // taken as orphaned and requeued.
  double stale_after_s = 300;
  // The first retry waits this long, each further one twice as long.
  double retry_base_s = 2.0;
  // The `worker` column of the jobs this runner claims; unique per process.
  std::string instance_id;
  // Called on every progress report of a job of this runner (from the job's
  // thread), for a command line that shows it. May be empty.
  std::function<void(JobId, double fraction, const std::string& stage)>
      on_progress;
};

// Worker threads that claim jobs from the persistent queue and run them,
// with a per-kind concurrency limit, heartbeats, cancellation and a bounded
// graceful stop. Thread-safe.
class JobRunner {
 public:
  JobRunner(DbPool& pool, const JobKindRegistry& kinds, RunnerOptions options);
  ~JobRunner();
  JobRunner(const JobRunner&) = delete;
  JobRunner& operator=(const JobRunner&) = delete;

  // Requeues the running jobs of any other worker (the caller holds the data
  // directory's lock, so at startup they belong to a server that died), then
  // starts the worker and heartbeat threads.
  StatusOr<storage::RequeueSummary> Start();
  // Wakes an idle worker: a job was enqueued.
  void Notify();
  // Claims the queued job `id` and runs it on the calling thread (Start
  // first, for the heartbeats); returns its record once it is terminal or
  // back in the queue. kFailedPrecondition when the job is not queued.
  StatusOr<storage::JobRecord> RunNow(JobId id);
  // Sets the stop flag of the job when it runs in this process.
  bool Cancel(JobId id);

  struct Live {
    double progress = 0;
    std::string stage;
  };
  // Progress of a job running in this process.
  std::optional<Live> LiveProgress(JobId id) const;

  // Stops claiming, asks running jobs to stop and waits up to `grace` for
  // them; jobs stopped this way go back to the queue without losing an
  // attempt. True when every thread ended in time (the runner may then be
  // destroyed); false leaves threads running, and the process must exit.
  bool Stop(std::chrono::milliseconds grace);

  const std::string& instance_id() const { return options_.instance_id; }

 private:
  void WorkerLoop();
  void HeartbeatLoop();
  void RunOne(storage::JobRecord job, const JobKind& kind);
  // Writes a finished attempt's outcome (done, cancelled, retried, failed or
  // released at shutdown) and calls the kind's on_terminal hook.
  void RecordOutcome(const storage::JobRecord& job,
                     const JobKind& kind,
                     const JobContext::Shared& shared,
                     const StatusOr<nlohmann::json>& result);
  StatusOr<std::optional<storage::JobRecord>> ClaimNext(const JobKind** kind);
  // Retries a queue write while the database is busy (an ingest holds it).
  Status WriteWithRetry(const std::function<Status(storage::JobStore&)>& write);

  DbPool& pool_;
  const JobKindRegistry& kinds_;
  const RunnerOptions options_;

  mutable std::mutex mu_;
  std::condition_variable wake_;
  bool stopping_ = false;
  bool started_ = false;
  uint64_t generation_ = 0;  // Bumped by Notify and when a slot frees.
  std::map<std::string, int> running_by_kind_;
  std::map<JobId, std::shared_ptr<JobContext::Shared>> live_;
  std::mutex claim_mu_;

  std::vector<std::thread> threads_;
  std::atomic<int> threads_alive_{0};
  std::condition_variable all_done_;
  bool detached_ = false;
};

// "host:pid:random", a worker name unique to this process.
std::string MakeInstanceId();

}  // namespace rfs::server::jobs

#endif  // RFS_SERVER_JOBS_JOB_RUNNER_H_
