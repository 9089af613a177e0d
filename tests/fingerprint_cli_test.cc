// rfsurvey fingerprint build / list / export and eval locate --map, through
// the binary, on a simulated survey and next-day walk.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "core/testing/test_env.h"
#include "server/fingerprints/map_codec.h"
#include "tests/testing/run_command.h"

namespace rfs {
namespace {

using ::rfs::testing::RfsurveyBinary;
using ::rfs::testing::RunCommand;
using ::testing::HasSubstr;

// The median column of `method`'s row in eval locate's table.
double Median(const std::string& table, const std::string& method) {
  std::istringstream in(table);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::string name;
    double mean = 0, median = -1;
    row >> name >> mean >> median;
    if (name == method && row) return median;
  }
  return -1;
}

TEST(FingerprintCliTest, BuildsExportsAndEvaluatesAMapFromARun) {
  rfs::testing::TempDir tmp;
  const std::string bin = RfsurveyBinary().string();
  const std::string data = (tmp.path() / "data").string();
  const std::string survey = (tmp.path() / "s.tar").string();
  const std::string walk = (tmp.path() / "w.tar").string();
  auto r = RunCommand({bin,
                       "simulate",
                       "-o",
                       survey,
                       "--duration",
                       "300",
                       "--seed",
                       "1",
                       "--radio-seed",
                       "7",
                       "--rate-hz",
                       "0.2"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = RunCommand({bin,
                  "simulate",
                  "-o",
                  walk,
                  "--duration",
                  "300",
                  "--seed",
                  "2",
                  "--radio-seed",
                  "7",
                  "--walk",
                  "next-day"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(RunCommand({bin, "ingest", survey, "--data", data}).exit_code, 0);

  // A map needs a finished run: the build of a run that does not exist
  // fails, naming it.
  r = RunCommand({bin, "fingerprint", "build", "--data", data, "--run", "1"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("no run 1"));

  r = rfs::testing::RunVariant(
      data, "sim-office-s1", "groundtruth", {"--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "1\n");
  r = RunCommand({bin,
                  "fingerprint",
                  "build",
                  "--data",
                  data,
                  "--run",
                  "1",
                  "--options-json",
                  R"({"site_spacing_m": -1})"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("site_spacing_m"));
  r = RunCommand({bin, "fingerprint", "build", "--data", data, "--run", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string map_id = r.out.substr(0, r.out.size() - 1);
  // 300 s at 0.23 m/s, about 67 m: a site every metre, all 300 scans placed.
  EXPECT_THAT(r.err, HasSubstr("from 300 of 300 scans"));

  r = RunCommand({bin, "fingerprint", "list", "--data", data});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("done"));
  EXPECT_THAT(r.out, HasSubstr("building"));

  const std::string file = (tmp.path() / "map.json").string();
  r = RunCommand(
      {bin, "fingerprint", "export", map_id, "--data", data, "-o", file});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto map = server::fingerprints::DecodeMap(rfs::testing::ReadFile(file));
  ASSERT_TRUE(map.ok()) << map.status();
  EXPECT_GT(map->sites.size(), 30u);
  EXPECT_EQ(map->access_points.size(), 22u);

  // eval locate of the exported map on the walk, with more arguments.
  auto locate_walk = [&](std::vector<std::string> more) {
    std::vector<std::string> args = {
        bin, "eval", "locate", "--map", file, "--queries", walk};
    args.insert(args.end(), more.begin(), more.end());
    return RunCommand(args);
  };
  const std::string plot = (tmp.path() / "cdf.png").string();
  r = locate_walk({"--plot", plot});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The walk covers the whole office, the survey 67 m of it: the medians
  // are of every window, inside the surveyed part or not. Measured: KL 2.41
  // m, Horus 2.35 m, Sorensen 2.17 m, kNN 4.04 m.
  EXPECT_GT(Median(r.out, "kl"), 0);
  EXPECT_LT(Median(r.out, "kl"), 4.0) << r.out;
  EXPECT_LT(Median(r.out, "horus"), 4.0) << r.out;
  EXPECT_GT(Median(r.out, "knn"), 0);
  EXPECT_EQ(rfs::testing::ReadFile(plot).substr(1, 3), "PNG");
  // The same through the stored map's id.
  auto by_id = RunCommand({bin,
                           "eval",
                           "locate",
                           "--data",
                           data,
                           "--map",
                           map_id,
                           "--queries",
                           walk});
  ASSERT_EQ(by_id.exit_code, 0) << by_id.err;
  EXPECT_EQ(Median(by_id.out, "kl"), Median(r.out, "kl"));
  // Only the windows near the map's sites, as the demo asks: KL's median
  // under the issue's 2 m (measured: 73 of 149 windows, KL 0.43 m, Horus
  // 0.51 m, Sorensen 0.39 m, kNN 0.76 m).
  auto near = locate_walk({"--near-sites", "2"});
  ASSERT_EQ(near.exit_code, 0) << near.err;
  std::smatch m;
  ASSERT_TRUE(std::regex_search(
      near.out,
      m,
      std::regex(
          R"((\d+) windows of 3.0 s every 2.0 s, (\d+) of \d+ within 2.0 m)")))
      << near.out;
  EXPECT_LT(std::stoi(m[2]), std::stoi(m[1]));
  EXPECT_GT(std::stoi(m[2]), 0);
  EXPECT_LT(Median(near.out, "kl"), 2.0) << near.out;
  EXPECT_LT(Median(near.out, "kl"), Median(r.out, "kl")) << near.out;

  r = RunCommand({bin,
                  "eval",
                  "locate",
                  "--data",
                  data,
                  "--map",
                  "99",
                  "--queries",
                  walk});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("no fingerprint map 99"));
  r = RunCommand(
      {bin, "eval", "locate", "--map", file, "--queries", survey + ".missing"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr(".missing"));
  r = RunCommand({bin,
                  "eval",
                  "locate",
                  "--map",
                  file,
                  "--dataset",
                  data,
                  "--queries",
                  walk});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("either --dataset"));
}

}  // namespace
}  // namespace rfs
