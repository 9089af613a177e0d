#include "server/jobs/job_runner.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>

#include "core/encoding.h"
#include "core/time.h"
#include "storage/data_dir.h"

namespace rfs::server::jobs {

using storage::JobRecord;
using storage::JobState;
using storage::JobStore;

struct JobContext::Shared {
  JobId id;
  int attempt = 1;
  nlohmann::json params;
  std::optional<int64_t> owner_token;
  DbPool* pool = nullptr;
  std::atomic<bool> cancel{false};
  std::atomic<bool> shutdown{false};
  std::atomic<bool> lost{false};  // Another worker took the job over.
  mutable std::mutex mu;
  double progress = 0;
  std::string stage;
  std::string error_code;
  nlohmann::json error_details = nlohmann::json::object();
  std::function<void(JobId, double, const std::string&)> on_progress;
};

namespace {

bool IsBusy(const Status& s) {
  return s.code() == StatusCode::kFailedPrecondition &&
         s.message().starts_with("database is busy");
}

bool IsRetryable(const Status& s) {
  return s.code() == StatusCode::kIoError ||
         s.code() == StatusCode::kInternal || IsBusy(s);
}

std::string DefaultErrorCode(const Status& s) {
  switch (s.code()) {
    case StatusCode::kInvalidArgument:
    case StatusCode::kDataLoss:
      return "invalid_input";
    case StatusCode::kNotFound:
      return "not_found";
    case StatusCode::kAlreadyExists:
      return "conflict";
    case StatusCode::kFailedPrecondition:
      return IsBusy(s) ? "unavailable" : "failed_precondition";
    case StatusCode::kResourceExhausted:
      return "resource_exhausted";
    case StatusCode::kUnimplemented:
      return "not_implemented";
    case StatusCode::kCancelled:
      return "cancelled";
    case StatusCode::kIoError:
      return "io_error";
    default:
      return "internal";
  }
}

std::chrono::milliseconds Ms(double seconds) {
  return std::chrono::milliseconds(
      static_cast<int64_t>(std::max(0.0, seconds) * 1000));
}

// The error a failed attempt stores: its code, message and details; an
// internal or storage error's text goes to the log only.
std::string ErrorJson(const JobRecord& job,
                      const JobContext::Shared& shared,
                      const Status& status) {
  std::lock_guard lock(shared.mu);
  nlohmann::json details = shared.error_details;
  if (!status.context().empty()) details["context"] = status.context();
  std::string message = status.message();
  const StatusCode c = status.code();
  if (c == StatusCode::kInternal || c == StatusCode::kIoError) {
    // What failed inside (an exception's text, a file of the server's) is
    // the operator's to read, in the log; the job says where to look.
    spdlog::error(
        "job {} ({}): {}", job.id.value(), job.kind, status.ToString());
    message = std::string(c == StatusCode::kIoError
                              ? "the server could not read or write its storage"
                              : "internal error") +
              "; the server log has the details under job " +
              std::to_string(job.id.value());
    details = nlohmann::json::object();
  }
  return nlohmann::json{{"code",
                         shared.error_code.empty() ? DefaultErrorCode(status)
                                                   : shared.error_code},
                        {"message", message},
                        {"details", details}}
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace

JobId JobContext::id() const { return s_->id; }
int JobContext::attempt() const { return s_->attempt; }
const nlohmann::json& JobContext::params() const { return s_->params; }
std::optional<int64_t> JobContext::owner_token() const {
  return s_->owner_token;
}
DbPool& JobContext::pool() const { return *s_->pool; }
bool JobContext::stop_requested() const {
  return s_->cancel || s_->shutdown || s_->lost;
}
void JobContext::SetProgress(double fraction, std::string stage) {
  std::lock_guard lock(s_->mu);
  s_->progress = std::clamp(fraction, 0.0, 1.0);
  s_->stage = std::move(stage);
  // Under the lock, so that reports reach the listener in order.
  if (s_->on_progress) s_->on_progress(s_->id, s_->progress, s_->stage);
}
void JobContext::SetError(std::string code, nlohmann::json details) {
  std::lock_guard lock(s_->mu);
  s_->error_code = std::move(code);
  s_->error_details = std::move(details);
}

Status JobKindRegistry::Register(JobKind kind) {
  if (kind.name.empty() || !kind.run) {
    return InvalidArgumentError("a job kind needs a name and a run function");
  }
  if (kind.max_attempts < 1) {
    return InvalidArgumentError("max_attempts must be at least 1",
                                "job kind " + kind.name);
  }
  const std::string name = kind.name;
  if (!kinds_.emplace(name, std::move(kind)).second) {
    return AlreadyExistsError("job kind '" + name + "' is already registered");
  }
  return Status::Ok();
}

const JobKind* JobKindRegistry::Find(std::string_view name) const {
  auto it = kinds_.find(name);
  return it == kinds_.end() ? nullptr : &it->second;
}

std::vector<std::string> JobKindRegistry::Names() const {
  std::vector<std::string> out;
  for (const auto& [name, kind] : kinds_) out.push_back(name);
  return out;
}

std::string MakeInstanceId() {
  char host[256] = {};
  if (gethostname(host, sizeof(host) - 1) != 0) host[0] = '\0';
  auto suffix = RandomHex(4);
  return std::string(host[0] != '\0' ? host : "localhost") + ":" +
         std::to_string(getpid()) + ":" + (suffix.ok() ? *suffix : "0");
}

JobRunner::JobRunner(DbPool& pool,
                     const JobKindRegistry& kinds,
                     RunnerOptions options)
    : pool_(pool), kinds_(kinds), options_(std::move(options)) {
  // spdlog's registry is built on first use; build it before the workers
  // log from several threads at once.
  (void)spdlog::default_logger_raw();
}

JobRunner::~JobRunner() {
  if (!detached_) Stop(std::chrono::seconds(60));
}

StatusOr<storage::RequeueSummary> JobRunner::Start() {
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  JobStore store(lease.db());
  RFS_ASSIGN_OR_RETURN(
      storage::RequeueSummary summary,
      store.RequeueOrphans(std::nullopt, options_.instance_id, Now()));
  std::lock_guard lock(mu_);
  started_ = true;
  const int workers = std::max(0, options_.workers);
  threads_alive_ = workers + 1;
  for (int i = 0; i < workers; ++i)
    threads_.emplace_back([this] { WorkerLoop(); });
  threads_.emplace_back([this] { HeartbeatLoop(); });
  return summary;
}

StatusOr<storage::JobRecord> JobRunner::RunNow(JobId id) {
  const JobKind* kind = nullptr;
  std::optional<JobRecord> claimed;
  {
    RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
    JobStore store(lease.db());
    RFS_ASSIGN_OR_RETURN(std::optional<JobRecord> job, store.Find(id));
    if (!job) return NotFoundError("no job " + std::to_string(id.value()));
    kind = kinds_.Find(job->kind);
    if (kind == nullptr) {
      return FailedPreconditionError("this build has no job kind '" +
                                     job->kind + "'");
    }
    RFS_ASSIGN_OR_RETURN(claimed,
                         store.ClaimById(id, options_.instance_id, Now()));
    if (!claimed) {
      return FailedPreconditionError("job " + std::to_string(id.value()) +
                                     " is not queued");
    }
  }
  RunOne(std::move(*claimed), *kind);
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  RFS_ASSIGN_OR_RETURN(std::optional<JobRecord> done,
                       JobStore(lease.db()).Find(id));
  if (!done)
    return NotFoundError("job " + std::to_string(id.value()) + " vanished");
  return std::move(*done);
}

void JobRunner::Notify() {
  {
    std::lock_guard lock(mu_);
    ++generation_;
  }
  wake_.notify_all();
}

bool JobRunner::Cancel(JobId id) {
  std::lock_guard lock(mu_);
  auto it = live_.find(id);
  if (it == live_.end()) return false;
  it->second->cancel = true;
  return true;
}

std::optional<JobRunner::Live> JobRunner::LiveProgress(JobId id) const {
  std::shared_ptr<JobContext::Shared> s;
  {
    std::lock_guard lock(mu_);
    auto it = live_.find(id);
    if (it == live_.end()) return std::nullopt;
    s = it->second;
  }
  std::lock_guard lock(s->mu);
  return Live{s->progress, s->stage};
}

Status JobRunner::WriteWithRetry(
    const std::function<Status(JobStore&)>& write) {
  Status last;
  for (int attempt = 0; attempt < 50; ++attempt) {
    auto lease = pool_.Acquire();
    if (!lease.ok()) {
      last = lease.status();
    } else {
      JobStore store(lease->db());
      last = write(store);
      if (last.ok() || !IsBusy(last)) return last;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return last;
}

StatusOr<std::optional<JobRecord>> JobRunner::ClaimNext(const JobKind** kind) {
  std::lock_guard claim(claim_mu_);
  std::vector<std::string> eligible;
  {
    std::lock_guard lock(mu_);
    for (const std::string& name : kinds_.Names()) {
      const JobKind* k = kinds_.Find(name);
      if (k->max_concurrency == 0 ||
          running_by_kind_[name] < k->max_concurrency) {
        eligible.push_back(name);
      }
    }
  }
  if (eligible.empty()) return std::optional<JobRecord>();
  RFS_ASSIGN_OR_RETURN(DbPool::Lease lease, pool_.Acquire());
  JobStore store(lease.db());
  RFS_ASSIGN_OR_RETURN(std::optional<JobRecord> job,
                       store.Claim(eligible, options_.instance_id, Now()));
  if (job) {
    *kind = kinds_.Find(job->kind);
    std::lock_guard lock(mu_);
    ++running_by_kind_[job->kind];
  }
  return job;
}

void JobRunner::WorkerLoop() {
  while (true) {
    uint64_t seen;
    {
      std::lock_guard lock(mu_);
      if (stopping_) break;
      seen = generation_;
    }
    const JobKind* kind = nullptr;
    auto claimed = ClaimNext(&kind);
    if (claimed.ok() && claimed->has_value() && kind != nullptr) {
      RunOne(std::move(**claimed), *kind);
      continue;
    }
    if (!claimed.ok() && !IsBusy(claimed.status())) {
      spdlog::warn("job runner: cannot claim a job: {}",
                   claimed.status().ToString());
    }
    std::unique_lock lock(mu_);
    wake_.wait_for(lock, Ms(options_.poll_interval_s), [&] {
      return stopping_ || generation_ != seen;
    });
  }
  {
    std::lock_guard lock(mu_);
    --threads_alive_;
  }
  all_done_.notify_all();
}

void JobRunner::RecordOutcome(const JobRecord& job,
                              const JobKind& kind,
                              const JobContext::Shared& shared,
                              const StatusOr<nlohmann::json>& result) {
  const std::string error_json =
      result.ok() ? std::string() : ErrorJson(job, shared, result.status());
  const std::string& worker = options_.instance_id;
  std::optional<JobState> terminal;
  Status written;
  if (shared.lost) {
    spdlog::warn(
        "job {} was taken over by another worker; its outcome is "
        "dropped",
        job.id.value());
  } else if (result.ok()) {
    terminal = JobState::kDone;
    const std::string out = result->dump();
    written = WriteWithRetry([&](JobStore& s) {
      return s.Finish(job.id, worker, JobState::kDone, out, "", Now());
    });
  } else if (shared.shutdown && !shared.cancel) {
    written =
        WriteWithRetry([&](JobStore& s) { return s.Release(job.id, worker); });
    spdlog::info("job {} ({}) interrupted by the shutdown; back in the queue",
                 job.id.value(),
                 job.kind);
  } else if (shared.cancel ||
             result.status().code() == StatusCode::kCancelled) {
    terminal = JobState::kCancelled;
    written = WriteWithRetry([&](JobStore& s) {
      return s.Finish(
          job.id, worker, JobState::kCancelled, "", error_json, Now());
    });
  } else if (IsRetryable(result.status()) && job.attempts < job.max_attempts) {
    const double wait_s =
        options_.retry_base_s * std::pow(2.0, std::max(0, job.attempts - 1));
    const Time not_before = Now() + Duration::FromSeconds(wait_s);
    written = WriteWithRetry([&](JobStore& s) {
      return s.Retry(job.id, worker, error_json, not_before);
    });
    spdlog::warn("job {} ({}) failed ({}); retry in {:.1f} s",
                 job.id.value(),
                 job.kind,
                 result.status().ToString(),
                 wait_s);
  } else {
    terminal = JobState::kFailed;
    written = WriteWithRetry([&](JobStore& s) {
      return s.Finish(job.id, worker, JobState::kFailed, "", error_json, Now());
    });
  }
  if (!written.ok()) {
    spdlog::error("job {}: cannot record its outcome: {}",
                  job.id.value(),
                  written.ToString());
  } else if (terminal) {
    spdlog::info("job {} ({}) {}",
                 job.id.value(),
                 job.kind,
                 storage::JobStateName(*terminal));
    if (kind.on_terminal) {
      auto lease = pool_.Acquire();
      if (lease.ok()) {
        auto record = JobStore(lease->db()).Find(job.id);
        if (record.ok() && record->has_value()) kind.on_terminal(**record);
      }
    }
  }
}

void JobRunner::RunOne(JobRecord job, const JobKind& kind) {
  auto shared = std::make_shared<JobContext::Shared>();
  shared->id = job.id;
  shared->attempt = job.attempts;
  shared->owner_token = job.owner_token;
  shared->pool = &pool_;
  shared->params = nlohmann::json::parse(job.params_json, nullptr, false);
  shared->on_progress = options_.on_progress;
  {
    std::lock_guard lock(mu_);
    if (stopping_) shared->shutdown = true;
    live_[job.id] = shared;
  }
  spdlog::info("job {} ({}) started, attempt {}/{}",
               job.id.value(),
               job.kind,
               job.attempts,
               job.max_attempts);
  JobContext ctx(shared);
  StatusOr<nlohmann::json> result = InternalError("not run");
  if (shared->params.is_discarded()) {
    result = InvalidArgumentError("the job's params are not valid JSON");
  } else {
    try {
      result = kind.run(ctx);
    } catch (const std::exception& e) {
      result = InternalError(std::string("unexpected exception: ") + e.what());
    }
  }
  {
    std::lock_guard lock(mu_);
    live_.erase(job.id);
  }

  RecordOutcome(job, kind, *shared, result);
  {
    std::lock_guard lock(mu_);
    --running_by_kind_[job.kind];
    ++generation_;
  }
  wake_.notify_all();
}

void JobRunner::HeartbeatLoop() {
  storage::OpenOptions fast;
  // Heartbeats are best effort: while an ingest holds the write lock they are
  // skipped rather than queued behind it.
  fast.busy_timeout_ms = 50;
  fast.create_if_missing = false;
  std::optional<storage::Database> db;
  auto last_reap = std::chrono::steady_clock::now();
  while (true) {
    {
      std::unique_lock lock(mu_);
      wake_.wait_for(
          lock, Ms(options_.heartbeat_interval_s), [&] { return stopping_; });
      if (stopping_) break;
    }
    if (!db) {
      auto opened = pool_.location().OpenDatabase(fast);
      if (!opened.ok()) continue;
      db.emplace(std::move(*opened));
    }
    std::vector<std::shared_ptr<JobContext::Shared>> live;
    {
      std::lock_guard lock(mu_);
      for (const auto& [id, s] : live_) live.push_back(s);
    }
    JobStore store(*db);
    std::vector<JobId> ids;
    for (const auto& s : live) {
      double progress;
      std::string stage;
      {
        std::lock_guard lock(s->mu);
        progress = s->progress;
        stage = s->stage;
      }
      const Status beat =
          store.Heartbeat(s->id, options_.instance_id, progress, stage, Now());
      if (!beat.ok() && beat.code() == StatusCode::kFailedPrecondition &&
          !IsBusy(beat)) {
        s->lost = true;
      }
      ids.push_back(s->id);
    }
    auto cancelled = store.CancelRequested(ids);
    if (cancelled.ok()) {
      for (const auto& s : live) {
        for (JobId id : *cancelled) {
          if (id == s->id) s->cancel = true;
        }
      }
    }
    const auto now = std::chrono::steady_clock::now();
    if (now - last_reap >
        Ms(std::clamp(options_.stale_after_s / 4, 1.0, 60.0))) {
      last_reap = now;
      auto reaped = store.RequeueOrphans(
          Now() - Duration::FromSeconds(options_.stale_after_s),
          options_.instance_id,
          Now());
      if (reaped.ok() && !reaped->requeued.empty()) {
        spdlog::warn("requeued {} job(s) whose worker stopped heartbeating",
                     reaped->requeued.size());
        Notify();
      }
    }
  }
  {
    std::lock_guard lock(mu_);
    --threads_alive_;
  }
  all_done_.notify_all();
}

bool JobRunner::Stop(std::chrono::milliseconds grace) {
  std::unique_lock lock(mu_);
  if (!started_ || detached_) return !detached_;
  if (!stopping_) {
    stopping_ = true;
    for (auto& [id, s] : live_) s->shutdown = true;
  }
  lock.unlock();
  wake_.notify_all();
  lock.lock();
  const bool all =
      all_done_.wait_for(lock, grace, [&] { return threads_alive_ == 0; });
  lock.unlock();
  if (all) {
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
    threads_.clear();
    return true;
  }
  for (auto& t : threads_) {
    if (t.joinable()) t.detach();
  }
  threads_.clear();
  detached_ = true;
  return false;
}

}  // namespace rfs::server::jobs
