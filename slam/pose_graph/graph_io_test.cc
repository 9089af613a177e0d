#include "slam/pose_graph/graph_io.h"

#include <gtest/gtest.h>

#include <string>

#include "core/testing/test_env.h"
#include "slam/testing/files.h"

namespace rfs::slam {
namespace {

void ExpectSameGraph(const PoseGraph2d& a, const PoseGraph2d& b) {
  ASSERT_EQ(a.nodes.size(), b.nodes.size());
  ASSERT_EQ(a.edges.size(), b.edges.size());
  ASSERT_EQ(a.priors.size(), b.priors.size());
  for (size_t i = 0; i < a.nodes.size(); ++i) {
    EXPECT_EQ(a.nodes[i].id, b.nodes[i].id);
    EXPECT_EQ(a.nodes[i].fixed, b.nodes[i].fixed);
    EXPECT_EQ(a.nodes[i].world_T_node.x(), b.nodes[i].world_T_node.x());
    EXPECT_EQ(a.nodes[i].world_T_node.y(), b.nodes[i].world_T_node.y());
    EXPECT_EQ(a.nodes[i].world_T_node.theta(), b.nodes[i].world_T_node.theta());
  }
  for (size_t i = 0; i < a.edges.size(); ++i) {
    EXPECT_EQ(a.edges[i].from, b.edges[i].from);
    EXPECT_EQ(a.edges[i].to, b.edges[i].to);
    EXPECT_EQ(a.edges[i].from_T_to.x(), b.edges[i].from_T_to.x());
    EXPECT_EQ(a.edges[i].from_T_to.theta(), b.edges[i].from_T_to.theta());
    EXPECT_EQ(a.edges[i].information, b.edges[i].information) << i;
  }
}

TEST(GraphIoTest, ParsesG2oRecords) {
  const std::string text =
      "# a comment\r\n"
      "VERTEX_SE2 0 0 0 0\r\n"
      "VERTEX_SE2 1 1.5 -0.25 0.1\n"
      "\n"
      "EDGE_SE2 0 1 1.5 -0.25 0.1 10 1 2 20 3 30\n"
      "EDGE_SE2 1 2 1 0 0 1 0 0 1 0 1\n"
      "FIX 0\n"
      "EDGE_PRIOR_SE2 2 3 4 0.5 4 0 0 4 0 9\n";
  auto g = ParseG2o(text, "t.g2o");
  ASSERT_TRUE(g.ok()) << g.status();
  ASSERT_EQ(g->nodes.size(), 3u);
  EXPECT_TRUE(g->nodes[0].fixed);
  EXPECT_EQ(g->nodes[1].world_T_node.y(), -0.25);
  EXPECT_TRUE(g->nodes[1].has_guess);
  EXPECT_FALSE(g->nodes[2].has_guess);  // Only named by an edge.
  ASSERT_EQ(g->edges.size(), 2u);
  const Eigen::Matrix3d& info = g->edges[0].information;
  EXPECT_EQ(info(0, 0), 10);
  EXPECT_EQ(info(0, 1), 1);
  EXPECT_EQ(info(1, 0), 1);
  EXPECT_EQ(info(0, 2), 2);
  EXPECT_EQ(info(1, 1), 20);
  EXPECT_EQ(info(1, 2), 3);
  EXPECT_EQ(info(2, 2), 30);
  ASSERT_EQ(g->priors.size(), 1u);
  EXPECT_EQ(g->priors[0].node_a, 2);
  EXPECT_EQ(g->priors[0].world_T_observation.x(), 3);
  EXPECT_EQ(g->priors[0].information(2, 2), 9);
  EXPECT_EQ(DetectPoseGraphFormat(text), PoseGraphFormat::kG2o);
}

TEST(GraphIoTest, ToroInformationIsInItsOwnOrder) {
  // inf_ff inf_fs inf_ss inf_rr inf_fr inf_sr.
  const std::string text =
      "VERTEX2 0 0 0 0\n#SEQUENTIAL EDGES\nEDGE2 0 1 1 0 0 100 1 200 400 2 3\n";
  EXPECT_EQ(DetectPoseGraphFormat(text), PoseGraphFormat::kToro);
  auto g = ParsePoseGraph(text, "t.graph");
  ASSERT_TRUE(g.ok()) << g.status();
  const Eigen::Matrix3d& info = g->edges[0].information;
  EXPECT_EQ(info(0, 0), 100);
  EXPECT_EQ(info(0, 1), 1);
  EXPECT_EQ(info(1, 1), 200);
  EXPECT_EQ(info(2, 2), 400);
  EXPECT_EQ(info(0, 2), 2);
  EXPECT_EQ(info(1, 2), 3);
  // The same edge in g2o's order.
  auto as_g2o = FormatPoseGraph(*g, PoseGraphFormat::kG2o);
  ASSERT_TRUE(as_g2o.ok());
  EXPECT_NE(as_g2o->find("EDGE_SE2 0 1 1 0 0 100 1 2 200 3 400\n"),
            std::string::npos)
      << *as_g2o;
}

TEST(GraphIoTest, FormatsRoundTripExactly) {
  PoseGraph2d g;
  g.nodes = {{3, Rigid2d(0.1, 1.0 / 3, -2.9), true, true},
             {7, Rigid2d(-1e-7, 12345.678901234, 3.1), false, true}};
  Eigen::Matrix3d info;
  info << 44.635358, -7.96222, 0.1, -7.96222, 376.51638, 0.2, 0.1, 0.2,
      9745.79165;
  g.edges = {{3, 7, Rigid2d(1.0 / 7, -2.0 / 3, 0.01), info}};
  for (const auto format : {PoseGraphFormat::kG2o, PoseGraphFormat::kToro}) {
    auto text = FormatPoseGraph(g, format);
    ASSERT_TRUE(text.ok()) << text.status();
    auto back = ParsePoseGraph(*text, "round trip");
    ASSERT_TRUE(back.ok()) << back.status() << "\n" << *text;
    if (format == PoseGraphFormat::kToro) {
      back->nodes[0].fixed = true;  // TORO has no FIX record.
    }
    ExpectSameGraph(g, *back);
  }
  PoseGraphPrior prior;
  prior.node_a = prior.node_b = 7;
  prior.world_T_observation = Rigid2d(1, 2, 3);
  g.priors = {prior};
  EXPECT_EQ(FormatPoseGraph(g, PoseGraphFormat::kToro).status().code(),
            StatusCode::kInvalidArgument);
  auto with_prior = FormatPoseGraph(g, PoseGraphFormat::kG2o);
  ASSERT_TRUE(with_prior.ok());
  auto back = ParseG2o(*with_prior);
  ASSERT_TRUE(back.ok()) << back.status();
  ASSERT_EQ(back->priors.size(), 1u);
  EXPECT_EQ(back->priors[0].world_T_observation.y(), 2);
}

TEST(GraphIoTest, RealFilesRoundTrip) {
  RFS_REQUIRE_DATASET(dir, "posegraph-2d");
  for (const char* name : {"intel.g2o", "manhattan.g2o"}) {
    auto text = testing::ReadFileMaybeGz(dir / name);
    ASSERT_TRUE(text.ok()) << text.status();
    auto g = ParseG2o(*text, name);
    ASSERT_TRUE(g.ok()) << g.status();
    auto again = ParseG2o(*FormatPoseGraph(*g, PoseGraphFormat::kG2o), name);
    ASSERT_TRUE(again.ok()) << again.status();
    ExpectSameGraph(*g, *again);
  }
  auto manhattan = ParseG2o(*testing::ReadFileMaybeGz(dir / "manhattan.g2o"));
  ASSERT_TRUE(manhattan.ok());
  EXPECT_EQ(manhattan->nodes.size(), 3500u);
  EXPECT_EQ(manhattan->edges.size(), 5453u);
  int guessed = 0;
  for (const PoseGraphNode& n : manhattan->nodes) guessed += n.has_guess;
  EXPECT_EQ(guessed, 0);  // No VERTEX lines.
  auto chained = InitialGuessFromOdometry(*manhattan);
  ASSERT_TRUE(chained.ok());
  // Node 2 is the composition of the odometry edges 0 -> 1 -> 2.
  const Rigid2d expected =
      manhattan->edges[0].from_T_to * manhattan->edges[1].from_T_to;
  ASSERT_EQ(manhattan->edges[1].from, 1);
  const PoseGraphNode& n2 =
      chained->nodes[static_cast<size_t>(chained->IndexOf(2))];
  EXPECT_NEAR(n2.world_T_node.x(), expected.x(), 1e-12);
  EXPECT_NEAR(n2.world_T_node.theta(), expected.theta(), 1e-12);
  EXPECT_TRUE(n2.has_guess);
}

TEST(GraphIoTest, RefusesBadRecordsWithTheirLine) {
  struct Bad {
    const char* text;
    const char* where;
    const char* what;
  };
  const Bad cases[] = {
      {"VERTEX_SE2 0 0 0 0\nVERTEX_XY 1 2 3\n",
       "g:2",
       "unsupported record 'VERTEX_XY'"},
      {"VERTEX_SE2 0 0 0\n", "g:1", "VERTEX_SE2 needs 4 fields, found 3"},
      {"VERTEX_SE2 0 0 0 nan\n", "g:1", "theta 'nan' is not a finite number"},
      {"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 0 1 0 0\n",
       "g:2",
       "vertex 0 given twice"},
      {"EDGE_SE2 0 0 1 0 0 1 0 0 1 0 1\n", "g:1", "edge from 0 to itself"},
      {"EDGE_SE2 0 1 1 0 0 1 0 0 1 0 -1\n",
       "g:1",
       "diagonal entry 2 is not positive"},
      {"EDGE_SE2 0 1 1 0 0 1 5 0 1 0 1\n", "g:1", "not positive semi-definite"},
      {"EDGE_SE2 0 x 1 0 0 1 0 0 1 0 1\n",
       "g:1",
       "edge to-id 'x' is not an integer id"},
      {"FIX 4\nVERTEX_SE2 0 0 0 0\n", "g", "FIX names vertex 4"},
  };
  for (const Bad& b : cases) {
    auto g = ParseG2o(b.text, "g");
    ASSERT_FALSE(g.ok()) << b.text;
    EXPECT_EQ(g.status().code(), StatusCode::kInvalidArgument) << b.text;
    EXPECT_EQ(g.status().context(), b.where) << b.text;
    EXPECT_NE(g.status().message().find(b.what), std::string::npos)
        << g.status() << " for " << b.text;
  }
  EXPECT_EQ(ParseToro("EDGE2 0 1 1 0 0 1 0 1 1\n", "w").status().context(),
            "w:1");
  EXPECT_EQ(ParseToro("VERTEX_SE2 0 0 0 0\n", "w").status().context(), "w:1");
}

}  // namespace
}  // namespace rfs::slam
