// rfsurvey on the shared stores, PostgreSQL and S3, both real servers started
// here (PostgreSQL 15, OpenStack Swift with s3api): a survey ingested, run and
// mapped there gives what the embedded store gives, byte for byte; `gc`
// finds nothing to delete that a row names; `migrate` copies an embedded data
// directory, resumes, and the migrated server answers /locate as the
// original does.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/testing/test_env.h"
#include "ingest/testing/synthetic_bundle.h"
#include "storage/data_dir.h"
#include "storage/object_gc.h"
#include "storage/survey_store.h"
#include "storage/testing/postgres_server.h"
#include "storage/testing/swift_server.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_process.h"
#include "tests/testing/sim_ingest.h"

// After Eigen (through the stores): its <resolv.h> defines _res, a name Eigen
// uses.
#include <httplib.h>

namespace rfs {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using storage::testing::PostgresServer;
using storage::testing::SwiftServer;
using ::testing::HasSubstr;
using testing::RfsurveyBinary;
using testing::RunCommand;

constexpr char kBucket[] = "rfsurvey";

struct Shared {
  std::unique_ptr<SwiftServer> swift;
  PostgresServer* postgres = nullptr;
  rfs::testing::TempDir tmp;
  fs::path bundle;
  fs::path embedded;  // The survey ingested into a data directory.
  std::string survey_id;
};

Shared* shared = nullptr;

class SharedStoresTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    shared = new Shared;
    auto pg = PostgresServer::Shared();
    ASSERT_TRUE(pg.ok()) << pg.status();
    shared->postgres = *pg;
    auto swift = SwiftServer::Start();
    ASSERT_TRUE(swift.ok()) << swift.status();
    shared->swift = std::move(*swift);
    ASSERT_TRUE(shared->swift->CreateBucket(kBucket).ok());
    ::setenv("AWS_ACCESS_KEY_ID", SwiftServer::kAccessKey, 1);
    ::setenv("AWS_SECRET_ACCESS_KEY", SwiftServer::kSecret, 1);
    shared->bundle = shared->tmp.path() / "survey.tar";
    shared->embedded = shared->tmp.path() / "embedded";
    auto sim = testing::SimulateAndIngest(
        testing::SmallOfficeSurvey(60, 4), shared->bundle, shared->embedded);
    ASSERT_TRUE(sim.ok()) << sim.status();
    shared->survey_id = sim->survey_id;
  }
  static void TearDownTestSuite() {
    delete shared;
    shared = nullptr;
  }
  void SetUp() override {
    ASSERT_NE(shared, nullptr);
    ASSERT_NE(shared->postgres, nullptr);
    ASSERT_NE(shared->swift, nullptr);
  }

  static std::string Bin() { return RfsurveyBinary().string(); }

  // The flags of a shared location: a new database and a prefix of its own.
  static std::vector<std::string> SharedFlags(const std::string& name) {
    auto url = shared->postgres->CreateDatabase(name);
    EXPECT_TRUE(url.ok()) << url.status();
    return {"--db",
            url.ok() ? *url : "postgresql://unavailable",
            "--objects",
            std::string("s3://") + kBucket + "/" + name,
            "--s3-endpoint",
            shared->swift->endpoint_url()};
  }

  static testing::CommandResult Rfs(std::vector<std::string> args,
                                    const std::vector<std::string>& where) {
    args.insert(args.begin(), Bin());
    args.insert(args.end(), where.begin(), where.end());
    return RunCommand(args, std::chrono::seconds(300));
  }

  static std::vector<std::string> Embedded() {
    return {"--data", shared->embedded.string()};
  }

  // `run` then `fingerprint build` on a store: the run's and the map's ids.
  static std::pair<std::string, std::string> RunAndMap(
      const std::vector<std::string>& where) {
    auto run = Rfs({"run",
                    "--survey",
                    shared->survey_id,
                    "--variant",
                    "odometry+bearing",
                    "--seed",
                    "3",
                    "--quiet"},
                   where);
    EXPECT_EQ(run.exit_code, 0) << run.err;
    std::string run_id = run.out.substr(0, run.out.find('\n'));
    auto map = Rfs({"fingerprint", "build", "--run", run_id, "--quiet"}, where);
    EXPECT_EQ(map.exit_code, 0) << map.err;
    return {run_id, map.out.substr(0, map.out.find('\n'))};
  }
};

TEST_F(SharedStoresTest, ASurveyOnPostgresAndS3GivesTheEmbeddedResults) {
  const std::vector<std::string> where = SharedFlags("ingested");
  std::vector<std::string> ingest_where = where;
  ingest_where.push_back("--data");
  ingest_where.push_back((shared->tmp.path() / "work").string());
  auto ingest = Rfs({"ingest", shared->bundle.string()}, ingest_where);
  ASSERT_EQ(ingest.exit_code, 0) << ingest.err;
  EXPECT_THAT(ingest.out, HasSubstr("ingested survey " + shared->survey_id));

  // No --data at all: the metadata and the objects are both elsewhere.
  auto listed = Rfs({"surveys"}, where);
  ASSERT_EQ(listed.exit_code, 0) << listed.err;
  EXPECT_EQ(listed.out, Rfs({"surveys"}, Embedded()).out);

  const auto [run, map] = RunAndMap(where);
  const auto [embedded_run, embedded_map] = RunAndMap(Embedded());
  const fs::path out = shared->tmp.path();
  for (const auto& [store, id, name] :
       {std::tuple(where, run, "shared"),
        std::tuple(Embedded(), embedded_run, "embedded")}) {
    auto e = Rfs({"export",
                  "trajectory",
                  id,
                  "--format",
                  "csv",
                  "-o",
                  (out / (std::string(name) + ".csv")).string()},
                 store);
    ASSERT_EQ(e.exit_code, 0) << e.err;
  }
  const std::string trajectory = testing::ReadFile(out / "shared.csv");
  EXPECT_GT(trajectory.size(), 1000u);
  EXPECT_EQ(trajectory, testing::ReadFile(out / "embedded.csv"));
  for (const auto& [store, id, name] :
       {std::tuple(where, map, "shared"),
        std::tuple(Embedded(), embedded_map, "embedded")}) {
    auto e = Rfs({"fingerprint",
                  "export",
                  id,
                  "-o",
                  (out / (std::string(name) + ".map.json")).string()},
                 store);
    ASSERT_EQ(e.exit_code, 0) << e.err;
  }
  EXPECT_EQ(testing::ReadFile(out / "shared.map.json"),
            testing::ReadFile(out / "embedded.map.json"));

  // Every object a frame names is kept, however short the grace.
  auto gc = Rfs({"gc", "--grace-hours", "0"}, where);
  ASSERT_EQ(gc.exit_code, 0) << gc.err;
  EXPECT_THAT(gc.out, HasSubstr("removed 0 (0.0 MB)"));
}

TEST_F(SharedStoresTest, AWrongSecretIsRefusedNamingTheEndpointAndBucket) {
  ::setenv("AWS_SECRET_ACCESS_KEY", "not-the-secret", 1);
  auto r = Rfs({"surveys"}, SharedFlags("wrong-secret"));
  ::setenv("AWS_SECRET_ACCESS_KEY", SwiftServer::kSecret, 1);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("SignatureDoesNotMatch"));
  EXPECT_THAT(r.err, HasSubstr(shared->swift->endpoint_url()));
  EXPECT_THAT(r.err, HasSubstr(kBucket));
}

// The survey's frame count and whether every object they name is in the
// store, or nullopt when the survey is not there.
std::optional<std::pair<int64_t, bool>> StoredSurvey(
    const storage::StoreLocation& where, const std::string& id) {
  auto dir = storage::DataDir::Open(where, /*create=*/false);
  EXPECT_TRUE(dir.ok()) << dir.status();
  if (!dir.ok()) return std::nullopt;
  auto found = storage::SurveyStore(dir->db()).Find(SurveyId(id));
  EXPECT_TRUE(found.ok()) << found.status();
  std::set<std::string> objects;
  EXPECT_TRUE(dir->frames()
                  .ForEachObject([&](const storage::StoredObject& o) {
                    objects.insert(o.sha256);
                    return Status::Ok();
                  })
                  .ok());
  auto names = storage::ReferencedObjects(dir->db());
  EXPECT_TRUE(names.ok()) << names.status();
  bool all_there = true;
  for (const std::string& name :
       names.ok() ? *names : std::vector<std::string>{})
    all_there &= objects.contains(name);
  const int64_t frames = *dir->db().QueryInt64("SELECT COUNT(*) FROM frames");
  if (!found.ok() || !found->has_value()) {
    EXPECT_EQ(frames, 0) << "frames of a survey that is not there";
    return std::nullopt;
  }
  return std::make_pair(frames, all_there);
}

storage::StoreLocation LocationOf(const std::vector<std::string>& flags) {
  storage::StoreLocation l;
  l.db = flags[1];
  l.objects = flags[3];
  l.s3_endpoint = flags[5];
  return l;
}

TEST_F(SharedStoresTest, SigkillDuringAnIngestLeavesTheSurveyWholeOrAbsent) {
  ingest::testing::SyntheticOptions o;
  o.frames = 120;
  o.rgb_bytes = 60'000;
  o.depth_bytes = 150'000;
  o.duration_s = 40;
  o.survey_id = "crash-shared";
  const fs::path bundle = shared->tmp.path() / "crash.tar";
  ASSERT_TRUE(ingest::testing::WriteSyntheticBundle(
                  ingest::testing::MakeSyntheticSurvey(o), bundle)
                  .ok());
  const auto start = std::chrono::steady_clock::now();
  const std::vector<std::string> reference = SharedFlags("crash-ref");
  auto full = Rfs({"ingest", bundle.string()}, reference);
  ASSERT_EQ(full.exit_code, 0) << full.err;
  const double full_ms = std::chrono::duration<double, std::milli>(
                             std::chrono::steady_clock::now() - start)
                             .count();
  int whole = 0, absent = 0;
  constexpr int kKills = 4;
  for (int k = 0; k < kKills; ++k) {
    const std::vector<std::string> where =
        SharedFlags("crash-" + std::to_string(k));
    std::vector<std::string> argv = {Bin(), "ingest", bundle.string()};
    argv.insert(argv.end(), where.begin(), where.end());
    const pid_t pid = testing::SpawnCommand(argv);
    std::this_thread::sleep_for(std::chrono::microseconds(
        static_cast<int64_t>(full_ms * 1000 * (k + 0.5) / kKills)));
    ::kill(pid, SIGKILL);
    int status = 0;
    ::waitpid(pid, &status, 0);
    const auto stored = StoredSurvey(LocationOf(where), o.survey_id);
    if (stored) {
      EXPECT_EQ(stored->first, 120) << "kill " << k;
      EXPECT_TRUE(stored->second)
          << "kill " << k << ": a frame's object is missing";
      ++whole;
    } else {
      ++absent;
    }
    auto again = Rfs({"ingest", bundle.string()}, where);
    EXPECT_EQ(again.exit_code, 0) << again.err;
    const auto after = StoredSurvey(LocationOf(where), o.survey_id);
    ASSERT_TRUE(after.has_value());
    EXPECT_EQ(after->first, 120);
    EXPECT_TRUE(after->second);
  }
  EXPECT_GE(absent, 1) << "no kill interrupted the ingest";
  std::printf(
      "ingest into PostgreSQL + S3 %.0f ms; %d kills left no survey, "
      "%d the whole survey\n",
      full_ms,
      absent,
      whole);
}

TEST_F(SharedStoresTest, AnIngestJobOutlivesTheObjectStoreGoingAway) {
  const std::vector<std::string> where = SharedFlags("outage");
  std::vector<std::string> argv = {
      Bin(),
      "serve",
      "--listen",
      "127.0.0.1:0",
      "--data",
      (shared->tmp.path() / "outage-node").string(),
      "--job-retry-base",
      "0.5"};
  argv.insert(argv.end(), where.begin(), where.end());
  auto token =
      Rfs({"token", "create", "--scope", "upload", "--name", "robot"}, where);
  ASSERT_EQ(token.exit_code, 0) << token.err;
  const std::string secret = token.out.substr(0, token.out.find('\n'));
  auto node =
      testing::ServerProcess::Launch(argv, shared->tmp.path() / "outage.log");
  ASSERT_NE(node, nullptr) << testing::ReadFile(shared->tmp.path() /
                                                "outage.log");
  ASSERT_TRUE(shared->swift->StopObjectServer().ok());
  auto upload = testing::RunUpload(
      shared->bundle, node->url(), secret, {"--no-wait", "--quiet"});
  ASSERT_EQ(upload.exit_code, 0) << upload.err;

  // The first attempt fails with the store away; nothing is visible.
  auto db = storage::Database::OpenUrl(where[1]);
  ASSERT_TRUE(db.ok()) << db.status();
  std::string error;
  for (int i = 0; i < 240 && error.empty(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    auto stmt = db->Prepare(
        "SELECT error_json FROM jobs WHERE kind = 'ingest' AND attempts >= 1 "
        "AND error_json IS NOT NULL");
    ASSERT_TRUE(stmt.ok());
    if (*stmt->Step()) error = std::string(stmt->ColumnText(0));
  }
  // The job says where to look; the log names the store.
  EXPECT_THAT(error, HasSubstr("could not read or write its storage"));
  EXPECT_THAT(error, ::testing::Not(HasSubstr("invalid_bundle")));
  EXPECT_THAT(testing::ReadFile(shared->tmp.path() / "outage.log"),
              HasSubstr("object store unavailable"));
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM surveys"), 0);
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM frames"), 0);

  ASSERT_TRUE(shared->swift->StartObjectServer().ok());
  std::string state;
  for (int i = 0; i < 240 && state != "done" && state != "failed"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    auto stmt = db->Prepare("SELECT state FROM jobs WHERE kind = 'ingest'");
    ASSERT_TRUE(stmt.ok());
    if (*stmt->Step()) state = std::string(stmt->ColumnText(0));
  }
  ASSERT_EQ(state, "done") << testing::ReadFile(shared->tmp.path() /
                                                "outage.log");
  const auto stored = StoredSurvey(LocationOf(where), shared->survey_id);
  ASSERT_TRUE(stored.has_value());
  EXPECT_GT(stored->first, 100);
  EXPECT_TRUE(stored->second);
}

// /locate on `server` with the survey's first WiFi scans as the query.
json Locate(const std::string& url,
            const std::string& token,
            const std::string& map,
            const json& readings) {
  httplib::Client c(url);
  c.set_bearer_token_auth(token);
  auto res =
      c.Post("/api/v1/locate",
             json{{"map", std::stoll(map)}, {"readings", readings}}.dump(),
             "application/json");
  if (!res) return json{{"error", "no answer"}};
  return json{{"status", res->status}, {"body", json::parse(res->body)}};
}

json FirstReadings(const fs::path& data, int scans) {
  auto dir = storage::DataDir::Open(data, /*create=*/false);
  EXPECT_TRUE(dir.ok()) << dir.status();
  json readings = json::array();
  if (!dir.ok()) return readings;
  int seen = 0;
  EXPECT_TRUE(storage::SurveyStore(dir->db())
                  .ForEach<streams::Wifi>(
                      SurveyId(shared->survey_id),
                      {},
                      [&](std::span<const WifiScan> batch) {
                        for (const WifiScan& s : batch) {
                          if (seen++ >= scans) break;
                          for (const WifiReading& r : s.readings) {
                            readings.push_back(
                                {{"bssid", r.bssid.ToString()},
                                 {"rssi_dbm", r.rssi_dbm},
                                 {"t", static_cast<double>(s.t.ns()) / 1e9}});
                          }
                        }
                        return Status::Ok();
                      })
                  .ok());
  return readings;
}

TEST_F(SharedStoresTest, MigrateCopiesResumesAndTheCopyAnswersAlike) {
  // The embedded store gets a run, a map and a token of its own.
  const fs::path source = shared->tmp.path() / "to-migrate";
  auto sim = testing::SimulateAndIngest(
      testing::SmallOfficeSurvey(60, 4), shared->tmp.path() / "m.tar", source);
  ASSERT_TRUE(sim.ok()) << sim.status();
  const std::vector<std::string> from = {"--data", source.string()};
  const auto [run, map] = RunAndMap(from);
  auto token =
      Rfs({"token", "create", "--scope", "analyst", "--name", "a"}, from);
  ASSERT_EQ(token.exit_code, 0) << token.err;
  const std::string secret = token.out.substr(0, token.out.find('\n'));

  std::vector<std::string> to = SharedFlags("migrated");
  std::vector<std::string> migrate_args = {
      "migrate", "--from", "sqlite:" + source.string()};
  to[0] = "--to";  // --db URL becomes --to URL.
  auto first = Rfs(migrate_args, to);
  ASSERT_EQ(first.exit_code, 0) << first.err;
  EXPECT_THAT(first.err, HasSubstr("objects"));  // The progress lines.
  EXPECT_THAT(first.out, HasSubstr("verified by SHA-256"));
  EXPECT_THAT(first.out, ::testing::Not(HasSubstr(" 0 copied")));
  auto again = Rfs(migrate_args, to);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_THAT(again.out, HasSubstr(", 0 copied (0.0 MB)"));
  // Every table line says: rows, 0 copied, all present.
  std::istringstream lines(again.out);
  std::string line;
  int tables = 0;
  while (std::getline(lines, line)) {
    std::istringstream fields(line);
    std::string table;
    long long rows = -1, copied = -1, present = -1;
    if (!(fields >> table >> rows >> copied >> present)) continue;
    EXPECT_EQ(copied, 0) << line;
    EXPECT_EQ(present, rows) << line;
    ++tables;
  }
  EXPECT_GE(tables, 15);

  std::vector<std::string> served = to;
  served[0] = "--db";
  std::vector<std::string> argv = {Bin(),
                                   "serve",
                                   "--listen",
                                   "127.0.0.1:0",
                                   "--data",
                                   (shared->tmp.path() / "node").string()};
  argv.insert(argv.end(), served.begin(), served.end());
  auto migrated =
      testing::ServerProcess::Launch(argv, shared->tmp.path() / "migrated.log");
  ASSERT_NE(migrated, nullptr)
      << testing::ReadFile(shared->tmp.path() / "migrated.log");
  auto original = testing::ServerProcess::Start(
      source, 0, {}, shared->tmp.path() / "original.log");
  ASSERT_NE(original, nullptr);
  const json readings = FirstReadings(source, 3);
  ASSERT_GT(readings.size(), 5u);
  const json a = Locate(original->url(), secret, map, readings);
  const json b = Locate(migrated->url(), secret, map, readings);
  EXPECT_EQ(a["status"], 200) << a.dump();
  EXPECT_EQ(a.dump(), b.dump());

  // The node reports both stores.
  httplib::Client c(migrated->url());
  c.set_bearer_token_auth(secret);
  auto metrics = c.Get("/metrics");
  ASSERT_TRUE(metrics);
  ASSERT_EQ(metrics->status, 200);
  EXPECT_THAT(metrics->body,
              HasSubstr("rfs_db_pool_connections{state=\"idle\"}"));
  EXPECT_THAT(metrics->body,
              HasSubstr("rfs_db_query_seconds_bucket{le=\"0.001\"}"));
  EXPECT_THAT(metrics->body,
              ::testing::Not(HasSubstr("rfs_db_query_seconds_count 0\n")));
  EXPECT_THAT(metrics->body,
              HasSubstr("rfs_object_request_seconds_count{method=\"GET\"}"));
}

}  // namespace
}  // namespace rfs
