#include "ingest/manifest.h"

#include <gtest/gtest.h>

#include <numbers>

namespace rfs::ingest {
namespace {

Manifest Sample() {
  Manifest m;
  m.survey_id = SurveyId("office-1");
  m.robot_id = "wheelchair-1";
  m.building = "holmdel";
  m.floor = "2";
  m.start_time = Time::FromNs(1'700'000'000'000'000'000);
  m.created_by = "test";
  RgbdSensor s;
  s.rgb.fx = 520.5;
  s.rgb.distortion = {0.1, -0.2, 0.001, 0.002, 0.05};
  s.depth_registered = false;
  s.depth = s.rgb;
  s.depth.fx = 580;
  s.camera_T_depth =
      Rigid3d(Eigen::Vector3d(0.025, 0, 0), Eigen::Quaterniond::Identity());
  s.base_T_camera = Rigid3d(Eigen::Vector3d(0.1, 0, 1.0),
                            Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5));
  m.rgbd = s;
  m.motion = MotionSensor{};
  m.wifi_noise_floor_dbm = -96;
  m.georeference = Georeference{40.39, -74.18, 30, 12.5};
  StartPose start;
  start.building_T_base = Rigid2d(25, 1.2, -0.5 * std::numbers::pi);
  start.position_std_m = 0.1;
  m.start_pose = start;
  m.groundtruth = GroundTruthInfo{"building", "base", "simulation"};
  m.files = {{"odometry.csv", 12, std::string(64, 'a')}};
  return m;
}

TEST(ManifestTest, JsonRoundTripIsLossless) {
  const Manifest m = Sample();
  const std::string json = ManifestToJson(m);
  ValidationReport report;
  auto back = ParseManifest(json, report);
  ASSERT_TRUE(back.ok()) << report.ToString();
  EXPECT_EQ(ManifestToJson(*back), json);
  EXPECT_EQ(back->survey_id, m.survey_id);
  EXPECT_EQ(back->rgbd->depth.fx, 580);
  EXPECT_EQ(back->rgbd->rgb.distortion.p2, 0.002);
  EXPECT_TRUE(back->rgbd->base_T_camera.matrix().isApprox(
      m.rgbd->base_T_camera.matrix(), 1e-15));
  EXPECT_EQ(back->georeference->heading_deg, 12.5);
  ASSERT_TRUE(back->start_pose);
  EXPECT_DOUBLE_EQ(back->start_pose->building_T_base.x(), 25);
  EXPECT_NEAR(back->start_pose->building_T_base.theta(),
              -0.5 * std::numbers::pi,
              1e-12);
  EXPECT_EQ(back->start_pose->position_std_m, 0.1);
  EXPECT_EQ(back->start_pose->heading_std_deg, 1.0);
  EXPECT_EQ(back->files.size(), 1u);
}

TEST(ManifestTest, CampusLevelsRoundTripAndPlaceAPose) {
  Manifest m = Sample();
  CampusLevels levels;
  levels.floor_height_m = 3.5;
  levels.buildings = {{"A", 0, 0, 60, 20, 4}, {"C", 85, 0, 125, 40, 4}};
  m.levels = levels;
  const std::string json = ManifestToJson(m);
  ValidationReport report;
  auto back = ParseManifest(json, report);
  ASSERT_TRUE(back.ok()) << report.ToString();
  EXPECT_EQ(ManifestToJson(*back), json);
  ASSERT_TRUE(back->levels);
  ASSERT_EQ(back->levels->buildings.size(), 2u);
  EXPECT_EQ(back->levels->buildings[1].name, "C");
  EXPECT_EQ(back->levels->buildings[1].max_x_m, 125);
  // A pose on floor 2 of C, one on the stairs between floors, one outdoors.
  const auto on_floor = LevelAt(*back->levels, 100, 10, 7.0);
  ASSERT_TRUE(on_floor);
  EXPECT_EQ(on_floor->building, "C");
  EXPECT_EQ(on_floor->floor, 2);
  EXPECT_FALSE(LevelAt(*back->levels, 100, 10, 5.25));
  EXPECT_FALSE(LevelAt(*back->levels, 70, 10, 0));
  EXPECT_FALSE(LevelAt(*back->levels, 10, 10, 4 * 3.5));  // No floor 4.

  ValidationReport bad;
  (void)ParseManifest(R"({"format": "rfsurvey-bundle", "format_version": 1,
    "survey_id": "s", "start_time_ns": 0, "files": [],
    "levels": {"floor_height_m": 3.5,
               "buildings": [{"name": "", "min_x_m": 5, "min_y_m": 0,
                              "max_x_m": 1, "max_y_m": 2, "floors": 2}]}})",
                      bad);
  const std::string text = bad.ToString();
  EXPECT_NE(text.find("levels.buildings[0].name"), std::string::npos) << text;
  EXPECT_NE(text.find("levels.buildings[0].max_x_m"), std::string::npos)
      << text;
}

TEST(ManifestTest, ReportsEveryProblemWithItsFieldPath) {
  const std::string json = R"({
    "format": "rfsurvey-bundle", "format_version": 2, "survey_id": "bad id",
    "start_time_ns": -5, "colour": "red",
    "start_pose": {"x_m": 1, "theta_deg": 400, "position_std_m": 0},
    "sensors": {"rgbd": {"rgb": {"width_px": 640, "height_px": 480, "fx": "x", "fy": 500,
                "cx": 320, "cy": 240}, "depth_registered": true, "depth_scale_m_per_unit": 0}},
    "files": [{"path": "../etc/passwd", "size_bytes": 1, "sha256": "zz"},
              {"path": "wifi.csv", "size_bytes": 1}]
  })";
  ValidationReport report;
  auto m = ParseManifest(json, report);
  ASSERT_FALSE(m.ok());
  const std::string text = report.ToString();
  for (const char* expected : {
           "manifest.json:format_version: version 2 is not supported",
           "manifest.json:survey_id: survey id may hold only",
           "manifest.json:start_time_ns: -5 is outside",
           "manifest.json:colour: unknown key",
           "manifest.json:start_pose.y_m: is required",
           "manifest.json:start_pose.theta_deg: 400",
           "manifest.json:start_pose.position_std_m: 0",
           "manifest.json:sensors.rgbd.rgb.fx: must be a number",
           "manifest.json:sensors.rgbd.depth_scale_m_per_unit: 0.000000 is "
           "outside",
           "manifest.json:files[0].path: member path '../etc/passwd' has an "
           "empty, '.' or '..'",
           "manifest.json:files[0].sha256: must be 64 lower-case hex digits",
           "manifest.json:files[1].sha256: is required",
       }) {
    EXPECT_NE(text.find(expected), std::string::npos)
        << "missing '" << expected << "' in\n"
        << text;
  }
}

TEST(ManifestTest, NotJson) {
  ValidationReport report;
  auto m = ParseManifest("{\"format\": ", report);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(report.ToString().find("manifest.json: not valid JSON"),
            std::string::npos)
      << report.ToString();
  ValidationReport r2;
  EXPECT_FALSE(ParseManifest("[1,2]", r2).ok());
  EXPECT_NE(r2.ToString().find("must be a JSON object"), std::string::npos);
}

TEST(ManifestTest, MemberPaths) {
  for (const char* good : {"wifi.csv", "rgb/000001.jpg", "a/b/c"}) {
    EXPECT_TRUE(ValidateMemberPath(good).ok()) << good;
  }
  for (const char* bad : {"",
                          "/etc/passwd",
                          "../x",
                          "rgb/../../x",
                          "a//b",
                          "./a",
                          "a\\b",
                          "a/"}) {
    EXPECT_FALSE(ValidateMemberPath(bad).ok()) << bad;
  }
  EXPECT_FALSE(ValidateMemberPath(std::string("a\0b", 3)).ok());
}

}  // namespace
}  // namespace rfs::ingest
