#include "storage/job_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <set>
#include <thread>

#include "core/testing/test_env.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

Time T(int64_t s) { return Time::FromNs(s * 1'000'000'000); }

class JobStoreTest : public testing::BackendTest {
 protected:
  void SetUp() override { db_.emplace(Open()); }
  Database Open() {
    auto db = OpenScratchDatabase();
    EXPECT_TRUE(db.ok()) << db.status();
    return std::move(*db);
  }
  JobId Enqueue(const std::string& kind, int max_attempts = 3) {
    JobStore store(*db_);
    NewJob job;
    job.kind = kind;
    job.params_json = R"({"n":1})";
    job.max_attempts = max_attempts;
    auto id = store.Enqueue(job, T(1));
    EXPECT_TRUE(id.ok()) << id.status();
    return *id;
  }
  std::optional<Database> db_;
};

RFS_INSTANTIATE_BACKEND_TESTS(JobStoreTest);

const std::vector<std::string> kIngest = {"ingest"};

TEST_P(JobStoreTest, ClaimTakesTheOldestQueuedJobOfTheGivenKinds) {
  const JobId a = Enqueue("ingest");
  const JobId b = Enqueue("run");
  const JobId c = Enqueue("ingest");
  JobStore store(*db_);
  auto first = store.Claim(kIngest, "w1", T(2));
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(first->has_value());
  EXPECT_EQ((*first)->id, a);
  EXPECT_EQ((*first)->state, JobState::kRunning);
  EXPECT_EQ((*first)->worker, "w1");
  EXPECT_EQ((*first)->attempts, 1);
  EXPECT_EQ((*first)->started_at, T(2));
  EXPECT_EQ((*first)->params_json, R"({"n":1})");
  auto second = store.Claim(kIngest, "w2", T(2));
  EXPECT_EQ((*second)->id, c);
  EXPECT_FALSE(store.Claim(kIngest, "w3", T(2))->has_value());
  const std::vector<std::string> run = {"run"};
  EXPECT_EQ((*store.Claim(run, "w3", T(2)))->id, b);
  EXPECT_FALSE(store.Claim({}, "w3", T(2))->has_value());
}

TEST_P(JobStoreTest, ConcurrentClaimsFromManyConnectionsNeverShareAJob) {
  constexpr int kJobs = 40;
  for (int i = 0; i < kJobs; ++i) Enqueue("ingest");
  std::vector<std::vector<JobId>> claimed(4);
  std::vector<std::thread> threads;
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      Database db = Open();
      JobStore store(db);
      while (true) {
        auto job = store.Claim(kIngest, "w" + std::to_string(t), T(2));
        ASSERT_TRUE(job.ok()) << job.status();
        if (!job->has_value()) break;
        claimed[t].push_back((*job)->id);
      }
    });
  }
  for (auto& th : threads) th.join();
  std::set<JobId> all;
  size_t total = 0;
  for (const auto& v : claimed) {
    total += v.size();
    all.insert(v.begin(), v.end());
  }
  EXPECT_EQ(total, static_cast<size_t>(kJobs));
  EXPECT_EQ(all.size(), static_cast<size_t>(kJobs));
}

TEST_P(JobStoreTest, FinishHeartbeatAndRetryAreGuardedByTheWorker) {
  const JobId id = Enqueue("ingest");
  JobStore store(*db_);
  ASSERT_TRUE(store.Claim(kIngest, "w1", T(2))->has_value());
  EXPECT_TRUE(store.Heartbeat(id, "w1", 0.5, "reading", T(3)).ok());
  EXPECT_EQ(store.Heartbeat(id, "w2", 0.5, "x", T(3)).code(),
            StatusCode::kFailedPrecondition);
  auto job = **store.Find(id);
  EXPECT_DOUBLE_EQ(job.progress, 0.5);
  EXPECT_EQ(job.stage, "reading");
  EXPECT_EQ(job.heartbeat_at, T(3));

  // A retry is not claimed before its time.
  ASSERT_TRUE(store.Retry(id, "w1", R"({"code":"busy"})", T(10)).ok());
  EXPECT_FALSE(store.Claim(kIngest, "w1", T(9))->has_value());
  auto again = store.Claim(kIngest, "w1", T(10));
  ASSERT_TRUE(again->has_value());
  EXPECT_EQ((*again)->attempts, 2);
  EXPECT_EQ((*again)->error_json, R"({"code":"busy"})");

  EXPECT_EQ(store.Finish(id, "w9", JobState::kDone, "{}", "", T(11)).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(store.Finish(id, "w1", JobState::kRunning, "", "", T(11)).code(),
            StatusCode::kInvalidArgument);
  ASSERT_TRUE(
      store.Finish(id, "w1", JobState::kDone, R"({"ok":true})", "", T(11))
          .ok());
  job = **store.Find(id);
  EXPECT_EQ(job.state, JobState::kDone);
  EXPECT_EQ(job.result_json, R"({"ok":true})");
  EXPECT_DOUBLE_EQ(job.progress, 1.0);
  EXPECT_EQ(job.finished_at, T(11));
  EXPECT_TRUE(job.worker.empty());
  // A finished job cannot be finished again.
  EXPECT_EQ(store.Finish(id, "w1", JobState::kFailed, "", "{}", T(12)).code(),
            StatusCode::kFailedPrecondition);
}

TEST_P(JobStoreTest, ReleaseDoesNotCountTheAttempt) {
  const JobId id = Enqueue("ingest");
  JobStore store(*db_);
  ASSERT_TRUE(store.Claim(kIngest, "w1", T(2))->has_value());
  ASSERT_TRUE(store.Release(id, "w1").ok());
  auto job = **store.Find(id);
  EXPECT_EQ(job.state, JobState::kQueued);
  EXPECT_EQ(job.attempts, 0);
}

TEST_P(JobStoreTest, CancelQueuedIsImmediateRunningIsRequested) {
  const JobId queued = Enqueue("ingest");
  const JobId running = Enqueue("run");
  JobStore store(*db_);
  const std::vector<std::string> run = {"run"};
  ASSERT_TRUE(store.Claim(run, "w1", T(2))->has_value());
  EXPECT_EQ(*store.RequestCancel(queued, T(3)),
            JobStore::CancelOutcome::kCancelled);
  EXPECT_EQ((*store.Find(queued))->state, JobState::kCancelled);
  EXPECT_EQ(*store.RequestCancel(running, T(3)),
            JobStore::CancelOutcome::kRequested);
  const std::vector<JobId> ids = {queued, running};
  EXPECT_THAT(*store.CancelRequested(ids), ::testing::ElementsAre(running));
  ASSERT_TRUE(
      store.Finish(running, "w1", JobState::kCancelled, "", "", T(4)).ok());
  EXPECT_EQ(*store.RequestCancel(running, T(5)),
            JobStore::CancelOutcome::kAlreadyDone);
  EXPECT_EQ(store.RequestCancel(JobId(999), T(5)).status().code(),
            StatusCode::kNotFound);
}

TEST_P(JobStoreTest, OrphansAreRequeuedFailedOrCancelled) {
  const JobId stale = Enqueue("ingest");
  const JobId fresh = Enqueue("ingest");
  const JobId mine = Enqueue("ingest");
  const JobId exhausted = Enqueue("ingest", /*max_attempts=*/1);
  const JobId cancelling = Enqueue("ingest");
  JobStore store(*db_);
  ASSERT_EQ((*store.Claim(kIngest, "dead", T(2)))->id, stale);
  ASSERT_EQ((*store.Claim(kIngest, "alive", T(2)))->id, fresh);
  ASSERT_EQ((*store.Claim(kIngest, "me", T(2)))->id, mine);
  ASSERT_EQ((*store.Claim(kIngest, "dead", T(2)))->id, exhausted);
  ASSERT_EQ((*store.Claim(kIngest, "dead", T(2)))->id, cancelling);
  ASSERT_TRUE(store.Heartbeat(fresh, "alive", 0, "", T(50)).ok());
  ASSERT_EQ(*store.RequestCancel(cancelling, T(3)),
            JobStore::CancelOutcome::kRequested);

  auto summary = store.RequeueOrphans(T(40), "me", T(60));
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_THAT(summary->requeued, ::testing::ElementsAre(stale));
  EXPECT_THAT(summary->failed, ::testing::ElementsAre(exhausted));
  EXPECT_THAT(summary->cancelled, ::testing::ElementsAre(cancelling));
  EXPECT_EQ((*store.Find(stale))->state, JobState::kQueued);
  EXPECT_EQ((*store.Find(fresh))->state, JobState::kRunning);
  EXPECT_EQ((*store.Find(mine))->state, JobState::kRunning);
  EXPECT_EQ((*store.Find(exhausted))->state, JobState::kFailed);
  EXPECT_THAT((*store.Find(exhausted))->error_json,
              ::testing::HasSubstr("worker_lost"));

  // At startup every running job of a dead server is an orphan.
  auto all = store.RequeueOrphans(std::nullopt, "", T(61));
  ASSERT_TRUE(all.ok());
  EXPECT_THAT(all->requeued, ::testing::ElementsAre(fresh, mine));
}

TEST_P(JobStoreTest, ListsAndCountsWithFilters) {
  Enqueue("ingest");
  Enqueue("run");
  const JobId third = Enqueue("ingest");
  JobStore store(*db_);
  JobFilter f;
  f.kind = "ingest";
  auto list = store.List(f);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 2u);
  EXPECT_EQ((*list)[0].id, third) << "newest first";
  EXPECT_EQ(*store.Count(f), 2);
  f.kind.clear();
  f.state = JobState::kQueued;
  f.limit = 1;
  f.offset = 1;
  EXPECT_EQ(store.List(f)->size(), 1u);
  EXPECT_EQ(*store.Count(f), 3);
  auto counts = store.CountByKindAndState();
  ASSERT_TRUE(counts.ok());
  const std::pair<std::string, JobState> ingest_queued{"ingest",
                                                       JobState::kQueued};
  const std::pair<std::string, JobState> run_queued{"run", JobState::kQueued};
  EXPECT_EQ(counts->at(ingest_queued), 2);
  EXPECT_EQ(counts->at(run_queued), 1);
  f.limit = -1;
  EXPECT_EQ(store.List(f).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store.Enqueue({}, T(1)).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace rfs::storage
