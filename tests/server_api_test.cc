// The REST API through the real server (in this process, on an ephemeral
// port): auth and scopes, error bodies and request ids, surveys, jobs, runs,
// metrics, and docs/openapi.yaml against the routes the server registers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include "core/options.h"
#include "ingest/testing/synthetic_bundle.h"
#include "server/api/api.h"
#include "slam/evaluation.h"
#include "slam/variant.h"
#include "slam/wheel_odometry.h"
#include "storage/data_dir.h"
#include "storage/job_store.h"
#include "storage/run_store.h"
#include "storage/schema.h"
#include "storage/sha256.h"
#include "storage/token_store.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using testing::Body;
using testing::ErrorCode;
using ::testing::HasSubstr;
using testing::TestServer;

// Every error body has the documented shape.
void ExpectErrorShape(const httplib::Result& res) {
  ASSERT_TRUE(res);
  const auto body = Body(res);
  ASSERT_TRUE(body.is_object()) << res->body;
  ASSERT_TRUE(body.contains("error")) << res->body;
  const auto& e = body["error"];
  EXPECT_TRUE(e["code"].is_string());
  EXPECT_TRUE(e["message"].is_string());
  EXPECT_TRUE(e["details"].is_object());
  EXPECT_EQ(e["request_id"], res->get_header_value("X-Request-Id"));
  EXPECT_GE(res->status, 400);
}

TEST(ServerAuthTest, MissingUnknownAndRevokedTokensAre401) {
  TestServer s;
  auto none = s.Client("");
  auto res = none->Get("/api/v1/health");
  ExpectErrorShape(res);
  EXPECT_EQ(res->status, 401);
  EXPECT_EQ(ErrorCode(res), "unauthorized");
  EXPECT_THAT(res->get_header_value("WWW-Authenticate"), HasSubstr("Bearer"));
  auto bad = s.Client("rfs_not-a-token");
  EXPECT_EQ(bad->Get("/api/v1/surveys")->status, 401);
  httplib::Client basic(s.url());
  basic.set_basic_auth("user", "pass");
  EXPECT_EQ(basic.Get("/api/v1/health")->status, 401);

  auto analyst = s.Client(s.tokens().analyst);
  EXPECT_EQ(analyst->Get("/api/v1/surveys")->status, 200);
  {
    auto dir = storage::DataDir::Open(s.data_dir(), false);
    ASSERT_TRUE(dir.ok());
    ASSERT_TRUE(
        storage::TokenStore(dir->db()).Revoke("alice", Time::FromNs(1)).ok());
  }
  // A running server caches tokens for one second (docs/api.md, "Auth").
  const auto revoked_at = std::chrono::steady_clock::now();
  httplib::Result revoked = analyst->Get("/api/v1/surveys");
  while (revoked && revoked->status == 200 &&
         std::chrono::steady_clock::now() - revoked_at <
             std::chrono::seconds(3)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    revoked = analyst->Get("/api/v1/surveys");
  }
  EXPECT_EQ(revoked->status, 401);
  EXPECT_EQ(ErrorCode(revoked), "unauthorized");
  EXPECT_LT(std::chrono::steady_clock::now() - revoked_at,
            std::chrono::milliseconds(1500));
}

TEST(ServerAuthTest, WrongScopesAre403AndAdminMayDoEverything) {
  TestServer s;
  const auto& t = s.tokens();
  struct Case {
    std::string token, method, path;
    int status;
  };
  const std::vector<Case> cases = {
      {t.upload, "GET", "/api/v1/surveys", 403},
      {t.upload, "GET", "/metrics", 403},
      {t.upload, "POST", "/api/v1/runs", 403},
      {t.upload, "DELETE", "/api/v1/jobs/1", 403},
      {t.analyst, "POST", "/api/v1/uploads", 403},
      {t.analyst, "DELETE", "/api/v1/surveys/x", 403},
      {t.locate, "GET", "/api/v1/jobs", 403},
      {t.locate, "GET", "/api/v1/surveys", 403},
      {t.locate, "GET", "/api/v1/health", 200},
      {t.upload, "GET", "/api/v1/jobs", 200},
      {t.analyst, "GET", "/metrics", 200},
      {t.admin, "GET", "/api/v1/surveys", 200},
      {t.admin, "GET", "/metrics", 200},
      {t.admin, "DELETE", "/api/v1/surveys/x", 404},
  };
  for (const Case& c : cases) {
    auto client = s.Client(c.token);
    httplib::Result res = c.method == "GET" ? client->Get(c.path)
                          : c.method == "POST"
                              ? client->Post(c.path, "{}", "application/json")
                              : client->Delete(c.path);
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, c.status) << c.method << " " << c.path;
    if (c.status == 403) {
      EXPECT_EQ(ErrorCode(res), "forbidden");
      EXPECT_TRUE(Body(res)["error"]["details"]["required"].is_array());
      ExpectErrorShape(res);
    }
  }
}

TEST(ServerApiTest, ErrorsAreJsonWithRequestIds) {
  TestServer s;
  auto c = s.Client(s.tokens().admin);
  auto missing = c->Get("/api/v1/nothing-here");
  ExpectErrorShape(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(ErrorCode(missing), "not_found");
  auto wrong_method = c->Post("/api/v1/surveys", "{}", "application/json");
  ExpectErrorShape(wrong_method);
  EXPECT_EQ(wrong_method->status, 405);
  EXPECT_EQ(ErrorCode(wrong_method), "method_not_allowed");
  EXPECT_THAT(wrong_method->get_header_value("Allow"), HasSubstr("GET"));
  // A request id given by the client is echoed; otherwise one is made.
  auto echoed = c->Get("/api/v1/health", {{"X-Request-Id", "trace-42"}});
  EXPECT_EQ(echoed->get_header_value("X-Request-Id"), "trace-42");
  auto made = c->Get("/api/v1/health");
  EXPECT_EQ(made->get_header_value("X-Request-Id").size(), 16u);
  auto bad_paging = c->Get("/api/v1/surveys?limit=0");
  ExpectErrorShape(bad_paging);
  EXPECT_EQ(bad_paging->status, 400);
  EXPECT_EQ(Body(bad_paging)["error"]["details"]["parameter"], "limit");
  auto too_big =
      c->Post("/api/v1/runs", std::string(2 << 20, ' '), "application/json");
  EXPECT_EQ(too_big->status, 413);
  EXPECT_EQ(ErrorCode(too_big), "payload_too_large");
}

TEST(ServerApiTest, HealthSaysWhatRuns) {
  TestServer s;
  auto res = s.Client(s.tokens().locate)->Get("/api/v1/health");
  ASSERT_EQ(res->status, 200);
  const auto body = Body(res);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_EQ(body["schema_version"], storage::LatestSchemaVersion());
  EXPECT_EQ(body["tls"], false);
  EXPECT_FALSE(body["version"].get<std::string>().empty());
}

TEST(ServerApiTest, ProbesNeedNoTokenAndSayOnlyTheirStatus) {
  TestServer s;
  auto anonymous = s.Client("");
  auto live = anonymous->Get("/healthz");
  ASSERT_TRUE(live);
  EXPECT_EQ(live->status, 200);
  EXPECT_EQ(Body(live), nlohmann::json({{"status", "ok"}}));
  auto ready = anonymous->Get("/readyz");
  ASSERT_TRUE(ready);
  EXPECT_EQ(ready->status, 200);
  EXPECT_EQ(Body(ready), nlohmann::json({{"status", "ready"}}));
  // A token is not needed, and a bad one does not make a probe fail.
  EXPECT_EQ(s.Client("rfs_not-a-token")->Get("/healthz")->status, 200);

  // The frame store gone (a file system unmounted under the server): not
  // ready, and the answer does not say why; back again: ready.
  const auto frames = s.data_dir() / "frames";
  std::filesystem::rename(frames, s.data_dir() / "frames.away");
  auto unready = anonymous->Get("/readyz");
  std::filesystem::rename(s.data_dir() / "frames.away", frames);
  ASSERT_TRUE(unready);
  EXPECT_EQ(unready->status, 503);
  EXPECT_EQ(Body(unready), nlohmann::json({{"status", "unavailable"}}));
  EXPECT_EQ(unready->get_header_value("Retry-After"), "1");
  EXPECT_EQ(anonymous->Get("/healthz")->status, 200);
  EXPECT_EQ(anonymous->Get("/readyz")->status, 200);

  // A database this build cannot serve (a newer binary migrated it).
  {
    auto dir = storage::DataDir::Open(s.data_dir(), false);
    ASSERT_TRUE(dir.ok());
    ASSERT_TRUE(dir->db()
                    .Exec("PRAGMA user_version = " +
                          std::to_string(storage::LatestSchemaVersion() + 1))
                    .ok());
  }
  auto newer = anonymous->Get("/readyz");
  ASSERT_TRUE(newer);
  EXPECT_EQ(newer->status, 503);
  EXPECT_EQ(newer->body.find("version"), std::string::npos) << newer->body;
}

TEST(ServerApiTest, SurveysPageGetWithStreamsAndDelete) {
  TestServer s;
  std::vector<std::string> ids = {"s-a", "s-b", "s-c"};
  for (size_t i = 0; i < ids.size(); ++i) {
    const auto bundle =
        testing::MakeBundle(s.tmp(), ids[i], 0.7, static_cast<uint32_t>(i + 1));
    ASSERT_TRUE(testing::DirectIngest(bundle, s.data_dir()).ok());
  }
  auto c = s.Client(s.tokens().analyst);
  auto page = Body(c->Get("/api/v1/surveys?limit=2"));
  EXPECT_EQ(page["total"], 3);
  ASSERT_EQ(page["surveys"].size(), 2u);
  EXPECT_EQ(page["next_offset"], 2);
  auto rest = Body(c->Get("/api/v1/surveys?limit=2&offset=2"));
  ASSERT_EQ(rest["surveys"].size(), 1u);
  EXPECT_TRUE(rest["next_offset"].is_null());
  std::set<std::string> seen;
  for (const auto& p : {page, rest}) {
    for (const auto& item : p["surveys"]) seen.insert(item["id"]);
  }
  EXPECT_EQ(seen, std::set<std::string>(ids.begin(), ids.end()));

  auto one = c->Get("/api/v1/surveys/s-b");
  ASSERT_EQ(one->status, 200);
  const auto body = Body(one);
  auto stored = testing::LoadSurvey(s.data_dir(), SurveyId("s-b"));
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(body["frame_count"], stored->record.frame_count);
  EXPECT_EQ(body["streams"]["frames"], stored->counts.Of("frames"));
  EXPECT_EQ(body["streams"]["wifi_readings"],
            stored->counts.Of("wifi_readings"));
  EXPECT_EQ(body["streams"]["odometry"], stored->counts.Of("odometry"));
  EXPECT_EQ(body["bundle_sha256"], stored->record.bundle_sha256);
  EXPECT_EQ(body["manifest"]["survey_id"], "s-b");
  EXPECT_EQ(c->Get("/api/v1/surveys/s-b/runs")->status, 200);
  EXPECT_EQ(Body(c->Get("/api/v1/surveys/s-b/runs"))["runs"].size(), 0u);
  EXPECT_EQ(c->Get("/api/v1/surveys/nope/runs")->status, 404);

  EXPECT_EQ(c->Delete("/api/v1/surveys/s-b")->status, 403);
  auto admin = s.Client(s.tokens().admin);
  EXPECT_EQ(admin->Delete("/api/v1/surveys/s-b")->status, 204);
  auto gone = c->Get("/api/v1/surveys/s-b");
  EXPECT_EQ(gone->status, 404);
  EXPECT_EQ(ErrorCode(gone), "not_found");
  EXPECT_EQ(admin->Delete("/api/v1/surveys/s-b")->status, 404);
  EXPECT_EQ(testing::SurveyCount(s.data_dir()), 2);
  // List pages are cached until anything commits: the delete, and a survey
  // ingested through another connection, show at once.
  EXPECT_EQ(Body(c->Get("/api/v1/surveys?limit=2"))["total"], 2);
  EXPECT_EQ(Body(c->Get("/api/v1/surveys?limit=2"))["total"], 2);
  const auto later = testing::MakeBundle(s.tmp(), "s-d", 0.3, 9);
  ASSERT_TRUE(testing::DirectIngest(later, s.data_dir()).ok());
  const auto after = Body(c->Get("/api/v1/surveys?limit=2"));
  EXPECT_EQ(after["total"], 3);
  EXPECT_EQ(after["next_offset"], 2);
}

JobId EnqueueDirectly(const std::filesystem::path& data_dir,
                      const std::string& kind) {
  auto dir = storage::DataDir::Open(data_dir, false);
  EXPECT_TRUE(dir.ok());
  storage::NewJob job;
  job.kind = kind;
  auto id = storage::JobStore(dir->db()).Enqueue(job, Time::FromNs(1));
  EXPECT_TRUE(id.ok());
  return *id;
}

TEST(ServerApiTest, JobsListGetAndCancelQueuedAndRunning) {
  // A kind that works until it is told to stop.
  TestServer s(nullptr, [](server::Server& srv) {
    server::jobs::JobKind k;
    k.name = "until_cancelled";
    k.run = [](server::jobs::JobContext& ctx) -> StatusOr<nlohmann::json> {
      ctx.SetProgress(0.25, "waiting");
      while (!ctx.stop_requested()) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
      return CancelledError("stopped on request");
    };
    ASSERT_TRUE(srv.job_kinds().Register(std::move(k)).ok());
  });
  auto c = s.Client(s.tokens().analyst);
  // Nobody runs a kind this server does not know: it stays queued.
  const JobId queued = EnqueueDirectly(s.data_dir(), "unknown_kind");
  const JobId running = EnqueueDirectly(s.data_dir(), "until_cancelled");
  const auto live = testing::WaitForJob(
      *c,
      running.value(),
      [](const nlohmann::json& j) {
        return j["state"] == "running" && j["stage"] == "waiting";
      },
      std::chrono::seconds(10));
  ASSERT_EQ(live["state"], "running");
  EXPECT_DOUBLE_EQ(live["progress"].get<double>(), 0.25);
  EXPECT_EQ(live["stage"], "waiting");

  auto list = Body(c->Get("/api/v1/jobs?state=queued"));
  ASSERT_EQ(list["jobs"].size(), 1u);
  EXPECT_EQ(list["jobs"][0]["id"], queued.value());
  EXPECT_EQ(Body(c->Get("/api/v1/jobs"))["total"], 2);
  EXPECT_EQ(c->Get("/api/v1/jobs?state=bogus")->status, 400);

  auto cancel_queued =
      c->Delete("/api/v1/jobs/" + std::to_string(queued.value()));
  EXPECT_EQ(cancel_queued->status, 200);
  EXPECT_EQ(Body(cancel_queued)["state"], "cancelled");
  auto again = c->Delete("/api/v1/jobs/" + std::to_string(queued.value()));
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(ErrorCode(again), "conflict");

  auto cancel_running =
      c->Delete("/api/v1/jobs/" + std::to_string(running.value()));
  EXPECT_EQ(cancel_running->status, 202);
  EXPECT_EQ(Body(cancel_running)["cancel_requested"], true);
  const auto ended = testing::WaitForJob(
      *c,
      running.value(),
      [](const nlohmann::json& j) { return j["state"] != "running"; },
      std::chrono::seconds(10));
  EXPECT_EQ(ended["state"], "cancelled");
  EXPECT_EQ(ended["error"]["code"], "cancelled");
  EXPECT_EQ(c->Get("/api/v1/jobs/999")->status, 404);
  EXPECT_EQ(c->Delete("/api/v1/jobs/999")->status, 404);
  // An uploader sees only the jobs of its own uploads.
  auto uploader = s.Client(s.tokens().upload);
  EXPECT_EQ(Body(uploader->Get("/api/v1/jobs"))["total"], 0);
  EXPECT_EQ(
      uploader->Get("/api/v1/jobs/" + std::to_string(running.value()))->status,
      404);
}

TEST(ServerApiTest, RunSpecsAreValidatedAndUnknownVariantsRefused) {
  TestServer s;
  const auto bundle = testing::MakeBundle(s.tmp(), "runs-1", 0.5);
  ASSERT_TRUE(testing::DirectIngest(bundle, s.data_dir()).ok());
  auto c = s.Client(s.tokens().analyst);
  auto post = [&](const std::string& body) {
    return c->Post("/api/v1/runs", body, "application/json");
  };
  auto not_json = post("{oops");
  EXPECT_EQ(not_json->status, 400);
  EXPECT_EQ(ErrorCode(not_json), "invalid_argument");
  auto unknown_field =
      post(R"({"survey_id":"runs-1","variant":"x","colour":1})");
  EXPECT_EQ(unknown_field->status, 400);
  EXPECT_EQ(Body(unknown_field)["error"]["details"]["field"], "colour");
  EXPECT_EQ(post(R"({"survey_id":"runs-1","variant":"x","seed":-1})")->status,
            400);
  EXPECT_EQ(post(R"({"survey_id":"runs-1","variant":7})")->status, 400);
  auto unknown = post(R"({"survey_id":"runs-1","variant":"no-such-slam"})");
  ExpectErrorShape(unknown);
  EXPECT_EQ(unknown->status, 422);
  EXPECT_EQ(ErrorCode(unknown), "unknown_variant");
  EXPECT_THAT(Body(unknown)["error"]["details"]["registered"],
              ::testing::Contains("odometry"));
  EXPECT_EQ(testing::Body(c->Get("/api/v1/surveys/runs-1/runs"))["runs"].size(),
            0u);
  EXPECT_EQ(c->Get("/api/v1/runs/1")->status, 404);
  EXPECT_EQ(c->Get("/api/v1/runs/compare?ids=1")->status, 400);
  auto missing = c->Get("/api/v1/runs/compare?ids=1,2");
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(Body(missing)["error"]["details"]["missing"],
            nlohmann::json({1, 2}));
  auto maps = c->Get("/api/v1/fingerprint-maps");
  EXPECT_EQ(maps->status, 200);
  EXPECT_EQ(Body(maps)["total"], 0);
}

// A variant only these tests have, with one option described once: the
// option appears in the API's table, is validated (below, with the run
// plumbing), is stored with its default and reaches the run function, which
// puts it in the trajectory.
struct CellOptions {
  double cell_m = 0.05;
};

const OptionSchema<CellOptions>& CellSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<CellOptions>();
    s->Add("cell_m",
           RFS_OPTION_FIELD(cell_m),
           {.unit = "m", .min = 0.01, .max = 1, .doc = "Test cell size."});
    return s;
  }();
  return *schema;
}

slam::VariantCatalog TestCatalog() {
  slam::Variant v;
  v.name = "test-variant";
  v.description = "A test's variant.";
  v.inputs = slam::VariantInputs::Of<streams::OdometryPoses>();
  v.options = CellSchema();
  v.run = [](const slam::VariantInput& in) -> StatusOr<slam::VariantResult> {
    CellOptions o = CellSchema().defaults();
    CellSchema().Apply(in.options, o);
    if (in.survey.Get<streams::OdometryPoses>().size() < 2) {
      return FailedPreconditionError("no odometry poses");
    }
    slam::VariantResult r;
    for (size_t i :
         {size_t{0}, in.survey.Get<streams::OdometryPoses>().size() - 1}) {
      r.map_poses.push_back({in.survey.Get<streams::OdometryPoses>()[i].t,
                             Rigid3d::FromRigid2(Rigid2d(o.cell_m, 0, 0)),
                             "test"});
    }
    return r;
  };
  slam::VariantCatalog c;
  EXPECT_TRUE(c.Add(std::move(v)).ok());
  return c;
}

TEST(ServerApiTest, ATestVariantsOptionIsListedValidatedAndReachesItsRun) {
  static const slam::VariantCatalog catalog = TestCatalog();
  TestServer s([](server::ServerOptions& o) { o.variants = &catalog; });
  auto c = s.Client(s.tokens().analyst);
  const nlohmann::json listed = Body(c->Get("/api/v1/variants"));
  ASSERT_EQ(listed["variants"].size(), 1u) << listed.dump();
  const nlohmann::json& table = listed["variants"][0]["options"];
  ASSERT_EQ(table.size(), 1u);
  EXPECT_EQ(table[0]["name"], "cell_m");
  EXPECT_EQ(table[0]["unit"], "m");
  EXPECT_EQ(table[0]["default"], 0.05);
  EXPECT_EQ(table[0]["min"], 0.01);
  EXPECT_EQ(table[0]["max"], 1);
  EXPECT_EQ(listed["variants"][0]["inputs"], nlohmann::json({"odometry_pose"}));

  ingest::testing::SyntheticOptions so;
  so.frames = 2;
  so.duration_s = 4;
  so.survey_id = "runs-2";
  const auto survey = ingest::testing::MakeSyntheticSurvey(so);
  ASSERT_TRUE(
      ingest::testing::WriteSyntheticBundle(survey, s.tmp() / "b.tar").ok());
  ASSERT_TRUE(testing::DirectIngest(s.tmp() / "b.tar", s.data_dir()).ok());
  auto made = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-2","variant":"test-variant","options":{"cell_m":0.25}})",
      "application/json");
  ASSERT_EQ(made->status, 201) << made->body;
  const auto job = testing::WaitForJob(
      *c,
      Body(made)["job_id"],
      [](const nlohmann::json& j) {
        return j["state"] == "done" || j["state"] == "failed";
      },
      std::chrono::seconds(30));
  ASSERT_EQ(job["state"], "done") << job.dump();
  const std::string url = Body(made)["url"];
  const nlohmann::json poses =
      Body(c->Get(url + "/trajectory?format=json"))["poses"];
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[1][1].get<double>(), 0.25) << "the option reached the run";
}

// The run plumbing with a variant registered by the test: validated spec in,
// run and queued job out.
TEST(ServerApiTest, ARegisteredVariantMakesARunWithItsJob) {
  static const slam::VariantCatalog catalog = TestCatalog();
  TestServer s([](server::ServerOptions& o) {
    o.job_workers = 0;
    o.variants = &catalog;
  });
  const auto bundle = testing::MakeBundle(s.tmp(), "runs-2", 0.5);
  ASSERT_TRUE(testing::DirectIngest(bundle, s.data_dir()).ok());
  auto c = s.Client(s.tokens().analyst);
  auto bad_option = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-2","variant":"test-variant","options":{"cell":1}})",
      "application/json");
  EXPECT_EQ(bad_option->status, 400);
  EXPECT_EQ(Body(bad_option)["error"]["details"]["field"], "options.cell");
  auto out_of_range = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-2","variant":"test-variant","options":{"cell_m":2}})",
      "application/json");
  EXPECT_EQ(Body(out_of_range)["error"]["details"]["field"], "options.cell_m");
  EXPECT_NE(Body(out_of_range)["error"]["message"].get<std::string>().find(
                "out of range [0.01, 1.0]: 2.0"),
            std::string::npos)
      << out_of_range->body;
  auto no_survey = c->Post("/api/v1/runs",
                           R"({"survey_id":"nope","variant":"test-variant"})",
                           "application/json");
  EXPECT_EQ(no_survey->status, 404);
  auto first = c->Post("/api/v1/runs",
                       R"({"survey_id":"runs-2","variant":"test-variant"})",
                       "application/json");
  ASSERT_EQ(first->status, 201) << first->body;
  auto second = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-2","variant":"test-variant","seed":3,"options":{"cell_m":0.1}})",
      "application/json");
  ASSERT_EQ(second->status, 201);
  const auto run = Body(first);
  EXPECT_EQ(first->get_header_value("Location"), run["url"]);
  EXPECT_EQ(run["spec"]["options"]["cell_m"], 0.05) << "defaults are stored";
  auto got = Body(c->Get(run["url"].get<std::string>()));
  EXPECT_EQ(got["state"], "queued");
  EXPECT_EQ(got["job"]["kind"], "run");
  EXPECT_EQ(got["job"]["params"]["run_id"], run["id"]);
  EXPECT_EQ(Body(c->Get("/api/v1/surveys/runs-2/runs"))["runs"].size(), 2u);
  auto compare = Body(c->Get(
      "/api/v1/runs/compare?ids=" + std::to_string(run["id"].get<int64_t>()) +
      "," + std::to_string(Body(second)["id"].get<int64_t>())));
  EXPECT_EQ(compare["same_survey"], true);
  std::set<std::string> paths;
  for (const auto& d : compare["differences"]) paths.insert(d["path"]);
  EXPECT_EQ(paths, (std::set<std::string>{"/options/cell_m", "/seed"}));
}

// A real variant end to end: the run job loads the survey, dead-reckons, stores
// the trajectory with its metrics and plot, and the API serves them.
TEST(ServerApiTest, AnOdometryRunIsComputedStoredAndExported) {
  TestServer s;
  ingest::testing::SyntheticOptions o;
  o.rgb_bytes = 1000;
  o.depth_bytes = 2000;
  o.frames = 6;
  o.duration_s = 4;
  o.seed = 5;
  o.survey_id = "runs-3";
  const ingest::testing::SyntheticSurvey survey =
      ingest::testing::MakeSyntheticSurvey(o);
  const auto bundle = s.tmp() / "runs-3.tar";
  ASSERT_TRUE(ingest::testing::WriteSyntheticBundle(survey, bundle).ok());
  ASSERT_TRUE(testing::DirectIngest(bundle, s.data_dir()).ok());
  auto c = s.Client(s.tokens().analyst);

  auto variants = c->Get("/api/v1/variants");
  ASSERT_EQ(variants->status, 200);
  nlohmann::json odometry;
  const nlohmann::json variant_list = Body(variants);
  for (const auto& v : variant_list["variants"]) {
    if (v["name"] == "odometry") odometry = v;
  }
  ASSERT_TRUE(odometry.is_object()) << variants->body;
  std::set<std::string> option_names;
  for (const auto& opt : odometry["options"]) option_names.insert(opt["name"]);
  EXPECT_TRUE(option_names.contains("drift_rad_per_m"));

  auto bad = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-3","variant":"odometry","options":{"source":"gps"}})",
      "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(bad)["error"]["details"]["field"], "options.source");

  auto created = c->Post(
      "/api/v1/runs",
      R"({"survey_id":"runs-3","variant":"odometry","options":{"source":"odometry_pose"},"seed":4})",
      "application/json");
  ASSERT_EQ(created->status, 201) << created->body;
  const int64_t run_id = Body(created)["id"];
  const int64_t job_id = Body(created)["job_id"];
  const auto job = testing::WaitForJob(
      *c,
      job_id,
      [](const nlohmann::json& j) {
        return j["state"] == "done" || j["state"] == "failed";
      },
      std::chrono::seconds(30));
  ASSERT_EQ(job["state"], "done") << job.dump();

  const std::string url = "/api/v1/runs/" + std::to_string(run_id);
  const auto run = Body(c->Get(url));
  EXPECT_EQ(run["state"], "done");
  EXPECT_EQ(run["summary"]["odometry_source"], "odometry_pose");
  EXPECT_FALSE(run["code_version"].get<std::string>().empty());
  ASSERT_TRUE(run["metrics"]["ate_map"]["rmse"].is_number()) << run.dump();
  EXPECT_EQ(run["artifacts"][0]["name"], "trajectory.png");

  // The stored trajectory is the library's dead reckoning of the survey.
  auto expected = slam::DeadReckonPoseStream(survey.odometry_poses);
  ASSERT_TRUE(expected.ok());
  auto json = c->Get(url + "/trajectory?format=json");
  ASSERT_EQ(json->status, 200);
  const nlohmann::json poses = Body(json)["poses"];
  ASSERT_EQ(poses.size(), expected->size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(poses[i][0], (*expected)[i].t.ns());
    EXPECT_NEAR(
        poses[i][1].get<double>(), (*expected)[i].odom_T_base.x(), 1e-9);
    EXPECT_NEAR(
        poses[i][2].get<double>(), (*expected)[i].odom_T_base.y(), 1e-9);
    EXPECT_NEAR(
        poses[i][3].get<double>(), (*expected)[i].odom_T_base.theta(), 1e-9);
  }
  auto tum = c->Get(url + "/trajectory");
  ASSERT_EQ(tum->status, 200);
  EXPECT_THAT(tum->body, HasSubstr("# frame: map"));
  auto parsed = slam::ParseTumTrajectory(tum->body, "tum");
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  EXPECT_EQ(parsed->size(), expected->size());

  auto png = c->Get(url + "/artifacts/trajectory.png");
  ASSERT_EQ(png->status, 200);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(png->body.substr(0, 4), "\x89PNG");
  auto gt = c->Get("/api/v1/surveys/runs-3/groundtruth?format=csv");
  ASSERT_EQ(gt->status, 200);
  EXPECT_EQ(std::count(gt->body.begin(), gt->body.end(), '\n'),
            static_cast<long>(survey.groundtruth.size()) + 3);

  auto building = c->Get(url + "/trajectory?frame=building");
  EXPECT_EQ(building->status, 404);
  ExpectErrorShape(building);
  auto bad_format = c->Get(url + "/trajectory?format=xml");
  EXPECT_EQ(bad_format->status, 400);
  EXPECT_EQ(Body(bad_format)["error"]["details"]["parameter"], "format");
  EXPECT_EQ(c->Get(url + "/trajectory?frame=odom")->status, 400);
  EXPECT_EQ(c->Get("/api/v1/runs/999/trajectory")->status, 404);
  EXPECT_EQ(c->Get(url + "/artifacts/cloud.ply")->status, 404);
  EXPECT_EQ(c->Get("/api/v1/surveys/nope/groundtruth")->status, 404);
  EXPECT_EQ(s.Client(s.tokens().upload)->Get(url + "/trajectory")->status, 403);
}

TEST(ServerApiTest, MetricsCountRequestsJobsAndUploadBytes) {
  TestServer s;
  auto c = s.Client(s.tokens().admin);
  for (int i = 0; i < 3; ++i) ASSERT_EQ(c->Get("/api/v1/health")->status, 200);
  EXPECT_EQ(c->Get("/api/v1/surveys/none")->status, 404);
  const auto bundle = testing::MakeBundle(s.tmp(), "metrics-1", 0.6);
  const std::string bytes = testing::ReadFile(bundle);
  const std::string path =
      testing::CreateUpload(*c, bytes.size(), storage::Sha256Hex(bytes));
  ASSERT_EQ(testing::PatchChunk(*c, path, 0, bytes)->status, 204);
  ASSERT_EQ(
      testing::WaitForUpload(*c, path, std::chrono::seconds(20))["status"],
      "ingested");
  auto res = c->Get("/metrics");
  ASSERT_EQ(res->status, 200);
  EXPECT_THAT(res->get_header_value("Content-Type"),
              HasSubstr("text/plain; version=0.0.4"));
  const std::string& m = res->body;
  EXPECT_THAT(m,
              HasSubstr("rfs_http_requests_total{route=\"/api/v1/health\","
                        "method=\"GET\",status=\"200\"} 3"));
  EXPECT_THAT(m,
              HasSubstr("rfs_http_requests_total{route=\"/api/v1/surveys/"
                        "{id}\",method=\"GET\",status=\"404\"} 1"));
  EXPECT_THAT(m,
              HasSubstr("rfs_http_request_duration_seconds_count{route=\"/"
                        "api/v1/health\",method=\"GET\"} 3"));
  EXPECT_THAT(m, HasSubstr("le=\"+Inf\""));
  EXPECT_THAT(
      m, HasSubstr("rfs_upload_bytes_total " + std::to_string(bytes.size())));
  EXPECT_THAT(m, HasSubstr("rfs_uploads_total{event=\"completed\"} 1"));
  EXPECT_THAT(m, HasSubstr("rfs_jobs{kind=\"ingest\",state=\"done\"} 1"));
  EXPECT_THAT(m,
              HasSubstr("# TYPE rfs_http_request_duration_seconds histogram"));
}

// docs/openapi.yaml must describe exactly the routes the server registers.
TEST(OpenApiTest, EveryRegisteredRouteIsDocumentedAndNothingElse) {
  TestServer s;
  std::set<std::string> registered;
  for (const auto& r : s.server().Routes()) {
    std::string method = r.method;
    for (char& ch : method) ch = static_cast<char>(std::tolower(ch));
    registered.insert(method + " " + r.path);
  }
  std::ifstream in(rfs::testing::SourceDir() / "docs" / "openapi.yaml");
  ASSERT_TRUE(in.good()) << "docs/openapi.yaml is missing";
  std::set<std::string> documented;
  bool in_paths = false;
  std::string path;
  const std::regex path_line(R"(^  (/[^:]*):\s*$)");
  const std::regex method_line(
      R"(^    (get|head|post|put|patch|delete|options):\s*$)");
  for (std::string line; std::getline(in, line);) {
    if (line == "paths:") {
      in_paths = true;
      continue;
    }
    if (in_paths && !line.empty() && line[0] != ' ' && line[0] != '#') {
      in_paths = false;
    }
    if (!in_paths) continue;
    std::smatch m;
    if (std::regex_match(line, m, path_line)) {
      path = m[1];
    } else if (std::regex_match(line, m, method_line) && !path.empty()) {
      documented.insert(std::string(m[1]) + " " + path);
    }
  }
  EXPECT_EQ(documented, registered);
}

}  // namespace
}  // namespace rfs
