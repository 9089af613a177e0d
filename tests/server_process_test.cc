// rfsurvey serve as a child process that is killed: with SIGKILL in the
// middle of an upload (the client resumes once it is back) and in the middle
// of an ingest job (requeued at restart, then done), and with SIGTERM (a
// graceful exit 0 that puts the running job back in the queue).
#include "tests/testing/server_process.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <thread>

#include "storage/data_dir.h"
#include "storage/job_store.h"
#include "storage/sha256.h"
#include "tests/testing/cutting_proxy.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using ::testing::HasSubstr;
using testing::ServerProcess;

const std::vector<std::string> kServeArgs = {
    "--job-workers", "1", "--shutdown-grace", "10", "--job-retry-base", "0.1"};

uint64_t SpoolBytes(const std::filesystem::path& data_dir) {
  uint64_t total = 0;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(
           data_dir / "spool" / "uploads", ec)) {
    total += e.file_size(ec);
  }
  return total;
}

std::optional<storage::JobRecord> JobInDatabase(
    const std::filesystem::path& data_dir, JobId id) {
  auto dir = storage::DataDir::Open(data_dir, false);
  if (!dir.ok()) return std::nullopt;
  auto job = storage::JobStore(dir->db()).Find(id);
  if (!job.ok()) return std::nullopt;
  return *job;
}

// Uploads a bundle with 8 MiB chunks; returns the ingest job's id.
int64_t UploadForIngest(const std::string& url,
                        const std::string& token,
                        const std::filesystem::path& bundle) {
  httplib::Client c(url);
  c.set_bearer_token_auth(token);
  c.set_read_timeout(60, 0);
  const std::string bytes = testing::ReadFile(bundle);
  const std::string path =
      testing::CreateUpload(c, bytes.size(), storage::Sha256Hex(bytes));
  std::string job;
  for (size_t offset = 0; offset < bytes.size(); offset += 8 << 20) {
    auto res = testing::PatchChunk(
        c, path, offset, std::string_view(bytes).substr(offset, 8 << 20));
    EXPECT_TRUE(res && res->status == 204);
    if (!res) return -1;
    job = res->get_header_value("Rfs-Job");
  }
  EXPECT_FALSE(job.empty());
  return job.empty() ? -1 : std::stoll(job);
}

// Waits until the job runs (its ingest is in progress).
bool WaitUntilRunning(const std::string& url,
                      const std::string& token,
                      int64_t job) {
  httplib::Client c(url);
  c.set_bearer_token_auth(token);
  const auto body = testing::WaitForJob(
      c,
      job,
      [](const nlohmann::json& j) { return j["state"] != "queued"; },
      std::chrono::seconds(20));
  return body.value("state", "") == "running";
}

// Waits until the job has left the queue and its attempts (done or failed);
// returns its last body.
nlohmann::json WaitUntilFinished(const std::string& url,
                                 const std::string& token,
                                 int64_t job) {
  httplib::Client c(url);
  c.set_bearer_token_auth(token);
  return testing::WaitForJob(
      c,
      job,
      [](const nlohmann::json& j) {
        return j["state"] != "queued" && j["state"] != "running";
      },
      std::chrono::seconds(60));
}

class ServerProcessTest : public ::testing::Test {
 protected:
  void SetUp() override {
    data_ = tmp_.path() / "data";
    tokens_ = testing::CreateTokens(data_);
    log_ = tmp_.path() / "serve.log";
  }
  void TearDown() override {
    if (HasFailure()) {
      std::printf("--- serve log ---\n%s\n", testing::ReadFile(log_).c_str());
    }
  }
  void ExpectSameAsDirectIngest(const std::filesystem::path& bundle,
                                const std::string& id) {
    ASSERT_TRUE(testing::DirectIngest(bundle, tmp_.path() / "direct").ok());
    auto uploaded = testing::LoadSurvey(data_, SurveyId(id));
    auto reference = testing::LoadSurvey(tmp_.path() / "direct", SurveyId(id));
    ASSERT_TRUE(uploaded.ok()) << uploaded.status();
    ASSERT_TRUE(reference.ok()) << reference.status();
    EXPECT_EQ(*uploaded, *reference);
  }

  rfs::testing::TempDir tmp_;
  std::filesystem::path data_;
  std::filesystem::path log_;
  testing::Tokens tokens_;
};

TEST_F(ServerProcessTest, SigkillMidUploadThenRestartAndTheClientResumes) {
  const auto bundle = testing::MakeBundle(tmp_.path(), "killed-1", 30);
  const uint64_t size = std::filesystem::file_size(bundle);
  auto server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  // A plain forwarder at 20 MB/s, so the kill lands in the middle; it also
  // lets the restarted server listen on another port.
  testing::CuttingProxy::Options slow;
  slow.cut = false;
  slow.bytes_per_s = 20e6;
  testing::CuttingProxy proxy(server->port(), slow);

  testing::CommandResult upload;
  std::thread client([&] {
    upload =
        testing::RunUpload(bundle,
                           "http://127.0.0.1:" + std::to_string(proxy.port()),
                           tokens_.upload,
                           {"--chunk-size",
                            "1MiB",
                            "--backoff-initial",
                            "0.05",
                            "--backoff-max",
                            "0.5",
                            "--give-up-after",
                            "30"},
                           std::chrono::seconds(120));
  });
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (SpoolBytes(data_) < size * 4 / 10 &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  const uint64_t at_kill = SpoolBytes(data_);
  server->Signal(SIGKILL);
  EXPECT_EQ(server->Wait(std::chrono::seconds(10)), 128 + SIGKILL);
  EXPECT_GT(at_kill, size / 4);
  EXPECT_LT(at_kill, size) << "the kill came too late to test anything";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  proxy.SetTarget(server->port());
  client.join();
  ASSERT_EQ(upload.exit_code, 0) << upload.err;
  EXPECT_THAT(upload.out, HasSubstr("ingested survey killed-1"));
  // It went on from the server's offset: no restart from byte 0.
  EXPECT_THAT(upload.err, HasSubstr(" 0 restarts"));
  EXPECT_THAT(upload.err, ::testing::Not(HasSubstr(" 0 retries")));
  ExpectSameAsDirectIngest(bundle, "killed-1");
}

TEST_F(ServerProcessTest, SigkillDuringAnIngestRequeuesTheJobAtRestart) {
  const auto bundle = testing::MakeBundle(tmp_.path(), "ingest-kill", 90);
  auto server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  const int64_t job = UploadForIngest(server->url(), tokens_.upload, bundle);
  ASSERT_GT(job, 0);
  ASSERT_TRUE(WaitUntilRunning(server->url(), tokens_.analyst, job));
  server->Signal(SIGKILL);
  ASSERT_EQ(server->Wait(std::chrono::seconds(10)), 128 + SIGKILL);
  auto orphan = JobInDatabase(data_, JobId(job));
  ASSERT_TRUE(orphan.has_value());
  ASSERT_EQ(orphan->state, storage::JobState::kRunning)
      << "the ingest finished before the kill; use a bigger bundle";
  EXPECT_EQ(testing::SurveyCount(data_), 0) << "nothing half-stored";

  server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  const auto done = WaitUntilFinished(server->url(), tokens_.analyst, job);
  EXPECT_EQ(done["state"], "done") << done.dump(2);
  EXPECT_EQ(done["attempts"], 2);
  EXPECT_EQ(done["result"]["survey_id"], "ingest-kill");
  ExpectSameAsDirectIngest(bundle, "ingest-kill");
}

TEST_F(ServerProcessTest, SigtermStopsGracefullyAndPutsTheJobBackInTheQueue) {
  const auto bundle = testing::MakeBundle(tmp_.path(), "ingest-term", 90);
  auto server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  const int64_t job = UploadForIngest(server->url(), tokens_.upload, bundle);
  ASSERT_GT(job, 0);
  ASSERT_TRUE(WaitUntilRunning(server->url(), tokens_.analyst, job));
  const auto start = std::chrono::steady_clock::now();
  server->Signal(SIGTERM);
  ASSERT_EQ(server->Wait(std::chrono::seconds(15)), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(8));
  auto released = JobInDatabase(data_, JobId(job));
  ASSERT_TRUE(released.has_value());
  ASSERT_NE(released->state, storage::JobState::kDone)
      << "the ingest finished before SIGTERM arrived; use a bigger bundle";
  EXPECT_EQ(released->state, storage::JobState::kQueued);
  EXPECT_EQ(released->attempts, 0) << "an interrupted attempt is not counted";
  EXPECT_EQ(testing::SurveyCount(data_), 0);
  EXPECT_THAT(testing::ReadFile(log_), HasSubstr("SIGTERM: shutting down"));

  server = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(server, nullptr);
  const auto done = WaitUntilFinished(server->url(), tokens_.analyst, job);
  EXPECT_EQ(done["state"], "done") << done.dump(2);
  EXPECT_EQ(done["attempts"], 1);
  ExpectSameAsDirectIngest(bundle, "ingest-term");
}

TEST_F(ServerProcessTest, ASecondServerOnTheSameDataDirectoryIsRefused) {
  auto first = ServerProcess::Start(data_, 0, kServeArgs, log_);
  ASSERT_NE(first, nullptr);
  const auto second = testing::RunCommand({testing::RfsurveyBinary().string(),
                                           "serve",
                                           "--data",
                                           data_.string(),
                                           "--listen",
                                           "127.0.0.1:0"},
                                          std::chrono::seconds(20));
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_THAT(second.err, HasSubstr("another rfsurvey serve"));
}

}  // namespace
}  // namespace rfs
