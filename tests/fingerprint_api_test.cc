// The fingerprint routes against a real server: a map built by a
// `fingerprint-map` job from a run of a simulated survey, /locate answers
// equal to the library's on the same map, the next-day walk located along
// the surveyed corridors, /track, combining maps and the change report, and
// the 400s that name the field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "fingerprint/localizer.h"
#include "fingerprint/testing/sim_survey.h"
#include "server/fingerprints/map_codec.h"
#include "sim/radio.h"
#include "sim/world.h"
#include "storage/data_dir.h"
#include "storage/fingerprint_store.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

using fingerprint::testing::SimulatedSurvey;
using nlohmann::json;

constexpr uint64_t kEnvironment = 7;

json Body(const httplib::Result& r) {
  return r ? json::parse(r->body, nullptr, false) : json();
}

sim::SimulationOptions Survey(uint64_t seed) {
  sim::SimulationOptions o;
  o.duration_s = 360;
  o.seed = seed;
  o.environment_seed = kEnvironment;
  return o;
}

json ReadingsOf(const std::vector<WifiScan>& scans) {
  json readings = json::array();
  for (const WifiScan& s : scans) {
    for (const WifiReading& r : s.readings) {
      json reading = {{"bssid", r.bssid.ToString()},
                      {"rssi_dbm", r.rssi_dbm},
                      {"t", static_cast<double>(s.t.ns()) / 1e9}};
      if (r.noise_dbm) reading["noise_dbm"] = *r.noise_dbm;
      readings.push_back(std::move(reading));
    }
  }
  return readings;
}

class FingerprintApiTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<testing::TestServer>();
    auto survey =
        fingerprint::testing::SimulateSurvey(Survey(1), server_->tmp());
    ASSERT_TRUE(survey.ok()) << survey.status();
    survey_ = std::make_unique<SimulatedSurvey>(std::move(*survey));
    ASSERT_TRUE(testing::DirectIngest(server_->tmp() / "robot-1.tar",
                                      server_->data_dir())
                    .ok());
    sim::SimulationOptions walk = Survey(2);
    walk.kind = sim::SurveyKind::kNextDayWalk;
    auto walked = fingerprint::testing::SimulateSurvey(walk, server_->tmp());
    ASSERT_TRUE(walked.ok()) << walked.status();
    walk_ = std::make_unique<SimulatedSurvey>(std::move(*walked));
  }
  static void TearDownTestSuite() {
    server_.reset();
    survey_.reset();
    walk_.reset();
  }

  std::unique_ptr<httplib::Client> Analyst() {
    return server_->Client(server_->tokens().analyst);
  }

  // A done run of `variant` on survey `id`.
  int64_t Run(const std::string& id, const std::string& variant) {
    auto c = Analyst();
    auto created = c->Post("/api/v1/runs",
                           json{{"survey_id", id}, {"variant", variant}}.dump(),
                           "application/json");
    EXPECT_EQ(created->status, 201) << created->body;
    const json job = testing::WaitForJob(
        *c,
        Body(created)["job_id"],
        [](const json& j) {
          return j["state"] != "queued" && j["state"] != "running";
        },
        std::chrono::seconds(60));
    EXPECT_EQ(job["state"], "done") << job.dump();
    return Body(created)["id"];
  }

  // A built map of run `run`; its id.
  std::string BuildMap(int64_t run, const json& options = json::object()) {
    auto c = Analyst();
    auto created = c->Post("/api/v1/fingerprint-maps",
                           json{{"run_id", run}, {"options", options}}.dump(),
                           "application/json");
    EXPECT_EQ(created->status, 202) << created->body;
    const json body = Body(created);
    const json job = testing::WaitForJob(
        *c,
        body["job"]["id"],
        [](const json& j) {
          return j["state"] != "queued" && j["state"] != "running";
        },
        std::chrono::seconds(60));
    EXPECT_EQ(job["state"], "done") << job.dump();
    return body["fingerprint_map"]["id"];
  }

  const std::string& SurveyMap() {
    static std::string id;
    if (id.empty())
      id = BuildMap(Run(survey_->summary.survey_id, "groundtruth"));
    return id;
  }

  static std::unique_ptr<testing::TestServer> server_;
  static std::unique_ptr<SimulatedSurvey> survey_;
  static std::unique_ptr<SimulatedSurvey> walk_;
};

std::unique_ptr<testing::TestServer> FingerprintApiTest::server_;
std::unique_ptr<SimulatedSurvey> FingerprintApiTest::survey_;
std::unique_ptr<SimulatedSurvey> FingerprintApiTest::walk_;

TEST_F(FingerprintApiTest, AJobBuildsTheMapFromARunAndTheServerHoldsIt) {
  const std::string id = SurveyMap();
  auto c = Analyst();
  const json map = Body(c->Get("/api/v1/fingerprint-maps/" + id));
  // 360 s at 0.23 m/s is about 75 m of path: a site every 2 m.
  EXPECT_GT(map["site_count"].get<int>(), 30) << map.dump();
  EXPECT_EQ(map["frame"], "building");
  EXPECT_EQ(map["statistics"]["sites"], map["site_count"]);
  EXPECT_GT(map["statistics"]["scans_used"].get<int>(), 300);
  EXPECT_EQ(map["aps"].size(), map["ap_count"].get<size_t>());
  const json list = Body(c->Get("/api/v1/fingerprint-maps"));
  EXPECT_GE(list["total"].get<int>(), 1);
}

TEST_F(FingerprintApiTest, LocateAnswersAreTheLibrarysExactly) {
  const std::string id = SurveyMap();
  // The stored map, decoded and compiled as the library would.
  auto dir = storage::DataDir::Open(server_->data_dir(), false);
  ASSERT_TRUE(dir.ok()) << dir.status();
  auto cbor = storage::FingerprintStore(dir->db()).LoadCbor(std::stoll(id));
  ASSERT_TRUE(cbor.ok() && cbor->has_value());
  auto map = server::fingerprints::DecodeMap(**cbor);
  ASSERT_TRUE(map.ok()) << map.status();
  auto localizer = fingerprint::Localizer::Create(*map);
  ASSERT_TRUE(localizer.ok());

  const auto queries = fingerprint::testing::WalkQueries(*walk_, 3, 20);
  ASSERT_GT(queries.size(), 5u);
  auto c = server_->Client(server_->tokens().locate);
  int compared = 0;
  for (const auto& q : queries) {
    for (const char* method : {"kl", "knn", "horus"}) {
      auto res = c->Post("/api/v1/locate",
                         json{{"map", id},
                              {"method", method},
                              {"readings", ReadingsOf(q.scans)}}
                             .dump(),
                         "application/json");
      auto expected =
          localizer->Locate(q.scans, *fingerprint::ParseMethod(method));
      if (!expected.ok()) {
        EXPECT_NE(res->status, 200);
        continue;
      }
      ASSERT_EQ(res->status, 200) << res->body;
      const json got = Body(res);
      EXPECT_EQ(got["position"]["x_m"].get<double>(), expected->position_m.x());
      EXPECT_EQ(got["position"]["y_m"].get<double>(), expected->position_m.y());
      EXPECT_EQ(got["uncertainty_m"].get<double>(), expected->uncertainty_m);
      ASSERT_EQ(got["top_matches"].size(), expected->top_matches.size());
      EXPECT_EQ(got["top_matches"][0]["score"].get<double>(),
                expected->top_matches[0].score);
      EXPECT_EQ(got["method"], method);
      ++compared;
    }
  }
  EXPECT_GT(compared, 15);
}

TEST_F(FingerprintApiTest, TheNextDayWalkIsLocatedAlongTheSurveyedCorridors) {
  const std::string id = SurveyMap();
  const auto world = sim::MakeWorld("office");
  ASSERT_TRUE(world.ok());
  auto c = server_->Client(server_->tokens().locate);
  std::vector<double> errors;
  json windows = json::array();
  std::vector<Eigen::Vector2d> truth;
  for (const auto& q : fingerprint::testing::WalkQueries(*walk_, 3, 3)) {
    bool open = false;
    for (const sim::Region& r : world->open_spaces) {
      open = open || r.Contains(q.position_m);
    }
    if (open || fingerprint::testing::DistanceToPath(survey_->truth,
                                                     q.position_m) > 1.5) {
      continue;
    }
    auto res =
        c->Post("/api/v1/locate",
                json{{"map", id}, {"readings", ReadingsOf(q.scans)}}.dump(),
                "application/json");
    ASSERT_EQ(res->status, 200) << res->body;
    const json got = Body(res);
    errors.push_back(
        (Eigen::Vector2d(got["position"]["x_m"], got["position"]["y_m"]) -
         q.position_m)
            .norm());
    windows.push_back({{"readings", ReadingsOf(q.scans)}});
    truth.push_back(q.position_m);
  }
  ASSERT_GT(errors.size(), 20u);
  std::sort(errors.begin(), errors.end());
  const double median = errors[errors.size() / 2];
  std::printf(
      "%zu corridor windows: KL median %.2f m\n", errors.size(), median);
  EXPECT_LT(median, 2.0);

  // Tracking mode over the same windows in time order.
  auto tracked =
      c->Post("/api/v1/track",
              json{{"map", id}, {"method", "kl"}, {"windows", windows}}.dump(),
              "application/json");
  ASSERT_EQ(tracked->status, 200) << tracked->body;
  const json estimates = Body(tracked)["estimates"];
  ASSERT_EQ(estimates.size(), truth.size());
  std::vector<double> track_errors;
  for (size_t i = 0; i < truth.size(); ++i) {
    track_errors.push_back((Eigen::Vector2d(estimates[i]["position"]["x_m"],
                                            estimates[i]["position"]["y_m"]) -
                            truth[i])
                               .norm());
  }
  std::sort(track_errors.begin(), track_errors.end());
  EXPECT_LT(track_errors[track_errors.size() / 2], 2.0);
}

TEST_F(FingerprintApiTest, BadRequestsGet400sNamingTheField) {
  const std::string id = SurveyMap();
  auto c = server_->Client(server_->tokens().locate);
  const json good = {{"bssid", "02:00:00:00:00:01"}, {"rssi_dbm", -60}};
  struct Case {
    json body;
    std::string field;
  };
  const std::vector<Case> cases = {
      {{{"map", "999"}, {"readings", {good}}}, "map"},
      {{{"map", id}, {"readings", json::array()}}, "readings"},
      {{{"map", id}, {"readings", {{{"bssid", "zz:00"}, {"rssi_dbm", -60}}}}},
       "readings[0].bssid"},
      {{{"map", id},
        {"readings",
         {good, {{"bssid", "02:00:00:00:00:02"}, {"rssi_dbm", 12}}}}},
       "readings[1].rssi_dbm"},
      {{{"map", id}, {"method", "svm"}, {"readings", {good}}}, "method"},
      {{{"map", id}, {"readings", {good}}, {"colour", "red"}}, "colour"},
  };
  for (const Case& k : cases) {
    auto res = c->Post("/api/v1/locate", k.body.dump(), "application/json");
    ASSERT_TRUE(res);
    EXPECT_EQ(res->status, 400) << k.body.dump() << " -> " << res->body;
    EXPECT_EQ(Body(res)["error"]["code"], "invalid_argument");
    EXPECT_EQ(Body(res)["error"]["details"]["field"], k.field) << res->body;
  }
  auto track =
      c->Post("/api/v1/track",
              json{{"map", id},
                   {"windows",
                    {{{"readings", {good}}},
                     {{"readings", {{{"bssid", "02:00:00:00:00:01"}}}}}}}}
                  .dump(),
              "application/json");
  EXPECT_EQ(track->status, 400);
  EXPECT_EQ(Body(track)["error"]["details"]["field"],
            "windows[1].readings[0].rssi_dbm");

  auto a = Analyst();
  auto no_run =
      a->Post("/api/v1/fingerprint-maps", R"({"run":1})", "application/json");
  EXPECT_EQ(no_run->status, 400);
  EXPECT_EQ(Body(no_run)["error"]["details"]["field"], "run");
  auto bad_option = a->Post("/api/v1/fingerprint-maps",
                            R"({"run_id":1,"options":{"site_spacing_m":-2}})",
                            "application/json");
  EXPECT_EQ(bad_option->status, 400);
  EXPECT_EQ(Body(bad_option)["error"]["details"]["field"],
            "options.site_spacing_m");
  auto unknown_run = a->Post(
      "/api/v1/fingerprint-maps", R"({"run_id":4242})", "application/json");
  EXPECT_EQ(unknown_run->status, 404);
  // Only analysts build maps.
  auto robot = server_->Client(server_->tokens().upload)
                   ->Post("/api/v1/fingerprint-maps",
                          R"({"run_id":1})",
                          "application/json");
  EXPECT_EQ(robot->status, 403);
}

TEST_F(FingerprintApiTest, CombinesMapsAndReportsWhatChanged) {
  const std::string before = SurveyMap();
  // A later survey of the same floor with one access point switched off.
  sim::SimulationOptions later = Survey(3);
  later.ap_change = sim::ApChange::kOff;
  later.start_time = later.start_time + Duration::FromSeconds(7 * 86400);
  later.survey_id = "sim-office-later";
  auto survey = fingerprint::testing::SimulateSurvey(later, server_->tmp());
  ASSERT_TRUE(survey.ok()) << survey.status();
  ASSERT_TRUE(
      testing::DirectIngest(server_->tmp() / "robot-3.tar", server_->data_dir())
          .ok());
  ASSERT_TRUE(survey->summary.changed_bssid.has_value());
  const std::string after = BuildMap(Run("sim-office-later", "groundtruth"));

  auto c = Analyst();
  const json report = Body(c->Get("/api/v1/fingerprint-maps/" + after +
                                  "/changes?before=" + before));
  ASSERT_TRUE(report.contains("changes")) << report.dump();
  EXPECT_GT(report["matched_pairs"].get<int>(), 10);
  bool vanished = false;
  for (const json& ch : report["changes"]) {
    if (ch["bssid"] == survey->summary.changed_bssid->ToString()) {
      vanished = ch["kind"] == "vanished";
    }
  }
  EXPECT_TRUE(vanished) << report.dump(2);
  EXPECT_EQ(c->Get("/api/v1/fingerprint-maps/" + after + "/changes")->status,
            400);

  auto combined =
      c->Post("/api/v1/fingerprint-maps/combine",
              json{{"maps", {before, after}}, {"weighting", "age"}}.dump(),
              "application/json");
  ASSERT_EQ(combined->status, 201) << combined->body;
  const json m = Body(combined)["fingerprint_map"];
  EXPECT_EQ(m["state"], "done");
  EXPECT_GT(m["site_count"].get<int>(), 0);
  EXPECT_EQ(m["statistics"]["combined_from"], json({before, after}));
  // It serves at once.
  const json got =
      Body(c->Get("/api/v1/fingerprint-maps/" + m["id"].get<std::string>()));
  EXPECT_EQ(got["site_count"], m["site_count"]);
  auto bad = c->Post("/api/v1/fingerprint-maps/combine",
                     json{{"maps", {before, "nope"}}}.dump(),
                     "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(bad)["error"]["details"]["field"], "maps[1]");
}

TEST_F(FingerprintApiTest, ACampusMapNamesBuildingAndFloorAndLearnsAPhone) {
  // Two floors of the campus's building A, each surveyed and built into a
  // map that takes its building and floor from the survey's manifest, then
  // combined into one map that serves them both.
  std::vector<std::string> floor_maps;
  for (int floor : {0, 1}) {
    sim::SimulationOptions o;
    o.world = "campus";
    o.campus_building = "A";
    o.campus_floor = floor;
    o.duration_s = 260;  // Once along the corridor.
    o.seed = 10 + floor;
    o.environment_seed = kEnvironment;
    o.drive.mode = sim::NavigationMode::kScripted;
    auto survey = fingerprint::testing::SimulateSurvey(o, server_->tmp());
    ASSERT_TRUE(survey.ok()) << survey.status();
    const std::string bundle = "robot-" + std::to_string(10 + floor) + ".tar";
    auto id =
        testing::DirectIngest(server_->tmp() / bundle, server_->data_dir());
    ASSERT_TRUE(id.ok()) << id.status();
    floor_maps.push_back(BuildMap(Run(id->value(), "groundtruth")));
  }
  auto a = Analyst();
  auto combined = a->Post("/api/v1/fingerprint-maps/combine",
                          json{{"maps", floor_maps},
                               {"weighting", "chosen"},
                               {"weights", {1, 1}},
                               {"name", "campus A"}}
                              .dump(),
                          "application/json");
  ASSERT_EQ(combined->status, 201) << combined->body;
  const json map = Body(combined)["fingerprint_map"];
  EXPECT_EQ(map["statistics"]["buildings"], json::array({"A"}));
  const std::string id = map["id"];

  // A phone reading 8 dB low walks in along A's ground floor and up to the
  // first: every answer names building and floor, and after a few queries
  // the phone is calibrated.
  sim::SimulationOptions w;
  w.world = "campus";
  w.kind = sim::SurveyKind::kNextDayWalk;
  w.duration_s = 150;
  w.seed = 21;
  w.environment_seed = kEnvironment;
  w.phone = *sim::ParsePhoneModel("phone-b");
  auto walk = fingerprint::testing::SimulateSurvey(w, server_->tmp());
  ASSERT_TRUE(walk.ok()) << walk.status();
  const auto queries =
      QueriesAlongTrajectory(walk->scans,
                             walk->truth,
                             3,
                             2,
                             std::nullopt,
                             std::nullopt,
                             fingerprint::testing::PoseLevels(*walk));
  auto c = server_->Client(server_->tokens().locate);
  int answered = 0, right_floor = 0, in_a = 0;  // In A's corridors.
  json last;
  for (const auto& q : queries) {
    // On the two floors the map has, off the stairwells.
    if (*q.building != "A" || *q.floor > 1 ||
        std::abs(q.position_m.y() - 10) > 1.2)
      continue;
    ++in_a;
    auto res = c->Post("/api/v1/locate",
                       json{{"map", id},
                            {"device", "visitor-7"},
                            {"readings", ReadingsOf(q.scans)}}
                           .dump(),
                       "application/json");
    ASSERT_EQ(res->status, 200) << res->body;
    last = Body(res);
    EXPECT_EQ(last["building"], "A");
    EXPECT_GE(last["floor_confidence"].get<double>(), 0.5);
    EXPECT_EQ(last["top_matches"][0]["building"], "A");
    // The first four queries are not counted: at A's east end a window 8 dB
    // low also fits the floor above, 18 dB stronger, with an offset of +10
    // dB, and the three aligned on their own before the device is
    // calibrated, and the fourth corrected by their fit, are put on floor 1
    // (measured); from the fifth the calibration has it.
    if (++answered > 4) right_floor += last["floor"] == *q.floor;
  }
  std::printf("building A: %d windows, floor right in %d; calibration %s\n",
              answered,
              right_floor,
              last["calibration"].dump().c_str());
  ASSERT_GT(answered, 25);
  EXPECT_EQ(right_floor, answered - 4);
  EXPECT_EQ(last["calibration"]["device"], "visitor-7");
  EXPECT_TRUE(last["calibration"]["calibrated"].get<bool>());
  EXPECT_NEAR(last["calibration"]["offset_db"].get<double>(), -8, 1.5);
  EXPECT_EQ(last["calibration"]["queries"], 20);

  // Read, reset, and a name that cannot be one.
  auto got = c->Get("/api/v1/devices/visitor-7/calibration");
  ASSERT_EQ(got->status, 200) << got->body;
  EXPECT_EQ(Body(got)["calibration"]["offset_db"],
            last["calibration"]["offset_db"]);
  EXPECT_EQ(c->Delete("/api/v1/devices/visitor-7/calibration")->status, 204);
  got = c->Get("/api/v1/devices/visitor-7/calibration");
  EXPECT_EQ(Body(got)["calibration"]["queries"], 0);
  EXPECT_FALSE(Body(got)["calibration"]["calibrated"].get<bool>());
  auto bad = c->Post("/api/v1/locate",
                     json{{"map", id},
                          {"device", ""},
                          {"readings", ReadingsOf(queries[0].scans)}}
                         .dump(),
                     "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(Body(bad)["error"]["details"]["field"], "device");
}

}  // namespace
}  // namespace rfs
