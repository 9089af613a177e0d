#include "server/jobs/job_runner.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <thread>

#include "core/testing/test_env.h"
#include "storage/data_dir.h"
#include "storage/testing/scratch_database.h"

namespace rfs::server::jobs {
namespace {

using storage::JobRecord;
using storage::JobState;
using storage::JobStore;

class JobRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto dir = storage::DataDir::Open(
        tmp_.path(), true, storage::testing::ScratchOpenOptions());
    ASSERT_TRUE(dir.ok()) << dir.status();
    pool_ =
        std::make_unique<DbPool>(storage::StoreLocation::Directory(tmp_.path()),
                                 storage::testing::ScratchOpenOptions());
  }
  RunnerOptions Options(int workers = 2) {
    RunnerOptions o;
    o.workers = workers;
    o.poll_interval_s = 0.02;
    o.heartbeat_interval_s = 0.05;
    o.retry_base_s = 0.01;
    o.instance_id = "test-runner";
    return o;
  }
  JobId Enqueue(const std::string& kind, int max_attempts = 3) {
    auto lease = pool_->Acquire();
    EXPECT_TRUE(lease.ok());
    storage::NewJob job;
    job.kind = kind;
    job.max_attempts = max_attempts;
    auto id = JobStore(lease->db()).Enqueue(job, Time::FromNs(1));
    EXPECT_TRUE(id.ok());
    return *id;
  }
  JobRecord Find(JobId id) {
    auto lease = pool_->Acquire();
    return **JobStore(lease->db()).Find(id);
  }
  JobRecord WaitFor(JobId id, const std::function<bool(const JobRecord&)>& f) {
    const auto deadline =
        std::chrono::steady_clock::now() + std::chrono::seconds(10);
    JobRecord r = Find(id);
    while (!f(r) && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      r = Find(id);
    }
    return r;
  }
  static bool Ended(const JobRecord& r) { return storage::IsTerminal(r.state); }

  rfs::testing::TempDir tmp_;
  std::unique_ptr<DbPool> pool_;
  JobKindRegistry kinds_;
};

// Sleeps, counting how many of its kind run at once.
JobKind Sleeper(const std::string& name,
                int limit,
                std::atomic<int>& now,
                std::atomic<int>& peak) {
  JobKind k;
  k.name = name;
  k.max_concurrency = limit;
  k.run = [&now, &peak](JobContext&) -> StatusOr<nlohmann::json> {
    const int n = ++now;
    int p = peak;
    while (n > p && !peak.compare_exchange_weak(p, n)) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    --now;
    return nlohmann::json{{"ok", true}};
  };
  return k;
}

TEST_F(JobRunnerTest, RunsJobsWithinEachKindsConcurrencyLimit) {
  std::atomic<int> a_now{0}, a_peak{0}, b_now{0}, b_peak{0};
  ASSERT_TRUE(kinds_.Register(Sleeper("serial", 1, a_now, a_peak)).ok());
  ASSERT_TRUE(kinds_.Register(Sleeper("parallel", 0, b_now, b_peak)).ok());
  std::vector<JobId> ids;
  for (int i = 0; i < 4; ++i) ids.push_back(Enqueue("serial"));
  for (int i = 0; i < 3; ++i) ids.push_back(Enqueue("parallel"));
  JobRunner runner(*pool_, kinds_, Options(4));
  ASSERT_TRUE(runner.Start().ok());
  for (JobId id : ids) {
    const JobRecord r = WaitFor(id, Ended);
    EXPECT_EQ(r.state, JobState::kDone);
    EXPECT_EQ(r.result_json, R"({"ok":true})");
    EXPECT_EQ(r.attempts, 1);
  }
  EXPECT_EQ(a_peak, 1) << "the serial kind never ran twice at once";
  EXPECT_GE(b_peak, 2) << "the other kind used the free workers";
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
}

TEST_F(JobRunnerTest, RetriesTransientFailuresAndFailsOthersAtOnce) {
  std::atomic<int> calls{0};
  JobKind flaky;
  flaky.name = "flaky";
  flaky.run = [&calls](JobContext& ctx) -> StatusOr<nlohmann::json> {
    ++calls;
    if (ctx.attempt() == 1) return IoError("disk hiccup");
    return nlohmann::json{{"attempt", ctx.attempt()}};
  };
  JobKind bad;
  bad.name = "bad";
  bad.run = [](JobContext& ctx) -> StatusOr<nlohmann::json> {
    ctx.SetError("invalid_bundle", {{"problems", {"wifi.csv:3: no"}}});
    return InvalidArgumentError("the bundle is bad");
  };
  JobKind broken;
  broken.name = "broken";
  broken.max_attempts = 2;
  broken.run = [](JobContext&) -> StatusOr<nlohmann::json> {
    return IoError("always");
  };
  ASSERT_TRUE(kinds_.Register(std::move(flaky)).ok());
  ASSERT_TRUE(kinds_.Register(std::move(bad)).ok());
  ASSERT_TRUE(kinds_.Register(std::move(broken)).ok());
  const JobId f = Enqueue("flaky");
  const JobId b = Enqueue("bad");
  const JobId x = Enqueue("broken", 2);
  JobRunner runner(*pool_, kinds_, Options());
  ASSERT_TRUE(runner.Start().ok());
  const JobRecord rf = WaitFor(f, Ended);
  EXPECT_EQ(rf.state, JobState::kDone);
  EXPECT_EQ(rf.attempts, 2);
  EXPECT_EQ(rf.result_json, R"({"attempt":2})");
  // The storage's own words go to the log; the job names where to look.
  EXPECT_THAT(rf.error_json,
              ::testing::HasSubstr("could not read or write its storage"));
  EXPECT_THAT(rf.error_json, ::testing::Not(::testing::HasSubstr("hiccup")));
  EXPECT_THAT(rf.error_json,
              ::testing::HasSubstr("under job " + std::to_string(f.value())));
  const JobRecord rb = WaitFor(b, Ended);
  EXPECT_EQ(rb.state, JobState::kFailed);
  EXPECT_EQ(rb.attempts, 1);
  const auto error = nlohmann::json::parse(rb.error_json);
  EXPECT_EQ(error["code"], "invalid_bundle");
  EXPECT_EQ(error["message"], "the bundle is bad");
  EXPECT_EQ(error["details"]["problems"][0], "wifi.csv:3: no");
  const JobRecord rx = WaitFor(x, Ended);
  EXPECT_EQ(rx.state, JobState::kFailed);
  EXPECT_EQ(rx.attempts, 2);
  EXPECT_EQ(nlohmann::json::parse(rx.error_json)["code"], "io_error");
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
}

JobKind UntilStopped(std::atomic<bool>& started) {
  JobKind k;
  k.name = "until_stopped";
  k.run = [&started](JobContext& ctx) -> StatusOr<nlohmann::json> {
    ctx.SetProgress(0.5, "half way");
    started = true;
    while (!ctx.stop_requested()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return CancelledError("stopped");
  };
  return k;
}

TEST_F(JobRunnerTest, HeartbeatsCarryProgressAndCancelStopsTheJob) {
  std::atomic<bool> started{false};
  ASSERT_TRUE(kinds_.Register(UntilStopped(started)).ok());
  const JobId id = Enqueue("until_stopped");
  JobRunner runner(*pool_, kinds_, Options());
  ASSERT_TRUE(runner.Start().ok());
  const JobRecord beating =
      WaitFor(id, [](const JobRecord& r) { return r.stage == "half way"; });
  EXPECT_EQ(beating.state, JobState::kRunning);
  EXPECT_DOUBLE_EQ(beating.progress, 0.5);
  EXPECT_EQ(beating.worker, "test-runner");
  ASSERT_TRUE(runner.LiveProgress(id).has_value());
  EXPECT_EQ(runner.LiveProgress(id)->stage, "half way");
  EXPECT_TRUE(runner.Cancel(id));
  const JobRecord r = WaitFor(id, Ended);
  EXPECT_EQ(r.state, JobState::kCancelled);
  EXPECT_FALSE(runner.LiveProgress(id).has_value());
  EXPECT_FALSE(runner.Cancel(id));
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
}

TEST_F(JobRunnerTest, ACancelRequestedInTheDatabaseReachesTheWorker) {
  std::atomic<bool> started{false};
  ASSERT_TRUE(kinds_.Register(UntilStopped(started)).ok());
  const JobId id = Enqueue("until_stopped");
  JobRunner runner(*pool_, kinds_, Options());
  ASSERT_TRUE(runner.Start().ok());
  WaitFor(id, [&](const JobRecord&) { return started.load(); });
  {
    auto lease = pool_->Acquire();
    ASSERT_EQ(*JobStore(lease->db()).RequestCancel(id, Time::FromNs(5)),
              JobStore::CancelOutcome::kRequested);
  }
  EXPECT_EQ(WaitFor(id, Ended).state, JobState::kCancelled);
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
}

TEST_F(JobRunnerTest, StopPutsRunningJobsBackWithoutCountingTheAttempt) {
  std::atomic<bool> started{false};
  ASSERT_TRUE(kinds_.Register(UntilStopped(started)).ok());
  const JobId id = Enqueue("until_stopped");
  JobRunner runner(*pool_, kinds_, Options());
  ASSERT_TRUE(runner.Start().ok());
  WaitFor(id, [&](const JobRecord&) { return started.load(); });
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
  const JobRecord r = Find(id);
  EXPECT_EQ(r.state, JobState::kQueued);
  EXPECT_EQ(r.attempts, 0);
}

TEST_F(JobRunnerTest, StartRequeuesJobsADeadServerLeftRunning) {
  std::atomic<int> now{0}, peak{0};
  ASSERT_TRUE(kinds_.Register(Sleeper("work", 0, now, peak)).ok());
  const JobId id = Enqueue("work");
  {
    auto lease = pool_->Acquire();
    const std::vector<std::string> kinds = {"work"};
    ASSERT_TRUE(JobStore(lease->db())
                    .Claim(kinds, "dead-server", Time::FromNs(2))
                    ->has_value());
  }
  JobRunner runner(*pool_, kinds_, Options());
  auto summary = runner.Start();
  ASSERT_TRUE(summary.ok());
  EXPECT_THAT(summary->requeued, ::testing::ElementsAre(id));
  const JobRecord r = WaitFor(id, Ended);
  EXPECT_EQ(r.state, JobState::kDone);
  EXPECT_EQ(r.attempts, 2);
  EXPECT_TRUE(runner.Stop(std::chrono::seconds(5)));
}

TEST_F(JobRunnerTest, RegistryRefusesIncompleteAndDuplicateKinds) {
  EXPECT_EQ(kinds_.Register({}).code(), StatusCode::kInvalidArgument);
  JobKind k;
  k.name = "k";
  k.run = [](JobContext&) -> StatusOr<nlohmann::json> { return nullptr; };
  EXPECT_TRUE(kinds_.Register(k).ok());
  EXPECT_EQ(kinds_.Register(k).code(), StatusCode::kAlreadyExists);
  EXPECT_NE(kinds_.Find("k"), nullptr);
  EXPECT_EQ(kinds_.Find("nope"), nullptr);
}

}  // namespace
}  // namespace rfs::server::jobs
