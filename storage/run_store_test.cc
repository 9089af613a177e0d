#include "storage/run_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "storage/survey_store.h"
#include "storage/testing/survey_database.h"

namespace rfs::storage {
namespace {

class RunStoreTest : public testing::SurveyDatabaseTest {};

RFS_INSTANTIATE_BACKEND_TESTS(RunStoreTest);

TEST_P(RunStoreTest, InsertsFindsListsAndCascadesWithTheSurvey) {
  RunStore store(*db_);
  NewRun run;
  run.survey_id = SurveyId("s1");
  run.variant = "odometry";
  run.spec_json = R"({"variant":"odometry"})";
  run.seed = 7;
  auto id = store.Insert(run, Time::FromNs(9));
  ASSERT_TRUE(id.ok()) << id.status();
  auto got = store.Find(*id);
  ASSERT_TRUE(got.ok());
  ASSERT_TRUE(got->has_value());
  EXPECT_EQ((*got)->survey_id, SurveyId("s1"));
  EXPECT_EQ((*got)->seed, 7);
  EXPECT_EQ((*got)->state, JobState::kQueued);
  EXPECT_EQ((*got)->created_at, Time::FromNs(9));
  ASSERT_TRUE(store.SetState(*id, JobState::kRunning).ok());
  auto list = store.ListBySurvey(SurveyId("s1"), 10, 0);
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].state, JobState::kRunning);

  run.survey_id = SurveyId("missing");
  EXPECT_EQ(store.Insert(run, {}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store.ListBySurvey(SurveyId("missing"), 10, 0).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store.SetState(RunId(99), JobState::kDone).code(),
            StatusCode::kNotFound);

  ASSERT_TRUE(SurveyStore(*db_).Delete(SurveyId("s1")).ok());
  EXPECT_FALSE(store.Find(*id)->has_value());
}

TEST_P(RunStoreTest, ResultsRoundTripAreReplacedAndCascade) {
  RunStore store(*db_);
  NewRun run;
  run.survey_id = SurveyId("s1");
  run.variant = "odometry";
  run.spec_json = "{}";
  auto id = store.Insert(run, Time::FromNs(1));
  ASSERT_TRUE(id.ok()) << id.status();
  NewRun derived = run;
  derived.variant = "odometry+qr";
  derived.source_run = *id;
  auto derived_id = store.Insert(derived, Time::FromNs(2));
  ASSERT_TRUE(derived_id.ok()) << derived_id.status();
  EXPECT_EQ((*store.Find(*derived_id))->source_run, *id);

  RunResults results;
  for (int i = 0; i < 3; ++i) {
    results.map_poses.push_back(
        {Time::FromNs(10 + i),
         Rigid3d::FromRigid2(Rigid2d(i * 0.5, -i * 0.25, 0.1 * i)),
         i == 1 ? "tinyslam" : "visual"});
  }
  results.building_poses = {results.map_poses[0]};
  results.artifacts.push_back({"map.pgm",
                               "image/x-portable-graymap",
                               std::string("P5\n1 1\n255\n\0", 13)});
  results.summary_json = R"({"steps":3})";
  results.metrics_json = R"({"ate_rmse_m":0.1})";
  results.code_version = "0.1.0 (abc)";
  ASSERT_TRUE(store.SaveResults(*id, results, Time::FromNs(50)).ok());

  auto got = store.Find(*id);
  ASSERT_TRUE(got.ok() && got->has_value());
  EXPECT_EQ((*got)->state, JobState::kDone);
  EXPECT_EQ((*got)->summary_json, results.summary_json);
  EXPECT_EQ((*got)->metrics_json, results.metrics_json);
  EXPECT_EQ((*got)->code_version, "0.1.0 (abc)");
  EXPECT_EQ((*got)->finished_at, Time::FromNs(50));
  auto poses = store.Poses(*id, PoseFrame::kMap);
  ASSERT_TRUE(poses.ok()) << poses.status();
  ASSERT_EQ(poses->size(), 3u);
  EXPECT_EQ((*poses)[1].t, Time::FromNs(11));
  EXPECT_EQ((*poses)[1].source, "tinyslam");
  EXPECT_NEAR((*poses)[2].frame_T_base.translation().x(), 1.0, 1e-12);
  EXPECT_NEAR((*poses)[2].frame_T_base.rotation().angularDistance(
                  results.map_poses[2].frame_T_base.rotation()),
              0.0,
              1e-12);
  EXPECT_EQ(store.Poses(*id, PoseFrame::kBuilding)->size(), 1u);
  auto artifacts = store.Artifacts(*id);
  ASSERT_EQ(artifacts->size(), 1u);
  EXPECT_EQ((*artifacts)[0].size_bytes, 13);
  auto pgm = store.FindArtifact(*id, "map.pgm");
  ASSERT_TRUE(pgm.ok() && pgm->has_value());
  EXPECT_EQ((*pgm)->bytes, results.artifacts[0].bytes);
  EXPECT_FALSE(store.FindArtifact(*id, "cloud.ply")->has_value());

  // A retried job writes its results again: they replace the old ones.
  results.map_poses.pop_back();
  results.artifacts.clear();
  ASSERT_TRUE(store.SaveResults(*id, results, Time::FromNs(60)).ok());
  EXPECT_EQ(store.Poses(*id, PoseFrame::kMap)->size(), 2u);
  EXPECT_TRUE(store.Artifacts(*id)->empty());

  // Bad poses are refused with the index named, and nothing is written.
  RunResults bad = results;
  bad.map_poses[1].t = bad.map_poses[0].t;
  Status s = store.SaveResults(*id, bad, Time::FromNs(70));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.context(), "map_poses[1]");
  EXPECT_EQ(store.SaveResults(RunId(99), results, {}).code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store.Poses(RunId(99), PoseFrame::kMap).status().code(),
            StatusCode::kNotFound);

  ASSERT_TRUE(SurveyStore(*db_).Delete(SurveyId("s1")).ok());
  auto count = db_->QueryInt64("SELECT count(*) FROM run_poses");
  EXPECT_EQ(*count, 0);
}

}  // namespace
}  // namespace rfs::storage
