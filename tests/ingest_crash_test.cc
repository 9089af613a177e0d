// An ingest killed with SIGKILL at any moment leaves a database that opens,
// passes PRAGMA integrity_check, and holds the whole survey or none of it.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <thread>

#include "core/testing/test_env.h"
#include "ingest/testing/synthetic_bundle.h"
#include "storage/data_dir.h"
#include "storage/survey_store.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

TEST(IngestCrashTest, SigkillLeavesWholeSurveyOrNone) {
  rfs::testing::TempDir tmp;
  ingest::testing::SyntheticOptions o;
  o.frames = 150;
  o.rgb_bytes = 60'000;
  o.depth_bytes = 150'000;
  o.duration_s = 60;
  o.survey_id = "crash-1";
  const auto bundle = tmp.path() / "crash.tar";
  ASSERT_TRUE(ingest::testing::WriteSyntheticBundle(
                  ingest::testing::MakeSyntheticSurvey(o), bundle)
                  .ok());
  const std::string binary = testing::RfsurveyBinary().string();

  // The uninterrupted ingest takes this long; kills are spread over it.
  const auto start = std::chrono::steady_clock::now();
  auto full = testing::RunCommand({binary,
                                   "ingest",
                                   bundle.string(),
                                   "--data",
                                   (tmp.path() / "ref").string()});
  ASSERT_EQ(full.exit_code, 0) << full.err;
  const double full_ms = std::chrono::duration<double, std::milli>(
                             std::chrono::steady_clock::now() - start)
                             .count();
  auto ref_dir = storage::DataDir::Open(tmp.path() / "ref", false);
  ASSERT_TRUE(ref_dir.ok());
  storage::SurveyStore ref_store(ref_dir->db());
  const auto expected = **ref_store.Find(SurveyId("crash-1"));

  int complete = 0, empty = 0;
  const int kKills = 8;
  for (int k = 0; k < kKills; ++k) {
    const auto data = tmp.path() / ("data-" + std::to_string(k));
    const pid_t pid = testing::SpawnCommand(
        {binary, "ingest", bundle.string(), "--data", data.string()});
    const double delay_ms = full_ms * (k + 0.5) / kKills;
    std::this_thread::sleep_for(
        std::chrono::microseconds(static_cast<int64_t>(delay_ms * 1000)));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    if (!std::filesystem::exists(data / "rfsurvey.db")) {
      ++empty;  // Killed before the database was created.
      continue;
    }
    auto dir = storage::DataDir::Open(data, false);
    ASSERT_TRUE(dir.ok()) << "kill " << k << ": " << dir.status();
    auto check = dir->db().Prepare("PRAGMA integrity_check");
    ASSERT_TRUE(check.ok());
    ASSERT_TRUE(*check->Step());
    EXPECT_EQ(check->ColumnText(0), "ok")
        << "kill " << k << " after " << delay_ms << " ms";
    storage::SurveyStore store(dir->db());
    auto found = store.Find(SurveyId("crash-1"));
    ASSERT_TRUE(found.ok()) << found.status();
    if (!found->has_value()) {
      EXPECT_EQ(*dir->db().QueryInt64("SELECT COUNT(*) FROM frames"), 0);
      EXPECT_EQ(*dir->db().QueryInt64("SELECT COUNT(*) FROM odometry"), 0);
      ++empty;
    } else {
      auto got = **found;
      got.ingested_at = expected.ingested_at;
      EXPECT_EQ(got, expected);
      EXPECT_EQ(*dir->db().QueryInt64("SELECT COUNT(*) FROM frames"), 150);
      ++complete;
    }
    // Whatever the kill interrupted, a new ingest finishes the job.
    auto retry = testing::RunCommand(
        {binary, "ingest", bundle.string(), "--data", data.string()});
    EXPECT_EQ(retry.exit_code, 0) << retry.err;
    std::filesystem::remove_all(data);
  }
  EXPECT_EQ(complete + empty, kKills);
  // Spread over the whole ingest, some kills must land before the commit, or
  // nothing was tested.
  EXPECT_GE(empty, 1) << "no kill interrupted the ingest";
  std::printf(
      "uninterrupted ingest %.0f ms; %d kills left no survey, %d the whole "
      "survey\n",
      full_ms,
      empty,
      complete);
}

}  // namespace
}  // namespace rfs
