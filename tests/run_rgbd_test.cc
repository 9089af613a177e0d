// The rgbd variant through the run job: a short simulated survey
// ingested, `rfsurvey run --variant rgbd`, its trajectory checked against
// the ground truth, its summary's failure accounting, and the fused model
// read back with `rfsurvey export cloud`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>

#include "core/testing/test_env.h"
#include "sim/simulator.h"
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

// A binary little-endian PLY of float x y z and uchar r g b: the vertex
// count, or -1 when the header or the size is wrong. Checks every
// coordinate is finite and within `bound_m` of the origin.
long ParsePly(const std::string& ply, double bound_m) {
  const std::string end = "end_header\n";
  const size_t header_end = ply.find(end);
  if (ply.rfind("ply\nformat binary_little_endian 1.0\n", 0) != 0 ||
      header_end == std::string::npos) {
    return -1;
  }
  const std::string header = ply.substr(0, header_end);
  const size_t v = header.find("element vertex ");
  if (v == std::string::npos) return -1;
  const long n = std::stol(header.substr(v + 15));
  for (const char* p : {"property float x",
                        "property float y",
                        "property float z",
                        "property uchar red",
                        "property uchar green",
                        "property uchar blue"}) {
    if (header.find(p) == std::string::npos) return -1;
  }
  const size_t body = header_end + end.size();
  if (ply.size() != body + static_cast<size_t>(n) * 15) return -1;
  for (long i = 0; i < n; ++i) {
    float xyz[3];
    std::memcpy(xyz, ply.data() + body + i * 15, sizeof xyz);
    for (float c : xyz) {
      if (!std::isfinite(c) || std::abs(c) > bound_m) return -1;
    }
  }
  return n;
}

TEST(RunRgbdTest, SimulatedSurveyTrackedWithModel) {
  rfs::testing::TempDir tmp;
  const std::filesystem::path data = tmp.path() / "data";
  const std::string bin = RfsurveyBinary().string();

  // 40 s of the paper's office floor at 5 Hz, 640x480: 9.2 m of driving
  // with on-the-spot turns. (At 320x240 ORB finds too few keypoints on the
  // simulated walls: 57 % of the steps fail and fall back.)
  sim::SimulationOptions o;
  o.world = "office";
  o.duration_s = 40;
  o.frame_rate_hz = 5;
  const auto ingested =
      rfs::testing::SimulateAndIngest(o, tmp.path() / "office.tar", data);
  ASSERT_TRUE(ingested.ok()) << ingested.status();
  const std::string survey = ingested->survey_id;

  auto r = RunVariant(data,
                      survey,
                      "rgbd",
                      {"--options-json", R"({"features": {"type": "orb"}})"},
                      std::chrono::seconds(120));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "1\n");
  std::printf("%s", r.err.c_str());

  auto dir = storage::DataDir::Open(data, /*create=*/false);
  ASSERT_TRUE(dir.ok()) << dir.status();
  storage::RunStore store(dir->db());
  auto run = store.Find(RunId(1));
  ASSERT_TRUE(run.ok() && run->has_value());
  EXPECT_EQ((*run)->state, storage::JobState::kDone);
  EXPECT_EQ((*run)->variant, "rgbd");

  const nlohmann::json metrics = nlohmann::json::parse((*run)->metrics_json);
  ASSERT_TRUE(metrics.contains("ate_map")) << metrics.dump();
  const double ate_m = metrics["ate_map"]["rmse"].get<double>();
  std::printf("rgbd on the simulated office: ATE %.3f m\n", ate_m);
  // Measured 2.7 cm (the odometry variant on the same survey: 3.3 cm).
  EXPECT_LT(ate_m, 0.05);

  const nlohmann::json summary = nlohmann::json::parse((*run)->summary_json);
  std::printf("%s\n", summary.dump(1).c_str());
  EXPECT_EQ(summary["frames"].get<int64_t>(), ingested->frames);
  EXPECT_GE(summary["keyframes"].get<int>(), 2);
  const double failed_share = summary["failed_share"].get<double>();
  EXPECT_LT(failed_share, 0.1);
  EXPECT_EQ(summary["odometry_source"], "commands");
  EXPECT_GT(summary["ms_per_frame"]["features"]["median"].get<double>(), 0);
  EXPECT_GT(summary["ms_per_frame"]["motion"]["median"].get<double>(), 0);

  // Every pose says where it came from; the failed steps are the fallback
  // ones.
  auto poses = store.Poses(RunId(1), storage::PoseFrame::kMap);
  ASSERT_TRUE(poses.ok()) << poses.status();
  EXPECT_EQ(static_cast<int64_t>(poses->size()), ingested->frames);
  int fallback = 0;
  for (const storage::RunPose& p : *poses) {
    EXPECT_TRUE(p.source == "rgbd" || p.source == "odometry-fallback")
        << p.source;
    fallback += p.source == "odometry-fallback";
  }
  EXPECT_EQ(fallback, summary["fallback_steps"].get<int>());
  EXPECT_EQ(summary["failed_steps"].get<int>(),
            summary["fallback_steps"].get<int>());

  const std::string ply = (tmp.path() / "model.ply").string();
  r = RunCommand(
      {bin, "export", "cloud", "1", "--data", data.string(), "-o", ply});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The office floor is 20 m across: the model stays within it.
  const long points = ParsePly(ReadFile(ply), 50);
  EXPECT_GT(points, 1000);
  EXPECT_EQ(points, summary["model_points"].get<long>());

  auto missing = RunCommand(
      {bin, "export", "cloud", "2", "--data", data.string(), "-o", ply});
  EXPECT_EQ(missing.exit_code, 4) << missing.err;
}

}  // namespace
}  // namespace rfs
