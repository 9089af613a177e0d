#include <gtest/gtest.h>

#include <cmath>

#include "server/runs/run_job.h"

namespace rfs::server::runs {
namespace {

// A trajectory in space: a hand-held camera's (up and down 0.4 m, tilted
// 20 degrees), or a robot's on the floor (flat).
std::vector<GroundTruthPose> Walk(bool hand_held) {
  std::vector<GroundTruthPose> poses;
  for (int k = 0; k < 200; ++k) {
    const double s = 0.05 * k;
    const Eigen::Vector3d t(std::cos(s) * 2,
                            std::sin(s) * 2,
                            hand_held ? 1.2 + 0.2 * std::sin(3 * s) : 0.0);
    const Eigen::Quaterniond q =
        Eigen::AngleAxisd(s + M_PI / 2, Eigen::Vector3d::UnitZ()) *
        Eigen::AngleAxisd(hand_held ? 0.35 : 0.0, Eigen::Vector3d::UnitX());
    poses.push_back({Time::FromSeconds(s), Rigid3d(t, q)});
  }
  return poses;
}

// The same trajectory seen from another frame, rotated about a horizontal
// axis: only an SE(3) fit puts it back, and a planar ground truth keeps
// the SE(2) fit.
TEST(RunMetricsTest, AlignsInSe3WhenTheGroundTruthLeavesThePlane) {
  for (const bool hand_held : {true, false}) {
    SurveyInputs inputs;
    inputs.records.Of<streams::GroundTruth>() = Walk(hand_held);
    const Rigid3d other_T_world(
        Eigen::Vector3d(0.5, -1.0, hand_held ? 0.3 : 0.0),
        Eigen::Quaterniond(Eigen::AngleAxisd(
            hand_held ? 0.4 : 0.0, Eigen::Vector3d(1, 1, 0).normalized())) *
            Eigen::Quaterniond(
                Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ())));
    storage::RunResults results;
    for (const GroundTruthPose& p : inputs.ground_truth()) {
      results.map_poses.push_back(
          {p.t, other_T_world * p.reference_T_body, "test"});
    }
    const nlohmann::json m = ComputeRunMetrics(inputs, results);
    ASSERT_TRUE(m.contains("ate_map")) << m.dump();
    EXPECT_EQ(m["ate_map"]["alignment"], hand_held ? "se3" : "se2");
    EXPECT_LT(m["ate_map"]["rmse"].get<double>(), 1e-6) << m.dump();
  }
}

}  // namespace
}  // namespace rfs::server::runs
