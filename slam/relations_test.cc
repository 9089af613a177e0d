#include "slam/relations.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

namespace rfs::slam {
namespace {

Trajectory Square() {
  // A 4 m square walked twice, one pose per metre: poses 0 and 4, 8, ...
  // coincide, so they relate across the loop.
  Trajectory t;
  for (int k = 0; k <= 8; ++k) {
    const int side = k % 4;
    const double angle = side * std::numbers::pi / 2;
    Eigen::Vector2d corners[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    const Rigid2d pose(corners[side] * 4.0, angle);
    t.push_back({Time::FromSeconds(k), Rigid3d::FromRigid2(pose)});
  }
  return t;
}

TEST(RelationsTest, GeneratesPairsWithinADistance) {
  const Trajectory reference = Square();
  RelationGeneratorOptions options;
  options.max_distance_m = 0.5;
  auto relations = GenerateRelations(reference, options);
  ASSERT_TRUE(relations.ok()) << relations.status();
  // Poses at one corner: (0, 4, 8), (1, 5), (2, 6), (3, 7): 3 + 1 + 1 + 1.
  EXPECT_EQ(relations->size(), 6u);
  for (const Relation& r : *relations) {
    EXPECT_LT(r.first_T_second.translation().norm(), 1e-9);
  }
  options.max_distance_m = 4.5;  // Neighbouring corners too.
  auto more = GenerateRelations(reference, options);
  ASSERT_TRUE(more.ok());
  EXPECT_GT(more->size(), 6u);
  options.min_separation = Duration::FromSeconds(5);
  auto apart = GenerateRelations(reference, options);
  ASSERT_TRUE(apart.ok());
  for (const Relation& r : *apart) EXPECT_GE((r.t2 - r.t1).seconds(), 5.0);
  options.max_distance_m = 0;
  EXPECT_EQ(GenerateRelations(reference, options).status().context(),
            "RelationGeneratorOptions.max_distance_m");
}

// The estimate is the reference with every pose after the first shifted by
// 0.1 m along x of the map and turned by 2 degrees more for each later
// pose: relation errors measure exactly that, whatever the global offset.
TEST(RelationsTest, ErrorsOfAKnownDistortion) {
  const Trajectory reference = Square();
  Trajectory estimate;
  for (size_t k = 0; k < reference.size(); ++k) {
    const Rigid3d bias = Rigid3d::FromRigid2(
        Rigid2d(5.0, -3.0, 0.3));  // A global offset changes nothing.
    const Rigid3d drift = Rigid3d::FromRigid2(
        Rigid2d(0, 0, static_cast<double>(k) * 2 * std::numbers::pi / 180));
    estimate.push_back(
        {reference[k].t, bias * reference[k].frame_T_body * drift});
  }
  RelationGeneratorOptions options;
  options.max_distance_m = 0.5;
  auto relations = GenerateRelations(reference, options);
  ASSERT_TRUE(relations.ok());
  auto errors = ComputeRelationErrors(estimate, *relations);
  ASSERT_TRUE(errors.ok()) << errors.status();
  EXPECT_EQ(errors->used, 6);
  EXPECT_EQ(errors->skipped, 0);
  // Pairs (0,4), (1,5), (2,6), (3,7), (4,8): 4 steps; (0,8): 8 steps.
  const double deg = std::numbers::pi / 180;
  EXPECT_NEAR(errors->rotation_rad.max, 16 * deg, 1e-9);
  EXPECT_NEAR(errors->rotation_rad.mean, (5 * 8 + 16) * deg / 6, 1e-9);
  EXPECT_NEAR(errors->translation_m.max, 0.0, 1e-9);  // Same positions.
  EXPECT_NEAR(errors->mean_squared_rotation_rad2,
              (5 * 64 + 256) * deg * deg / 6,
              1e-12);
  // The reference itself has no error; a missing estimate time is counted.
  auto none = ComputeRelationErrors(reference, *relations);
  ASSERT_TRUE(none.ok());
  EXPECT_LT(none->translation_m.max, 1e-12);
  Trajectory sparse(estimate.begin(), estimate.begin() + 5);
  auto partial = ComputeRelationErrors(sparse, *relations);
  ASSERT_TRUE(partial.ok());
  EXPECT_EQ(partial->used, 1);  // Only (0, 4) has both ends in poses 0..4.
  EXPECT_EQ(partial->skipped, 5);
  EXPECT_EQ(ComputeRelationErrors(Trajectory(), *relations).status().code(),
            StatusCode::kInvalidArgument);
}

// Loop revisits: in the square walked twice (a pose at each corner, 4 m
// apart), every pair within 0.5 m lies one or two laps apart (16 or 32 m of
// path): all six are revisits at 10 m, only (0, 8) at 20 m. From a file (no
// reference path) the estimate's own path decides the same.
TEST(RelationsTest, LoopRevisitsAreReportedApart) {
  const Trajectory reference = Square();
  Trajectory estimate;
  for (size_t k = 0; k < reference.size(); ++k) {
    estimate.push_back({reference[k].t,
                        reference[k].frame_T_body *
                            Rigid3d::FromRigid2(Rigid2d(0.01 * k, 0, 0))});
  }
  RelationGeneratorOptions generate;
  generate.max_distance_m = 0.5;
  auto relations = GenerateRelations(reference, generate);
  ASSERT_TRUE(relations.ok());
  EXPECT_DOUBLE_EQ((*relations)[0].reference_path_m, 16.0);
  RelationErrorOptions options;
  auto errors = ComputeRelationErrors(estimate, *relations, options);
  ASSERT_TRUE(errors.ok()) << errors.status();
  EXPECT_EQ(errors->revisits, 6);
  EXPECT_DOUBLE_EQ(errors->revisit_translation_m.mean,
                   errors->translation_m.mean);
  options.revisit_min_path_m = 20.0;
  errors = ComputeRelationErrors(estimate, *relations, options);
  ASSERT_TRUE(errors.ok());
  ASSERT_EQ(errors->revisits, 1);
  // Pose 8 carries 0.08 m along its heading, pose 0 none.
  EXPECT_NEAR(errors->revisit_translation_m.mean, 0.08, 1e-9);
  std::vector<Relation> from_file = *relations;
  for (Relation& r : from_file) r.reference_path_m = -1;
  errors = ComputeRelationErrors(estimate, from_file, options);
  ASSERT_TRUE(errors.ok());
  EXPECT_EQ(errors->revisits, 1);
  options.revisit_min_path_m = -1;
  EXPECT_EQ(
      ComputeRelationErrors(estimate, from_file, options).status().context(),
      "RelationErrorOptions.revisit_min_path_m");
}

TEST(RelationsTest, FileRoundTripAndErrors) {
  std::vector<Relation> relations = {
      {Time::FromSeconds(1.5),
       Time::FromSeconds(2.25),
       Rigid3d(Eigen::Vector3d(0.5, -0.25, 0.0),
               Eigen::Quaterniond(
                   Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ())))}};
  const std::string text = FormatRelations(relations);
  auto parsed = ParseRelations("# Kümmerle relations\n" + text);
  ASSERT_TRUE(parsed.ok()) << parsed.status();
  ASSERT_EQ(parsed->size(), 1u);
  EXPECT_EQ((*parsed)[0].t1, relations[0].t1);
  EXPECT_EQ((*parsed)[0].t2, relations[0].t2);
  EXPECT_NEAR(((*parsed)[0].first_T_second.translation() -
               relations[0].first_T_second.translation())
                  .norm(),
              0,
              1e-12);
  EXPECT_NEAR((*parsed)[0].first_T_second.rotation().angularDistance(
                  relations[0].first_T_second.rotation()),
              0,
              1e-12);
  // Kümmerle's order: x y z roll pitch yaw.
  auto yaw = ParseRelations("10 11 1 2 0 0 0 1.5");
  ASSERT_TRUE(yaw.ok());
  EXPECT_NEAR(Eigen::AngleAxisd((*yaw)[0].first_T_second.rotation()).angle(),
              1.5,
              1e-12);
  auto short_line = ParseRelations("1 2 3\n", "intel.relations");
  EXPECT_EQ(short_line.status().context(), "intel.relations:1");
  auto bad = ParseRelations("1 2 0 0 0 0 nan 0\n", "r");
  EXPECT_EQ(bad.status().context(), "r:1: pitch");
}

TEST(RelationOptionsTest, SpansOfTimeAreOfferedInSeconds) {
  auto g = RelationGeneratorOptions::Schema().Read(nlohmann::json::parse(
      R"({"min_separation_s": 2.5, "max_relations_per_pose": 4})"));
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_EQ(g->min_separation.ns(), 2'500'000'000);
  EXPECT_EQ(g->max_relations_per_pose, 4);
  EXPECT_EQ(g->max_distance_m, RelationGeneratorOptions().max_distance_m);
  const nlohmann::json table = RelationErrorOptions::Schema().Describe();
  ASSERT_EQ(table.size(), 2u);
  EXPECT_EQ(table[0]["name"], "max_time_difference_s");
  EXPECT_EQ(table[0]["default"], 0.02);
  RelationErrorOptions e;
  e.max_time_difference = Duration::FromSeconds(-0.5);
  const Status s = e.Validate();
  EXPECT_EQ(s.context(), "RelationErrorOptions.max_time_difference_s");
  EXPECT_NE(s.message().find("-0.5"), std::string::npos) << s;
  EXPECT_TRUE(RelationGeneratorOptions().Validate().ok());
}

}  // namespace
}  // namespace rfs::slam
