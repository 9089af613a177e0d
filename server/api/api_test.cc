#include "server/api/api.h"

#include <gtest/gtest.h>

#include "server/api/render.h"

namespace rfs::server::api {
namespace {

TEST(ApiTest, LeavesArePointersToEveryNonObjectValue) {
  const auto leaves = Leaves(nlohmann::json::parse(
      R"({"variant":"rgbd","options":{"icp":{"iterations":30},"a/b":1},"list":[1,2],"empty":{}})"));
  std::map<std::string, nlohmann::json> got(leaves.begin(), leaves.end());
  EXPECT_EQ(got.size(), 5u);
  EXPECT_EQ(got["/variant"], "rgbd");
  EXPECT_EQ(got["/options/icp/iterations"], 30);
  EXPECT_EQ(got["/options/a~1b"], 1);
  EXPECT_EQ(got["/list"], nlohmann::json({1, 2}));
  EXPECT_EQ(got["/empty"], nlohmann::json::object());
}

TEST(ApiTest, UploadStatusFoldsTheJobIn) {
  storage::UploadRecord u;
  u.id = std::string(32, 'a');
  u.state = storage::UploadState::kComplete;
  storage::JobRecord job;
  job.id = JobId(4);
  job.state = storage::JobState::kDone;
  job.result_json = R"({"survey_id":"s1"})";
  auto j = UploadJson(u, job, std::nullopt);
  EXPECT_EQ(j["status"], "ingested");
  EXPECT_EQ(j["survey_id"], "s1");
  job.state = storage::JobState::kFailed;
  job.error_json = R"({"code":"invalid_bundle","message":"m","details":{}})";
  j = UploadJson(u, job, std::nullopt);
  EXPECT_EQ(j["status"], "failed");
  EXPECT_EQ(j["error"]["code"], "invalid_bundle");
  job.state = storage::JobState::kRunning;
  j = UploadJson(u, job, jobs::JobRunner::Live{0.5, "storing images (3)"});
  EXPECT_EQ(j["status"], "ingesting");
  EXPECT_EQ(j["job"]["progress"], 0.5);
  u.state = storage::UploadState::kReceiving;
  EXPECT_EQ(UploadJson(u, std::nullopt, std::nullopt)["status"], "receiving");
}

}  // namespace
}  // namespace rfs::server::api
