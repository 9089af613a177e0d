#include "storage/fingerprint_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/run_store.h"
#include "storage/testing/survey_database.h"

namespace rfs::storage {
namespace {

using ::testing::HasSubstr;

// The survey's run 1, which the maps are built from.
class FingerprintStoreTest : public testing::SurveyDatabaseTest {
 protected:
  void SetUp() override {
    SurveyDatabaseTest::SetUp();
    if (HasFatalFailure()) return;
    NewRun run;
    run.survey_id = SurveyId("s1");
    run.variant = "odometry";
    run.spec_json = "{}";
    auto id = RunStore(*db_).Insert(run, Time::FromNs(1));
    ASSERT_TRUE(id.ok()) << id.status();
    run_ = *id;
  }
  RunId run_;
};

RFS_INSTANTIATE_BACKEND_TESTS(FingerprintStoreTest);

TEST_P(FingerprintStoreTest, InsertsSavesLoadsAndBumpsVersions) {
  FingerprintStore store(*db_);
  NewFingerprintMap m;
  m.survey_id = SurveyId("s1");
  m.run = run_;
  m.name = "floor 2";
  m.options_json = R"({"site_spacing_m":2})";
  auto id = store.Insert(m, Time::FromNs(5));
  ASSERT_TRUE(id.ok()) << id.status();
  auto got = store.Find(*id);
  ASSERT_TRUE(got.ok() && got->has_value());
  EXPECT_EQ((*got)->state, JobState::kQueued);
  EXPECT_EQ((*got)->run, run_);
  EXPECT_EQ((*got)->version, 0);
  EXPECT_FALSE(store.LoadCbor(*id)->has_value());

  FingerprintMapContent c;
  c.cbor = std::string("\xa1\x61x\x01", 4);
  c.site_count = 12;
  c.ap_count = 30;
  c.summary_json = R"({"sites":12})";
  ASSERT_TRUE(store.SaveContent(*id, c, Time::FromNs(9)).ok());
  got = store.Find(*id);
  EXPECT_EQ((*got)->state, JobState::kDone);
  EXPECT_EQ((*got)->site_count, 12);
  EXPECT_EQ((*got)->ap_count, 30);
  EXPECT_EQ((*got)->version, 1);
  EXPECT_EQ((*got)->finished_at, Time::FromNs(9));
  EXPECT_EQ(**store.LoadCbor(*id), c.cbor);

  // A second map and a rewrite: versions keep growing across the table, so
  // the change token moves whenever any map is written.
  auto second = store.Insert(m, Time::FromNs(6));
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(*store.ChangeToken(), std::make_pair(int64_t{1}, int64_t{1}));
  ASSERT_TRUE(store.SaveContent(*second, c, Time::FromNs(10)).ok());
  ASSERT_TRUE(store.SaveContent(*id, c, Time::FromNs(11)).ok());
  EXPECT_EQ((*store.Find(*id))->version, 3);
  EXPECT_EQ(*store.ChangeToken(), std::make_pair(int64_t{3}, int64_t{2}));
  EXPECT_EQ(store.List()->size(), 2u);
  EXPECT_EQ(store.List(JobState::kQueued)->size(), 0u);
}

TEST_P(FingerprintStoreTest, RefusesBadInputNamingTheField) {
  FingerprintStore store(*db_);
  NewFingerprintMap m;
  m.survey_id = SurveyId("s1");
  m.name = "";
  auto bad = store.Insert(m, {});
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(bad.status().ToString(), HasSubstr("name"));
  m.name = "x";
  m.frame = "world";
  EXPECT_THAT(store.Insert(m, {}).status().ToString(), HasSubstr("frame"));
  m.frame = "map";
  m.survey_id = SurveyId("nope");
  EXPECT_EQ(store.Insert(m, {}).status().code(), StatusCode::kNotFound);
  m.survey_id = SurveyId("s1");
  m.run = RunId(77);
  EXPECT_EQ(store.Insert(m, {}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store.SetState(99, JobState::kDone).code(), StatusCode::kNotFound);
  EXPECT_EQ(store.LoadCbor(99).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store.SaveContent(99, {}, {}).code(), StatusCode::kInvalidArgument);
}

TEST_P(FingerprintStoreTest, MapsGoWithTheirSurvey) {
  FingerprintStore store(*db_);
  NewFingerprintMap m;
  m.survey_id = SurveyId("s1");
  m.name = "a";
  ASSERT_TRUE(store.Insert(m, {}).ok());
  ASSERT_TRUE(db_->Exec("DELETE FROM runs").ok());
  ASSERT_TRUE(db_->Exec("DELETE FROM surveys").ok());
  EXPECT_TRUE(store.List()->empty());
}

}  // namespace
}  // namespace rfs::storage
