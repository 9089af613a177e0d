// rfsurvey demo end to end on a short survey: the server, the simulation, the
// resumable upload, every variant as a job, the fingerprint map and the
// next-day walk located, the table and the plots.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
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
                                     "150",
                                     "--port",
                                     "0",
                                     "--exit",
                                     "--data",
                                     (tmp.path() / "data").string(),
                                     "--out",
                                     out.string()},
                                    std::chrono::seconds(420));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.err, HasSubstr("[7/7] results"));
  EXPECT_THAT(r.err, HasSubstr("ingested as survey sim-office-s1"));
  // Every variant's row is done with an ATE in metres. 150 s from the
  // default start sees three QR codes, enough to register every +qr run;
  // the best registered run (building frame, no alignment) is under the
  // issue's 0.5 m (measured: rgbd+qr 0.07 m, odometry+bearing+qr 0.19 m).
  const std::regex row(
      R"(\n([a-z+]+)\s+\d+\s+(\w+)\s+([0-9.]+|-)\s+(map|building|-)?\s+[0-9.]+\s+([0-9.]+|-)(?=\n))");
  std::map<std::string, std::pair<std::string, double>> rows;
  EXPECT_THAT(r.out, HasSubstr("from start (m)"));
  for (auto it = std::sregex_iterator(r.out.begin(), r.out.end(), row);
       it != std::sregex_iterator();
       ++it) {
    const std::smatch& m = *it;
    rows[m[1]] = {m[2], m[3] == "-" ? -1.0 : std::stod(m[3])};
    // A map-frame run placed by its start alone is never closer to the truth
    // than after its best SE(2) fit; building-frame runs have no such column.
    if (m[4] == "map") {
      ASSERT_NE(m[5], "-") << m[0];
      EXPECT_GE(std::stod(m[5]), std::stod(m[3]) - 1e-3) << m[0];
    } else if (m[4] == "building") {
      EXPECT_EQ(m[5], "-") << m[0];
    }
  }
  for (const char* v : {"odometry",
                        "odometry+bearing",
                        "odometry+qr",
                        "odometry+bearing+qr",
                        "rgbd",
                        "rgbd+qr",
                        "dpslam",
                        "dpslam+qr",
                        "graph",
                        "graph+qr"}) {
    ASSERT_TRUE(rows.contains(v)) << v << "\n" << r.out;
    EXPECT_EQ(rows[v].first, "done") << v << "\n" << r.out;
    EXPECT_GT(rows[v].second, 0.0) << v;
  }
  EXPECT_LT(rows["odometry"].second, 1.0);
  double best_registered = 1e9;
  for (const auto& [name, state_ate] : rows) {
    if (name.ends_with("+qr")) {
      best_registered = std::min(best_registered, state_ate.second);
    }
  }
  EXPECT_LT(best_registered, 0.5) << r.out;
  std::smatch m;
  // The next-day walk located through POST /api/v1/locate on the map the
  // demo built from the best registered SLAM run's trajectory (not the
  // ground truth): every method's row, KL's median under the issue's 2 m
  // (measured 0.5-0.6 m over the surveyed corridors).
  EXPECT_TRUE(std::regex_search(
      r.out, std::regex(R"(; map \S+ from [a-z+]+\+qr run \d+ \(building)")))
      << r.out;
  for (const char* method : {"kl", "knn", "horus"}) {
    ASSERT_TRUE(std::regex_search(
        r.out,
        m,
        std::regex(std::string("\n") + method +
                   R"(\s+([0-9.]+)\s+([0-9.]+)\s+([0-9.]+)\s+0\n)")))
        << method << "\n"
        << r.out;
    if (std::string(method) == "kl") {
      EXPECT_LT(std::stod(m[1]), 2.0) << r.out;
    }
  }
  EXPECT_THAT(r.out, HasSubstr("windows of 3 s within 2 m"));
  EXPECT_TRUE(std::filesystem::file_size(out / "localisation_cdf.png") > 5000);
  EXPECT_THAT(r.out, HasSubstr("analyst token: rfs_"));
  EXPECT_TRUE(std::filesystem::file_size(out / "trajectories.png") > 10000);
}

}  // namespace
}  // namespace rfs
