// Interoperability: the stock tus-js-client (npm, tests/tus-js) uploads a
// bundle to the real server, aborting after its first chunk and resuming
// from the upload URL; the survey is then the same as a direct ingest.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>

#include "storage/sha256.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"

namespace rfs {
namespace {

std::filesystem::path FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const auto candidate = std::filesystem::path(dir) / name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(candidate, ec)) return candidate;
  }
  return {};
}

TEST(TusJsClientTest, StockClientUploadsAndResumesABundle) {
  const auto node = FindOnPath("node");
  const auto dir = rfs::testing::SourceDir() / "tests" / "tus-js";
  if (node.empty()) GTEST_FAIL() << "node is not installed";
  if (!std::filesystem::exists(dir / "node_modules" / "tus-js-client")) {
    GTEST_FAIL() << "run `npm ci` in " << dir
                 << " (scripts/test does) to install tus-js-client";
  }
  testing::TestServer s;
  const auto bundle = testing::MakeBundle(s.tmp(), "tusjs-1", 3.0);
  const std::string sha = storage::Sha256Hex(testing::ReadFile(bundle));
  const auto run = testing::RunCommand({node.string(),
                                        (dir / "upload.cjs").string(),
                                        s.url(),
                                        s.tokens().upload,
                                        bundle.string(),
                                        sha,
                                        std::to_string(1 << 20)},
                                       std::chrono::seconds(60));
  ASSERT_EQ(run.exit_code, 0) << run.err << run.out;
  const auto printed = nlohmann::json::parse(run.out, nullptr, false);
  ASSERT_TRUE(printed.is_object()) << run.out;
  EXPECT_EQ(printed["resumed_from"], 1 << 20)
      << "the second client went on from the first chunk";
  const std::string url = printed["url"].get<std::string>();
  const std::string path = url.substr(url.find("/api/v1/uploads/"));

  auto c = s.Client(s.tokens().upload);
  const auto done = testing::WaitForUpload(*c, path, std::chrono::seconds(30));
  ASSERT_EQ(done["status"], "ingested") << done.dump(2);
  EXPECT_EQ(done["survey_id"], "tusjs-1");
  ASSERT_TRUE(testing::DirectIngest(bundle, s.tmp() / "direct").ok());
  auto uploaded = testing::LoadSurvey(s.data_dir(), SurveyId("tusjs-1"));
  auto reference = testing::LoadSurvey(s.tmp() / "direct", SurveyId("tusjs-1"));
  ASSERT_TRUE(uploaded.ok()) << uploaded.status();
  ASSERT_TRUE(reference.ok());
  EXPECT_EQ(*uploaded, *reference);
}

}  // namespace
}  // namespace rfs
