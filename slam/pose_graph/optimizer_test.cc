#include "slam/pose_graph/optimizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "slam/internal/gaussian.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/testing/files.h"

namespace rfs::slam {
namespace {

PoseGraph2d LoadGraph(const std::filesystem::path& path) {
  auto text = testing::ReadFileMaybeGz(path);
  EXPECT_TRUE(text.ok()) << text.status();
  if (!text.ok()) return {};
  auto graph = ParsePoseGraph(*text, path.filename().string());
  EXPECT_TRUE(graph.ok()) << graph.status();
  return graph.ok() ? *graph : PoseGraph2d{};
}

Eigen::Matrix3d Information(double sigma_xy, double sigma_theta) {
  return Eigen::Vector3d(1 / (sigma_xy * sigma_xy),
                         1 / (sigma_xy * sigma_xy),
                         1 / (sigma_theta * sigma_theta))
      .asDiagonal();
}

// A square loop driven `laps` times, 1 m steps with noisy odometry and a loop
// closure to the same place one lap earlier; uniform information.
PoseGraph2d SyntheticLoop(int laps, int per_side, double sigma, uint64_t seed) {
  internal::Gaussian noise(seed);
  std::vector<Rigid2d> truth;
  Rigid2d p;
  for (int lap = 0; lap < laps; ++lap) {
    for (int side = 0; side < 4; ++side) {
      for (int k = 0; k < per_side; ++k) {
        truth.push_back(p);
        p = p *
            Rigid2d(1.0, 0, k == per_side - 1 ? 0.5 * std::numbers::pi : 0.0);
      }
    }
  }
  auto noisy = [&](const Rigid2d& z) {
    return z * Rigid2d(sigma * noise.Next(),
                       sigma * noise.Next(),
                       0.2 * sigma * noise.Next());
  };
  const Eigen::Matrix3d info = Information(sigma, 0.2 * sigma);
  PoseGraph2d g;
  Rigid2d odometry;
  const int count = static_cast<int>(truth.size());
  for (int i = 0; i < count; ++i) {
    g.nodes.push_back({i, odometry, false, true});
    if (i + 1 < count) {
      const Rigid2d z = noisy(truth[i].inverse() * truth[i + 1]);
      g.edges.push_back({i, i + 1, z, info});
      odometry = odometry * z;
    }
  }
  for (int i = 4 * per_side; i < count; ++i) {
    const int j = i - 4 * per_side;
    g.edges.push_back({j, i, noisy(truth[j].inverse() * truth[i]), info});
  }
  return g;
}

struct Case {
  const char* file;
  PoseGraphObjective objective;
  double optimum;
};

// From the files' own initial guesses (intel: its VERTEX lines; manhattan:
// chained odometry) and from the chordal start, the solve reaches the
// global optimum within 0.1 %: the chi2 figures (22.209, 1766.73),
// g2o's own EdgeSE2 chi2 at its optimum (22.5023, 1774.52, measured here from
// both starts), and SE-Sync's published f* (Rosen et al., IJRR 2019, Table 1:
// 52.35, 6432).
class PoseGraphOptimumTest : public ::testing::TestWithParam<Case> {};

TEST_P(PoseGraphOptimumTest, ReachesTheGlobalOptimumFromChordalAndGiven) {
  RFS_REQUIRE_DATASET(dir, "posegraph-2d");
  const Case c = GetParam();
  const PoseGraph2d graph = LoadGraph(dir / c.file);
  ASSERT_FALSE(graph.nodes.empty());
  for (const auto init :
       {PoseGraphInitialization::kChordal, PoseGraphInitialization::kGiven}) {
    PoseGraphOptions options;
    options.objective = c.objective;
    options.initialization = init;
    auto result = OptimizePoseGraph(graph, options);
    ASSERT_TRUE(result.ok()) << result.status();
    const PoseGraphSummary& s = result->summary;
    std::printf("%s: %s\n", c.file, s.Summary().c_str());
    EXPECT_TRUE(s.usable);
    EXPECT_EQ(s.termination, "CONVERGENCE") << s.Summary();
    EXPECT_NEAR(s.final_cost, c.optimum, 1e-3 * c.optimum) << s.Summary();
    // Without a robust loss the solver's cost is the objective itself.
    EXPECT_NEAR(s.final_cost_unrobust, s.final_cost, 1e-9 * s.final_cost);
    auto again = EvaluatePoseGraphCost(result->graph, c.objective);
    ASSERT_TRUE(again.ok());
    EXPECT_NEAR(*again, s.final_cost, 1e-6 * s.final_cost);
  }
}

INSTANTIATE_TEST_SUITE_P(
    RealGraphs,
    PoseGraphOptimumTest,
    ::testing::Values(
        Case{"intel.g2o", PoseGraphObjective::kChi2, 22.209},
        Case{"manhattan.g2o", PoseGraphObjective::kChi2, 1766.73},
        Case{"intel.g2o", PoseGraphObjective::kG2oEdgeSe2, 22.5023},
        Case{"manhattan.g2o", PoseGraphObjective::kG2oEdgeSe2, 1774.52},
        Case{"intel.g2o", PoseGraphObjective::kSeSync, 52.35},
        Case{"manhattan.g2o", PoseGraphObjective::kSeSync, 6432}));

// The chordal start does not depend on the odometry: on manhattan it starts
// within 1 % of the optimum and reaches it within 0.1 % in 10 iterations,
// where the chained odometry (a cost of 1.2e10) is still 2.8 times above it
// after 10 and 47 % above after 20 (docs/algorithms.md has the table).
TEST(PoseGraphOptimizerTest, ChordalStartConvergesWhereOdometryStartsFar) {
  RFS_REQUIRE_DATASET(dir, "posegraph-2d");
  const PoseGraph2d graph = LoadGraph(dir / "manhattan.g2o");
  const double optimum = 1766.73;
  PoseGraphOptions options;
  options.max_iterations = 10;
  auto chordal = OptimizePoseGraph(graph, options);
  ASSERT_TRUE(chordal.ok()) << chordal.status();
  EXPECT_LT(chordal->summary.initialized_cost, 1.01 * optimum);
  EXPECT_GT(chordal->summary.given_cost, 1e9);
  EXPECT_NEAR(chordal->summary.final_cost, optimum, 1e-3 * optimum);
  options.initialization = PoseGraphInitialization::kGiven;
  auto given = OptimizePoseGraph(graph, options);
  ASSERT_TRUE(given.ok()) << given.status();
  EXPECT_EQ(given->summary.termination, "NO_CONVERGENCE");
  EXPECT_TRUE(given->summary.usable);  // Capped is usable, not converged.
  EXPECT_GT(given->summary.final_cost, 2 * optimum);
}

// w10000 through the TORO reader (its information entries in TORO's order):
// 10,000 poses, 64,311 constraints; optimised from the chordal start to the
// chi2 85772.7 that Ceres reached from both the file's guess and the chordal
// start (no optimum is published for this file).
TEST(PoseGraphOptimizerTest, OptimisesW10000FromTheToroReader) {
  RFS_REQUIRE_DATASET(dir, "posegraph-2d-toro");
  const PoseGraph2d graph = LoadGraph(dir / "w10000.graph.gz");
  ASSERT_EQ(graph.nodes.size(), 10000u);
  ASSERT_EQ(graph.edges.size(), 64311u);
  // "EDGE2 0 1 0.999 -0.0631 0.0205 100 0 100 400 0 0".
  EXPECT_EQ(graph.edges[0].information(0, 0), 100);
  EXPECT_EQ(graph.edges[0].information(1, 1), 100);
  EXPECT_EQ(graph.edges[0].information(2, 2), 400);
  PoseGraphOptions options;
  options.function_tolerance = 1e-6;
  auto result = OptimizePoseGraph(graph, options);
  ASSERT_TRUE(result.ok()) << result.status();
  std::printf("w10000: %s\n", result->summary.Summary().c_str());
  EXPECT_GT(result->summary.given_cost, 3e6);
  EXPECT_NEAR(result->summary.final_cost, 85772.7, 1e-3 * 85772.7);
}

// SGD on the tree parameterisation: on a loop with uniform information it
// gets within 5 % of the optimum from dead reckoning; on intel within 35 %
// (29.5 against 22.2; TORO is a fast approximate method).
TEST(PoseGraphOptimizerTest, TreeSgdApproachesTheOptimum) {
  const PoseGraph2d loop = SyntheticLoop(3, 10, 0.05, 1);
  auto optimum = OptimizePoseGraph(loop);
  ASSERT_TRUE(optimum.ok()) << optimum.status();
  PoseGraphOptions sgd;
  sgd.optimizer = PoseGraphOptimizer::kSgd;
  sgd.initialization = PoseGraphInitialization::kGiven;
  auto result = OptimizePoseGraph(loop, sgd);
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(result->summary.termination, "SWEEPS");
  EXPECT_GT(result->summary.given_cost, 20 * optimum->summary.final_cost);
  EXPECT_LT(result->summary.final_cost, 1.05 * optimum->summary.final_cost)
      << result->summary.Summary();
  // The node held for the gauge stays where it is.
  EXPECT_EQ(result->graph.nodes[0].world_T_node.x(), 0);

  RFS_REQUIRE_DATASET(dir, "posegraph-2d");
  auto intel = OptimizePoseGraph(LoadGraph(dir / "intel.g2o"), sgd);
  ASSERT_TRUE(intel.ok()) << intel.status();
  std::printf("intel: %s\n", intel->summary.Summary().c_str());
  EXPECT_LT(intel->summary.final_cost, 1.35 * 22.209);
  EXPECT_LT(intel->summary.final_cost, 0.15 * intel->summary.given_cost);
}

// A prior between two nodes: the body's pose at a quarter of the way from a
// to b, through each node's own motion to that time. With an exact edge and
// nothing else, the solution satisfies both exactly.
TEST(PoseGraphOptimizerTest, InterpolatedPriorPlacesTheChain) {
  PoseGraph2d g;
  g.nodes = {{0, Rigid2d(), false, true}, {1, Rigid2d(1, 0, 0), false, true}};
  g.edges = {{0, 1, Rigid2d(1, 0, 0.2), Information(0.01, 0.01)}};
  PoseGraphPrior prior;
  prior.node_a = 0;
  prior.node_b = 1;
  prior.fraction = 0.25;
  // The trajectory between the nodes: a straight arc; the observation at a
  // quarter of it.
  const Rigid2d a_T_obs(0.25, 0, 0.05);
  prior.a_T_observation = a_T_obs;
  prior.b_T_observation = Rigid2d(1, 0, 0.2).inverse() * a_T_obs;
  prior.world_T_observation = Rigid2d(10, 5, 1.0);
  prior.information = Information(0.05, 0.02);
  g.priors = {prior};
  for (const auto objective : {PoseGraphObjective::kChi2,
                               PoseGraphObjective::kG2oEdgeSe2,
                               PoseGraphObjective::kSeSync}) {
    PoseGraphOptions options;
    options.objective = objective;
    auto r = OptimizePoseGraph(g, options);
    ASSERT_TRUE(r.ok()) << r.status();
    const Rigid2d expected_a = prior.world_T_observation * a_T_obs.inverse();
    const Rigid2d& a = r->graph.nodes[0].world_T_node;
    EXPECT_NEAR(a.x(), expected_a.x(), 1e-6);
    EXPECT_NEAR(a.y(), expected_a.y(), 1e-6);
    EXPECT_NEAR(a.theta(), expected_a.theta(), 1e-6);
    EXPECT_LT(r->summary.final_cost, 1e-10);
    EXPECT_NEAR(r->prior_weight[0], 1.0, 1e-6);
  }
}

// A robust loss on priors: three consistent priors and one 5 m off on a
// stiff chain; Cauchy gives the outlier a weight near 0, and the chain ends
// nearer the consensus than without it.
TEST(PoseGraphOptimizerTest, RobustLossDownWeightsAnOutlierPrior) {
  PoseGraph2d g;
  for (int i = 0; i < 10; ++i) {
    g.nodes.push_back({i, Rigid2d(i, 0, 0), false, true});
    if (i > 0)
      g.edges.push_back({i - 1, i, Rigid2d(1, 0, 0), Information(0.01, 0.005)});
  }
  auto prior_at = [](int node, const Rigid2d& z) {
    PoseGraphPrior p;
    p.node_a = p.node_b = node;
    p.world_T_observation = z;
    p.information = Information(0.05, 0.02);
    return p;
  };
  g.priors = {prior_at(0, Rigid2d(0, 0, 0)),
              prior_at(3, Rigid2d(3, 0, 0)),
              prior_at(9, Rigid2d(9, 0, 0)),
              prior_at(6, Rigid2d(6, 5, 0))};
  PoseGraphOptions robust;
  auto r = OptimizePoseGraph(g, robust);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_LT(r->prior_weight[3], 0.01);
  EXPECT_GT(r->prior_weight[0], 0.9);
  EXPECT_GT(r->prior_whitened_error[3], 50);
  EXPECT_LT(std::abs(r->graph.nodes[6].world_T_node.y()), 0.05);
  PoseGraphOptions plain;
  plain.robust_loss = RobustLoss::kNone;
  auto p = OptimizePoseGraph(g, plain);
  ASSERT_TRUE(p.ok());
  EXPECT_GT(std::abs(p->graph.nodes[6].world_T_node.y()), 0.5);
  EXPECT_EQ(p->prior_weight[3], 1.0);
}

TEST(PoseGraphOptimizerTest, GaugeFixesHeldAndFirstNodes) {
  PoseGraph2d g = SyntheticLoop(2, 5, 0.02, 3);
  // Move the whole guess: without an anchor the first node stays where the
  // guess puts it, and so does every node relative to it.
  for (PoseGraphNode& n : g.nodes) {
    n.world_T_node = Rigid2d(5, -2, 0.5) * n.world_T_node;
  }
  for (const auto init :
       {PoseGraphInitialization::kChordal, PoseGraphInitialization::kGiven}) {
    PoseGraphOptions options;
    options.initialization = init;
    auto r = OptimizePoseGraph(g, options);
    ASSERT_TRUE(r.ok()) << r.status();
    EXPECT_NEAR(r->graph.nodes[0].world_T_node.x(), 5, 1e-12);
    EXPECT_NEAR(r->graph.nodes[0].world_T_node.theta(), 0.5, 1e-12);
  }
  // FIX on another node holds that one instead.
  g.nodes[7].fixed = true;
  const Rigid2d held = g.nodes[7].world_T_node;
  auto r = OptimizePoseGraph(g);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->graph.nodes[7].world_T_node.x(), held.x());
  EXPECT_NE(r->graph.nodes[0].world_T_node.x(), 5);
}

TEST(PoseGraphOptimizerTest, SameInputSameResultAndProgress) {
  const PoseGraph2d g = SyntheticLoop(2, 8, 0.05, 5);
  std::vector<std::string> stages;
  PoseGraphOptions options;
  options.progress = [&](double fraction, std::string_view stage) {
    EXPECT_GE(fraction, 0);
    EXPECT_LE(fraction, 1);
    if (stages.empty() || stages.back() != stage) stages.emplace_back(stage);
  };
  auto a = OptimizePoseGraph(g, options);
  auto b = OptimizePoseGraph(g, options);
  ASSERT_TRUE(a.ok() && b.ok());
  for (size_t i = 0; i < g.nodes.size(); ++i) {
    EXPECT_EQ(a->graph.nodes[i].world_T_node.x(),
              b->graph.nodes[i].world_T_node.x());
    EXPECT_EQ(a->graph.nodes[i].world_T_node.theta(),
              b->graph.nodes[i].world_T_node.theta());
  }
  ASSERT_GE(stages.size(), 3u);
  EXPECT_EQ(stages.front(), "chordal");
  EXPECT_EQ(stages.back(), "done");
}

TEST(PoseGraphOptimizerTest, BadInputIsAStatus) {
  PoseGraph2d g = SyntheticLoop(1, 3, 0.05, 1);
  PoseGraphOptions options;
  options.max_iterations = 0;
  EXPECT_EQ(OptimizePoseGraph(g, options).status().context(),
            "PoseGraphOptions.max_iterations");
  options = {};
  options.robust_loss_scale = -1;
  EXPECT_EQ(OptimizePoseGraph(g, options).status().context(),
            "PoseGraphOptions.robust_loss_scale");
  g.edges[2].to = 99;
  const Status missing = OptimizePoseGraph(g).status();
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(missing.context(), "edges[2] (2 -> 99)");
  g.edges[2].to = 3;
  g.edges[1].information(2, 2) = -1;
  EXPECT_EQ(OptimizePoseGraph(g).status().context(), "edges[1] (1 -> 2)");
  g.edges[1].information(2, 2) = 1;
  g.edges[1].information(0, 1) = 5;  // Not symmetric.
  EXPECT_NE(OptimizePoseGraph(g).status().message().find("symmetric"),
            std::string::npos);
}

}  // namespace
}  // namespace rfs::slam
