// rfsurvey on the shared stores, PostgreSQL and S3, both real servers started
// here (PostgreSQL 15, OpenStack Swift with s3api): a survey ingested, run and
// mapped there gives what the embedded store gives, byte for byte; `gc`
// finds nothing to delete that a row names; `migrate` copies an embedded data
// directory, resumes, and the migrated server answers /locate as the
// original does.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <stdlib.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/testing/test_env.h"
#include "storage/data_dir.h"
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
}

}  // namespace
}  // namespace rfs
