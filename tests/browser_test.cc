// The web viewer in a real browser: a simulated survey ingested
// with `rfsurvey ingest`, two odometry runs computed with `rfsurvey run`, a
// third run holding an occupancy grid (the simulated floor plan, stored
// through RunStore::SaveResults as a SLAM variant would), `rfsurvey serve`
// on an ephemeral port with the viewer the build put in place (as the demo
// starts it), and tests/browser/viewer_test.cjs driving Debian's headless
// chromium through playwright-core: every file of the viewer must answer
// 200 and no page may show stray text. Screenshots land in
// build/tests/browser-artifacts/; with RFS_UPDATE_DOCS=1 the comparison is
// copied to docs/viewer.png.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include "server/runs/export.h"
#include "server/tiles/occupancy_tiles.h"
#include "server/tiles/png.h"
#include "server/tiles/testing/floor_plan.h"
#include "sim/rgbd_renderer.h"
#include "sim/simulator.h"
#include "sim/world.h"
#include "storage/data_dir.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"
#include "tests/testing/server_process.h"
#include "tests/testing/sim_ingest.h"

namespace rfs {
namespace {

namespace fs = std::filesystem;
namespace tiles = server::tiles;
using rfs::testing::RfsurveyBinary;
using rfs::testing::RunCommand;

fs::path FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const auto candidate = fs::path(dir) / name;
    std::error_code ec;
    if (fs::is_regular_file(candidate, ec)) return candidate;
  }
  return {};
}

TEST(BrowserTest, ViewerSignsInComparesRunsStartsOneAndLocates) {
  const fs::path source = rfs::testing::SourceDir();
  const fs::path node = FindOnPath("node");
  const fs::path chromium = std::getenv("CHROMIUM")
                                ? fs::path(std::getenv("CHROMIUM"))
                                : fs::path("/usr/bin/chromium");
  if (node.empty()) GTEST_FAIL() << "node is not installed";
  if (!fs::exists(chromium)) GTEST_FAIL() << chromium << " is not installed";
  if (!fs::exists(source / "tests/browser/node_modules/playwright-core")) {
    GTEST_FAIL() << "run `npm ci` in tests/browser (scripts/test does)";
  }
  rfs::testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const std::string bin = RfsurveyBinary().string();

  // A 100-second survey of the paper's office floor, small frames.
  const auto ingested = rfs::testing::SimulateAndIngest(
      rfs::testing::SmallOfficeSurvey(100, 1), tmp.path() / "office.tar", data);
  ASSERT_TRUE(ingested.ok()) << ingested.status();
  const std::string survey = ingested->survey_id;

  rfs::testing::CommandResult r;
  for (const std::string options : {"{}", R"({"drift_rad_per_m":0.004})"}) {
    r = rfs::testing::RunVariant(
        data, survey, "odometry", {"--options-json", options});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  r = RunCommand({bin,
                  "token",
                  "create",
                  "--scope",
                  "analyst",
                  "--name",
                  "browser",
                  "--data",
                  data.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::string token = r.out;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) {
    token.pop_back();
  }
  {
    // What a SLAM variant with a grid stores: here the simulator's floor
    // plan over the ground-truth path.
    auto dir = storage::DataDir::Open(data, false);
    ASSERT_TRUE(dir.ok());
    auto world = sim::MakeWorld("office");
    ASSERT_TRUE(world.ok());
    std::vector<GroundTruthPose> gt;
    ASSERT_TRUE(storage::SurveyStore(dir->db())
                    .ForEach<streams::GroundTruth>(
                        SurveyId(survey),
                        {},
                        [&](std::span<const GroundTruthPose> b) {
                          gt.insert(gt.end(), b.begin(), b.end());
                          return Status::Ok();
                        })
                    .ok());
    storage::RunStore runs(dir->db());
    storage::NewRun n;
    n.survey_id = SurveyId(survey);
    n.variant = "floor-plan";
    n.spec_json = R"({"variant":"floor-plan","options":{},"seed":0})";
    auto id = runs.Insert(n, Time::FromNs(1));
    ASSERT_TRUE(id.ok()) << id.status();
    storage::RunResults res;
    res.map_poses = server::runs::GroundTruthPoses(gt);
    res.building_poses = res.map_poses;
    const auto files =
        tiles::FormatNav2Map(tiles::testing::FloorPlanGrid(*world));
    res.artifacts = {{"map.yaml", "application/yaml", files.yaml},
                     {"map.pgm", "image/x-portable-graymap", files.pgm}};
    res.summary_json = R"j({"text":"the simulator's floor plan (test data)"})j";
    auto tx = storage::Transaction::Begin(
        dir->db(), storage::Transaction::Mode::kImmediate);
    ASSERT_TRUE(tx.ok());
    ASSERT_TRUE(runs.SaveResults(*id, res, Time::FromNs(2)).ok());
    ASSERT_TRUE(tx->Commit().ok());
  }

  // A fingerprint map from the floor-plan run (run 3: building-frame poses).
  r = RunCommand(
      {bin, "fingerprint", "build", "--data", data.string(), "--run", "3"},
      std::chrono::seconds(60));
  ASSERT_EQ(r.exit_code, 0) << r.err;

  const fs::path log = tmp.path() / "serve.log";
  // As the demo starts it: the viewer the build put in place (build/web,
  // Leaflet fetched by the build), no --web-dir, no npm in the source tree.
  auto server =
      testing::ServerProcess::Start(data, 0, {"--job-workers", "1"}, log);
  ASSERT_NE(server, nullptr) << testing::ReadFile(log);
  if (const char* keep = std::getenv("RFS_BROWSER_KEEP")) {
    // For looking at the viewer by hand: a copy of the data directory.
    fs::remove_all(keep);
    fs::copy(data, keep, fs::copy_options::recursive);
    std::ofstream(fs::path(keep) / "token.txt") << token << "\n";
  }
  const fs::path out = fs::path(RFS_TEST_BINARY_DIR) / "browser-artifacts";
  fs::remove_all(out);
  const auto t0 = std::chrono::steady_clock::now();
  r = RunCommand({node.string(),
                  (source / "tests/browser/viewer_test.cjs").string(),
                  server->url(),
                  token,
                  survey,
                  out.string()},
                 std::chrono::seconds(90));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0)
          .count();
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err << "\nserver log:\n"
                            << testing::ReadFile(log).substr(0, 20000);
  std::printf("browser test: %.1f s: %s", seconds, r.out.c_str());
  EXPECT_LT(seconds, 60);
  for (const char* shot : {"surveys.png",
                           "compare.png",
                           "fingerprints.png",
                           "locate.png",
                           "compare-phone.png"}) {
    const std::string bytes = testing::ReadFile(out / shot);
    auto png = tiles::DecodePng(bytes);
    ASSERT_TRUE(png.ok()) << shot << ": " << png.status();
    EXPECT_GT(png->width, 300) << shot;
  }
  if (const char* update = std::getenv("RFS_UPDATE_DOCS");
      update != nullptr && std::string(update) == "1") {
    fs::copy_file(out / "compare.png",
                  source / "docs" / "viewer.png",
                  fs::copy_options::overwrite_existing);
  }
}

}  // namespace
}  // namespace rfs
