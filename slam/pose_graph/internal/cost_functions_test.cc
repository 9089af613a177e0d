#include "slam/pose_graph/internal/cost_functions.h"

#include <gtest/gtest.h>

#include "slam/internal/gaussian.h"

namespace rfs::slam::internal {
namespace {

// The analytic chi2 edge equals the automatic one, residuals and Jacobians,
// at random poses (angles across the wrap included).
TEST(CostFunctionsTest, AnalyticChi2EdgeMatchesAutomaticDerivatives) {
  Gaussian noise(3);
  for (int trial = 0; trial < 200; ++trial) {
    const Rigid2d z(noise.Next(), noise.Next(), 3 * noise.Next());
    Eigen::Matrix3d a = Eigen::Matrix3d::Random();
    const Eigen::Matrix3d sqrt_info =
        a.transpose() * a + Eigen::Matrix3d::Identity();
    std::unique_ptr<ceres::CostFunction> analytic(
        new AnalyticChi2EdgeCost(z, sqrt_info));
    std::unique_ptr<ceres::CostFunction> automatic(
        Chi2EdgeCost::Create(z, sqrt_info, false));
    double p[3] = {5 * noise.Next(), 5 * noise.Next(), 3 * noise.Next()};
    double q[3] = {5 * noise.Next(), 5 * noise.Next(), 3 * noise.Next()};
    const double* params[2] = {p, q};
    double r1[3], r2[3], ja1[9], jb1[9], ja2[9], jb2[9];
    double* j1[2] = {ja1, jb1};
    double* j2[2] = {ja2, jb2};
    ASSERT_TRUE(analytic->Evaluate(params, r1, j1));
    ASSERT_TRUE(automatic->Evaluate(params, r2, j2));
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(r1[i], r2[i], 1e-9) << trial;
    for (int i = 0; i < 9; ++i) {
      EXPECT_NEAR(ja1[i], ja2[i], 1e-9) << trial << " " << i;
      EXPECT_NEAR(jb1[i], jb2[i], 1e-9) << trial << " " << i;
    }
  }
}

}  // namespace
}  // namespace rfs::slam::internal
