// rfsurvey demo end to end on a short survey: the server, the simulation, the
// resumable upload, every variant as a job, the table and the plot.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <regex>

#include "core/testing/test_env.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

using ::testing::HasSubstr;

TEST(DemoTest, ShortDemoPrintsEveryVariantWithItsAteAndDrawsThePlot) {
  rfs::testing::TempDir tmp;
  const auto out = tmp.path() / "out";
  auto r = rfs::testing::RunCommand({rfs::testing::RfsurveyBinary().string(),
                                     "demo",
                                     "--duration",
                                     "60",
                                     "--port",
                                     "0",
                                     "--exit",
                                     "--data",
                                     (tmp.path() / "data").string(),
                                     "--out",
                                     out.string()},
                                    std::chrono::seconds(240));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("[6/6] results"));
  EXPECT_THAT(r.err, HasSubstr("ingested as survey sim-office-s1"));
  // One row per variant, done, with an ATE in metres: dead reckoning over a
  // minute of the simulated office stays within a metre.
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      r.out, m, std::regex(R"(odometry\s+\d+\s+done\s+([0-9.]+)\s+map)")))
      << r.out;
  const double ate = std::stod(m[1]);
  EXPECT_GT(ate, 0.0);
  EXPECT_LT(ate, 1.0);
  ASSERT_TRUE(std::regex_search(
      r.out,
      m,
      std::regex(R"(odometry\+bearing\s+\d+\s+done\s+([0-9.]+)\s+map)")))
      << r.out;
  EXPECT_LT(std::stod(m[1]), 1.0);
  EXPECT_THAT(r.out, HasSubstr("analyst token: rfs_"));
  EXPECT_TRUE(std::filesystem::file_size(out / "trajectories.png") > 10000);
}

}  // namespace
}  // namespace rfs
