// Variant dpslam end to end through the binary: a short simulated
// office survey ingested, `rfsurvey run --variant dpslam` (motion input:
// odometry+bearing), the run done with an ATE under its bound, the map
// exported as a nav2 map_server YAML + PGM that parse, and the run
// evaluated with `rfsurvey eval relations`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdio>
#include <sstream>

#include "core/testing/test_env.h"
#include "sim/rgbd_renderer.h"
#include "sim/simulator.h"
#include "tests/testing/run_command.h"
#include "tests/testing/sim_ingest.h"

namespace rfs {
namespace {

namespace fs = std::filesystem;
using ::rfs::testing::ReadFile;
using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;
using ::rfs::testing::RunVariant;
using ::testing::HasSubstr;

// The number after `key` in `text` (-1 when absent).
double NumberAfter(const std::string& text, const std::string& key) {
  const size_t at = text.find(key);
  if (at == std::string::npos) return -1;
  return std::atof(text.c_str() + at + key.size());
}

TEST(DpSlamCliTest, RunsExportsTheMapAndEvaluates) {
  rfs::testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const std::string bin = RfsurveyBinary().string();
  // 60 s of the paper's office survey at 5 Hz.
  const auto ingested = rfs::testing::SimulateAndIngest(
      rfs::testing::SmallOfficeSurvey(60, 5), tmp.path() / "office.tar", data);
  ASSERT_TRUE(ingested.ok()) << ingested.status();
  const std::string survey = ingested->survey_id;

  auto r = RunVariant(data,
                      survey,
                      "dpslam",
                      {"--seed", "3", "--options-json", R"({"particles": 30})"},
                      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "1\n");
  EXPECT_THAT(r.err, HasSubstr("dpslam"));
  // Measured: 0.020 m (SE(2)-aligned RMSE), odometry+bearing 0.048 m.
  const double ate = NumberAfter(r.err, "ate_map (se2): rmse ");
  std::printf("dpslam run: ATE %.3f m\n%s", ate, r.err.c_str());
  EXPECT_GT(ate, 0.01);
  EXPECT_LT(ate, 0.03);
  // Its motion input alone, the real online stage, as run 2.
  auto plain = RunVariant(data,
                          survey,
                          "odometry+bearing",
                          {"--seed", "3"},
                          std::chrono::seconds(120));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const double plain_ate = NumberAfter(plain.err, "ate_map (se2): rmse ");
  std::printf("odometry+bearing run: ATE %.3f m\n", plain_ate);
  EXPECT_LT(ate, plain_ate);
  auto list = RunCommand({bin, "runs", "--data", data.string()});
  ASSERT_EQ(list.exit_code, 0) << list.err;
  EXPECT_THAT(list.out, HasSubstr("dpslam"));
  EXPECT_THAT(list.out, HasSubstr("done"));

  const fs::path yaml = tmp.path() / "floor.yaml";
  r = RunCommand({bin,
                  "export",
                  "map",
                  "1",
                  "--data",
                  data.string(),
                  "-o",
                  yaml.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string y = ReadFile(yaml);
  EXPECT_THAT(y, HasSubstr("image: floor.pgm"));
  const double resolution = NumberAfter(y, "resolution: ");
  EXPECT_NEAR(resolution, 1.0 / 35.0, 1e-6);
  EXPECT_THAT(y, HasSubstr("origin: ["));
  EXPECT_THAT(y, HasSubstr("occupied_thresh: 0.65"));
  const std::string pgm = ReadFile(tmp.path() / "floor.pgm");
  // P5, comment lines, width height, maxval, one byte a pixel.
  std::istringstream header(pgm);
  std::string magic, line;
  int width = 0, height = 0, maxval = 0;
  std::getline(header, magic);
  while (header.peek() == '#') std::getline(header, line);
  header >> width >> height >> maxval;
  ASSERT_EQ(magic, "P5");
  EXPECT_EQ(maxval, 255);
  EXPECT_GT(width, 50);
  EXPECT_GT(height, 50);
  const size_t pixels = static_cast<size_t>(width) * height;
  ASSERT_GE(pgm.size(), pixels);
  const std::string body = pgm.substr(pgm.size() - pixels);
  // Scale mode: pixel 255 (1 - p) for known cells, 205 for unknown ones.
  int walls = 0, free_cells = 0;
  for (const char c : body) {
    const auto v = static_cast<unsigned char>(c);
    if (v < 128) ++walls;       // p > 0.5.
    if (v > 230) ++free_cells;  // p < 0.1.
  }
  std::printf("map %d x %d: %d cells p > 0.5, %d p < 0.1\n",
              width,
              height,
              walls,
              free_cells);
  EXPECT_THAT(y, HasSubstr("mode: scale"));
  // Measured: 170 and 44959 of 677 x 159 cells.
  EXPECT_GT(walls, 100);
  EXPECT_GT(free_cells, 20000);
  // A run without a map says so.
  r = RunCommand({bin,
                  "export",
                  "map",
                  "2",
                  "--data",
                  data.string(),
                  "-o",
                  yaml.string()});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("has no occupancy grid"));

  // Relative error of the stored run against the survey's ground truth,
  // and the same through a generated relations file.
  r = RunCommand({bin,
                  "eval",
                  "relations",
                  "--est",
                  "1",
                  "--data",
                  data.string(),
                  "--max-distance",
                  "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const double mean = NumberAfter(r.out, "translational_error.mean ");
  std::printf("relative error within 1 m: mean %.4f m\n", mean);
  EXPECT_GT(mean, 0.005);  // Measured 0.0126 m.
  EXPECT_LT(mean, 0.02);
  EXPECT_THAT(r.out, HasSubstr("rotational_error.std"));
  const fs::path gt = tmp.path() / "gt.txt";
  r = RunCommand({bin,
                  "export",
                  "groundtruth",
                  survey,
                  "--data",
                  data.string(),
                  "-o",
                  gt.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path relations = tmp.path() / "gt.relations";
  r = RunCommand({bin,
                  "eval",
                  "make-relations",
                  "--ref",
                  gt.string(),
                  "-o",
                  relations.string(),
                  "--max-distance",
                  "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto with_file = RunCommand({bin,
                               "eval",
                               "relations",
                               "--est",
                               "1",
                               "--data",
                               data.string(),
                               "--relations",
                               relations.string()});
  ASSERT_EQ(with_file.exit_code, 0) << with_file.err;
  // Relations between ground-truth poses (not only the run's frame times):
  // the same scale of error.
  EXPECT_GT(NumberAfter(with_file.out, "compared_relations "), 10);
  EXPECT_LT(NumberAfter(with_file.out, "translational_error.mean "), 0.1);
}

}  // namespace
}  // namespace rfs
