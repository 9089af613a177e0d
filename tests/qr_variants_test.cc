// The `*+qr` variants end to end: simulated office surveys with QR
// posters ingested and run through the rfsurvey binary (the server's job
// code), then their results read back from the data directory; `export
// graph` and `export geojson` on them.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>

#include "core/qr_landmark.h"
#include "core/testing/test_env.h"
#include "sim/simulator.h"
#include "slam/georeference.h"
#include "slam/pose_graph/graph_io.h"
#include "storage/data_dir.h"
#include "storage/run_store.h"
#include "tests/testing/run_command.h"
#include "tests/testing/sim_ingest.h"

namespace rfs {
namespace {

using ::rfs::testing::ReadFile;
using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;
using ::rfs::testing::RunVariant;
using ::testing::HasSubstr;

constexpr double kDurationS = 130;
// Bell Labs, Murray Hill (the paper's building), x axis 30 degrees east of
// north.
constexpr ingest::Georeference kGeo{40.68395, -74.40155, 60.0, 30.0};
// The landmark whose text the second survey changes: the one the robot
// reads after the code it starts at (i006), between i006 and i003.
constexpr int kVictim = 7;
constexpr const char* kForeignText = "WIFI:S:office-guest;T:WPA;P:welcome;;";

// What one `rfsurvey run` left in the data directory.
struct StoredRun {
  int64_t id = 0;
  nlohmann::json summary;
  nlohmann::json metrics;
  std::vector<storage::RunPose> building;
  std::vector<storage::RunPose> map;
};

class QrVariantsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new rfs::testing::TempDir;
    sim::SimulationOptions o;
    o.duration_s = kDurationS;
    // Start facing code i006 at the foot of corridor W, as a survey team
    // does (slam/testing/qr_survey.h explains why).
    o.building_T_start = Rigid2d(27.2, 3.4, -0.5 * std::numbers::pi);
    o.georeference = kGeo;
    o.survey_id = "office-qr";
    ASSERT_TRUE(
        rfs::testing::SimulateAndIngest(o, tmp_->path() / "a.tar", Data())
            .ok());
    auto world = sim::MakeWorld("office");
    ASSERT_TRUE(world.ok());
    for (const sim::Poster& p : world->posters) {
      if (p.landmark.id.value() != kVictim) continue;
      // Posted 3 m along its wall from where its text says.
      QrLandmark wrong = p.landmark;
      wrong.x_m += 3.0 * std::sin(p.landmark.theta_rad);
      wrong.y_m -= 3.0 * std::cos(p.landmark.theta_rad);
      o.poster_texts[kVictim] = FormatQrLandmark(wrong);
    }
    ASSERT_EQ(o.poster_texts.size(), 1u);
    o.survey_id = "office-qr-wrong";
    o.georeference.reset();
    ASSERT_TRUE(
        rfs::testing::SimulateAndIngest(o, tmp_->path() / "b.tar", Data())
            .ok());
    // The same code replaced by one of another use: the building's guest
    // WiFi, as offices post them.
    o.poster_texts[kVictim] = kForeignText;
    o.survey_id = "office-qr-foreign";
    auto foreign =
        rfs::testing::SimulateAndIngest(o, tmp_->path() / "c.tar", Data());
    ASSERT_TRUE(foreign.ok()) << foreign.status();
  }
  static void TearDownTestSuite() {
    delete tmp_;
    tmp_ = nullptr;
  }
  static std::string Bin() { return RfsurveyBinary().string(); }
  static std::string Data() { return (tmp_->path() / "data").string(); }
  static std::string Out(const std::string& name) {
    return (tmp_->path() / name).string();
  }

  // Runs a variant and reads its stored results.
  static StoredRun Run(const std::string& survey,
                       const std::string& variant,
                       const std::string& options = "{}") {
    auto r = RunVariant(Data(),
                        survey,
                        variant,
                        {"--options-json", options},
                        std::chrono::seconds(120));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    StoredRun out;
    if (r.exit_code != 0) return out;
    out.id = std::stoll(r.out);
    auto dir = storage::DataDir::Open(Data(), /*create=*/false);
    EXPECT_TRUE(dir.ok()) << dir.status();
    storage::RunStore store(dir->db());
    auto run = store.Find(RunId(out.id));
    EXPECT_TRUE(run.ok() && run->has_value());
    out.summary = nlohmann::json::parse((*run)->summary_json);
    out.metrics = nlohmann::json::parse((*run)->metrics_json);
    out.building = *store.Poses(RunId(out.id), storage::PoseFrame::kBuilding);
    out.map = *store.Poses(RunId(out.id), storage::PoseFrame::kMap);
    return out;
  }

  // The runs every test below reads, made once.
  struct Runs {
    StoredRun bearing, bearing_qr, wrong_qr, foreign_qr;
  };
  static const Runs& AllRuns() {
    static const Runs* runs = [] {
      auto* r = new Runs;
      r->bearing = Run("office-qr", "odometry+bearing");
      r->bearing_qr =
          Run("office-qr",
              "odometry+bearing+qr",
              "{\"source_run\": " + std::to_string(r->bearing.id) + "}");
      r->wrong_qr = Run("office-qr-wrong", "odometry+bearing+qr");
      r->foreign_qr = Run("office-qr-foreign", "odometry+bearing+qr");
      return r;
    }();
    return *runs;
  }

  static rfs::testing::TempDir* tmp_;
};

rfs::testing::TempDir* QrVariantsTest::tmp_ = nullptr;

double Rmse(const nlohmann::json& metrics, const char* key) {
  if (!metrics.contains(key) || !metrics[key].contains("rmse")) return 1e9;
  return metrics[key]["rmse"].get<double>();
}

// odometry+bearing+qr from a stored odometry+bearing run: building-frame ATE
// (no alignment) under 0.25 m and at least 3 times better than the source's
// ATE after its best SE(2) fit to the ground truth (an oracle the source run
// does not have).
TEST_F(QrVariantsTest, RegistersTheSourceRunToTheBuilding) {
  const Runs& runs = AllRuns();
  ASSERT_GT(runs.bearing_qr.id, 0);
  const double before = Rmse(runs.bearing.metrics, "ate_map");
  const double after = Rmse(runs.bearing_qr.metrics, "ate_building");
  std::printf(
      "odometry+bearing ATE (se2-aligned) %.3f m; odometry+bearing+qr "
      "building-frame ATE %.3f m (%.1fx); %s\n",
      before,
      after,
      before / after,
      runs.bearing_qr.summary["text"].get<std::string>().c_str());
  std::printf("%s\n", runs.bearing_qr.summary["qr_residuals"].dump().c_str());
  EXPECT_LT(after, 0.25);
  EXPECT_GT(before / after, 3.0);
  EXPECT_FALSE(runs.bearing.metrics.contains("ate_building"));

  const nlohmann::json& s = runs.bearing_qr.summary;
  EXPECT_EQ(s["source"]["run"], runs.bearing.id);
  EXPECT_GE(s["sightings"]["used"].get<int>(), 10);
  EXPECT_GE(s["sightings"]["landmarks_used"].get<int>(), 2);
  EXPECT_EQ(s["sightings"]["rejected"], 0);
  EXPECT_TRUE(s["solver"]["usable"].get<bool>());
  EXPECT_LT(s["solver"]["final_cost"].get<double>(),
            s["solver"]["initial_cost"].get<double>() + 1e-9);
  // Every code's sightings agree with the registered run to centimetres.
  for (const auto& l : s["qr_residuals"]) {
    if (l["used"].get<int>() == 0) continue;
    EXPECT_LT(l["rms_pose_residual_m"].get<double>(), 0.1) << l.dump();
    EXPECT_LT(l["code_offset_m"].get<double>(), 0.1) << l.dump();
  }
  // One pose per source pose, in both frames, with the source's sources.
  ASSERT_EQ(runs.bearing_qr.building.size(), runs.bearing.map.size());
  ASSERT_EQ(runs.bearing_qr.map.size(), runs.bearing.map.size());
  for (size_t i = 0; i < runs.bearing.map.size(); i += 97) {
    EXPECT_EQ(runs.bearing_qr.building[i].t, runs.bearing.map[i].t);
    EXPECT_EQ(runs.bearing_qr.building[i].source, runs.bearing.map[i].source);
  }
}

// dpslam+qr from a stored dpslam run of the same survey: building-frame ATE
// under 0.25 m and below the source's SE(2)-aligned ATE. Measured 0.069 ->
// 0.044 m (1.6x, not the 3x odometry+bearing+qr reaches: DP-SLAM's
// along-corridor error is not spread evenly over the distance, which the
// registration's per-metre motion model cannot follow; docs/algorithms.md).
TEST_F(QrVariantsTest, RegistersADpSlamRun) {
  const StoredRun dpslam = Run("office-qr", "dpslam");
  ASSERT_GT(dpslam.id, 0);
  const StoredRun registered =
      Run("office-qr",
          "dpslam+qr",
          "{\"source_run\": " + std::to_string(dpslam.id) + "}");
  ASSERT_GT(registered.id, 0);
  const double before = Rmse(dpslam.metrics, "ate_map");
  // Without the codes the run is in the building only through its known
  // start: placed by it, this is its building-frame error.
  const double from_start = Rmse(dpslam.metrics, "ate_origin");
  const double after = Rmse(registered.metrics, "ate_building");
  std::printf(
      "dpslam ATE from its start %.3f m, se2-aligned %.3f m; dpslam+qr "
      "building-frame ATE %.3f m (%.1fx, %.1fx)\n",
      from_start,
      before,
      after,
      from_start / after,
      before / after);
  EXPECT_LT(after, 0.25);
  EXPECT_LT(after, before);
  EXPECT_GT(from_start / after, 3.0);
  EXPECT_TRUE(registered.summary["start_pose_used"].get<bool>());
  EXPECT_EQ(registered.summary["source"]["run"], dpslam.id);
  EXPECT_EQ(registered.summary["sightings"]["rejected"], 0);
  EXPECT_EQ(registered.building.size(), dpslam.map.size());
}

// The same source, options and seed give the same registered run; a source
// run of another survey is refused.
TEST_F(QrVariantsTest, DeterministicAndChecksItsSource) {
  const Runs& runs = AllRuns();
  ASSERT_GT(runs.bearing_qr.id, 0);
  const StoredRun again =
      Run("office-qr",
          "odometry+bearing+qr",
          "{\"source_run\": " + std::to_string(runs.bearing.id) + "}");
  ASSERT_EQ(again.building.size(), runs.bearing_qr.building.size());
  for (size_t i = 0; i < again.building.size(); ++i) {
    ASSERT_EQ(again.building[i].frame_T_base.translation(),
              runs.bearing_qr.building[i].frame_T_base.translation())
        << i;
  }
  EXPECT_EQ(again.summary["qr_residuals"],
            runs.bearing_qr.summary["qr_residuals"]);

  auto other = RunVariant(
      Data(),
      "office-qr",
      "odometry+qr",
      {"--options-json",
       "{\"source_run\": " + std::to_string(runs.wrong_qr.id) + "}"});
  EXPECT_NE(other.exit_code, 0);
  EXPECT_THAT(other.err, HasSubstr("is not a run of survey 'office-qr'"));
  auto option =
      RunVariant(Data(),
                 "office-qr",
                 "odometry+qr",
                 {"--options-json", R"({"qr": {"robust_loss": "l1"}})"});
  EXPECT_NE(option.exit_code, 0);
  EXPECT_THAT(option.err, HasSubstr("qr.robust_loss"));
}

// The second survey's code i007 reads a text 3 m along its wall from where
// it hangs. The robust loss rejects its sightings, and the run computed from
// scratch (odometry+bearing first, in the job) lands within 0.1 m of the
// clean survey's everywhere.
TEST_F(QrVariantsTest, ACodeAtTheWrongPlaceBarelyMovesTheResult) {
  const Runs& runs = AllRuns();
  ASSERT_GT(runs.wrong_qr.id, 0);
  const nlohmann::json& s = runs.wrong_qr.summary;
  std::printf("wrong code: %s\n%s\n",
              s["text"].get<std::string>().c_str(),
              s["qr_residuals"].dump().c_str());
  EXPECT_TRUE(s["source"]["run"].is_null());
  EXPECT_EQ(s["source"]["variant"], "odometry+bearing");
  bool victim_seen = false;
  for (const auto& l : s["qr_residuals"]) {
    if (l["landmark"] != kVictim) continue;
    victim_seen = true;
    EXPECT_GE(l["rejected"].get<int>(), 1) << l.dump();
    // The registered run puts the code about 3 m from where its text says.
    EXPECT_GT(l["code_offset_m"].get<double>(), 2.0) << l.dump();
  }
  EXPECT_TRUE(victim_seen) << s["qr_residuals"].dump();
  const auto& a = runs.bearing_qr.building;
  const auto& b = runs.wrong_qr.building;
  ASSERT_EQ(a.size(), b.size());
  double max_m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].t, b[i].t);
    max_m = std::max(
        max_m,
        (a[i].frame_T_base.translation() - b[i].frame_T_base.translation())
            .norm());
  }
  std::printf("wrong code moves the registered run by at most %.3f m\n", max_m);
  EXPECT_LT(max_m, 0.1);
  EXPECT_LT(Rmse(runs.wrong_qr.metrics, "ate_building"), 0.25);
}

// A code whose text is no landmark is a warning of the run, with its text
// and how often it was read, never a factor and never an error: the other
// codes still register the run.
TEST_F(QrVariantsTest, ACodeOfAnotherUseIsAWarning) {
  const Runs& runs = AllRuns();
  ASSERT_GT(runs.foreign_qr.id, 0);
  const nlohmann::json& s = runs.foreign_qr.summary;
  std::printf("foreign code: %s\nwarnings %s\n",
              s["text"].get<std::string>().c_str(),
              s["warnings"].dump().c_str());
  ASSERT_EQ(s["warnings"].size(), 1u) << s["warnings"].dump();
  const nlohmann::json& w = s["warnings"][0];
  EXPECT_EQ(w["text"], kForeignText);
  EXPECT_GE(w["sightings"].get<int>(), 1);
  EXPECT_THAT(w["warning"].get<std::string>(), HasSubstr("landmark"));
  for (const auto& l : s["qr_residuals"]) {
    EXPECT_NE(l["landmark"], kVictim) << l.dump();
  }
  EXPECT_LT(Rmse(runs.foreign_qr.metrics, "ate_building"), 0.25);
}

// export graph: the +qr run's optimised graph and the source run's keyframe
// graph, both read back by the g2o reader.
TEST_F(QrVariantsTest, ExportGraphReadsBack) {
  const Runs& runs = AllRuns();
  for (const int64_t id : {runs.bearing_qr.id, runs.bearing.id}) {
    const std::string path = Out("run" + std::to_string(id) + ".g2o");
    auto r = RunCommand({Bin(),
                         "export",
                         "graph",
                         std::to_string(id),
                         "--data",
                         Data(),
                         "-o",
                         path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    auto graph = slam::ParseG2o(ReadFile(path), path);
    ASSERT_TRUE(graph.ok()) << graph.status();
    EXPECT_GT(graph->nodes.size(), 20u);
    EXPECT_EQ(graph->edges.size() + 1, graph->nodes.size());
    if (id == runs.bearing_qr.id) {
      // The sightings used, and the manifest's start pose.
      EXPECT_TRUE(runs.bearing_qr.summary["start_pose_used"].get<bool>());
      EXPECT_EQ(static_cast<int>(graph->priors.size()),
                runs.bearing_qr.summary["sightings"]["used"].get<int>() + 1);
      EXPECT_EQ(graph->nodes.size(),
                runs.bearing_qr.summary["keyframes"].get<size_t>());
    } else {
      EXPECT_TRUE(graph->priors.empty());
    }
  }
}

// export geojson: valid JSON with a trajectory, the 8 registry landmarks and
// the fingerprint sites of the run; WGS84 positions that convert back to the
// building within 1 mm; a survey without georeference is a clear error.
TEST_F(QrVariantsTest, ExportGeoJsonInWgs84) {
  const Runs& runs = AllRuns();
  const std::string path = Out("run.geojson");
  auto r = RunCommand({Bin(),
                       "export",
                       "geojson",
                       std::to_string(runs.bearing_qr.id),
                       "--data",
                       Data(),
                       "-o",
                       path});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const nlohmann::json j =
      nlohmann::json::parse(ReadFile(path), nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["type"], "FeatureCollection");
  std::map<std::string, int> kinds;
  auto geo = slam::Georeferencer::Create(
      {kGeo.latitude_deg, kGeo.longitude_deg, kGeo.height_m, kGeo.heading_deg});
  ASSERT_TRUE(geo.ok());
  auto world = sim::MakeWorld("office");
  ASSERT_TRUE(world.ok());
  for (const auto& f : j["features"]) {
    const std::string kind = f["properties"]["kind"];
    ++kinds[kind];
    if (kind == "trajectory") {
      EXPECT_EQ(f["geometry"]["type"], "LineString");
      EXPECT_EQ(f["geometry"]["coordinates"].size(),
                runs.bearing_qr.building.size());
      // The first pose back in the building frame.
      const auto& c = f["geometry"]["coordinates"][0];
      const Eigen::Vector3d b = geo->ToBuilding(
          {c[1].get<double>(), c[0].get<double>(), kGeo.height_m});
      EXPECT_NEAR(b.x(),
                  runs.bearing_qr.building[0].frame_T_base.translation().x(),
                  1e-3);
      EXPECT_NEAR(b.y(),
                  runs.bearing_qr.building[0].frame_T_base.translation().y(),
                  1e-3);
    }
    if (kind == "landmark") {
      const auto& c = f["geometry"]["coordinates"];
      const Eigen::Vector3d b = geo->ToBuilding(
          {c[1].get<double>(), c[0].get<double>(), kGeo.height_m});
      EXPECT_NEAR(b.x(), f["properties"]["x_m"].get<double>(), 1e-3);
      EXPECT_NEAR(b.y(), f["properties"]["y_m"].get<double>(), 1e-3);
      EXPECT_NEAR(b.z(), 0.0, 1e-3);
    }
  }
  EXPECT_EQ(kinds["trajectory"], 1);
  EXPECT_EQ(kinds["landmark"], static_cast<int>(world->posters.size()));
  // Sites every 2 m along the path (fewer where the window lacks scans).
  EXPECT_GT(kinds["fingerprint_site"], 5);

  auto survey = RunCommand({Bin(),
                            "export",
                            "geojson",
                            "--survey",
                            "office-qr",
                            "--data",
                            Data(),
                            "-o",
                            Out("survey.geojson")});
  ASSERT_EQ(survey.exit_code, 0) << survey.err;
  const nlohmann::json all =
      nlohmann::json::parse(ReadFile(Out("survey.geojson")), nullptr, false);
  ASSERT_FALSE(all.is_discarded());
  // Every registered run of the survey (not its odometry+bearing run) and
  // the ground truth.
  bool truth = false, registered = false, unregistered = false;
  for (const auto& f : all["features"]) {
    const auto& p = f["properties"];
    if (p["kind"] != "trajectory") continue;
    truth = truth || p.contains("ground_truth");
    registered = registered || p.value("run_id", 0) == runs.bearing_qr.id;
    unregistered = unregistered || p.value("run_id", 0) == runs.bearing.id;
  }
  EXPECT_TRUE(truth);
  EXPECT_TRUE(registered);
  EXPECT_FALSE(unregistered);

  auto none = RunCommand({Bin(),
                          "export",
                          "geojson",
                          std::to_string(runs.wrong_qr.id),
                          "--data",
                          Data(),
                          "-o",
                          Out("none.geojson")});
  EXPECT_NE(none.exit_code, 0);
  EXPECT_THAT(none.err, HasSubstr("has no georeference"));
  auto map_only = RunCommand({Bin(),
                              "export",
                              "geojson",
                              std::to_string(runs.bearing.id),
                              "--data",
                              Data()});
  EXPECT_NE(map_only.exit_code, 0);
  EXPECT_THAT(map_only.err, HasSubstr("no building-frame trajectory"));
}

}  // namespace
}  // namespace rfs
