#ifndef RFS_SLAM_POSE_GRAPH_INTERNAL_GRAPH_INDEX_H_
#define RFS_SLAM_POSE_GRAPH_INTERNAL_GRAPH_INDEX_H_

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "core/rigid.h"
#include "slam/pose_graph/pose_graph.h"

namespace rfs::slam::internal {

// What the optimisers share about a validated graph: node indices for the
// edges and priors, and which nodes hold the gauge.
struct GraphIndex {
  std::unordered_map<int64_t, size_t> index;  // Node id -> position.
  std::vector<size_t> edge_from, edge_to;     // Per edge, node positions.
  std::vector<size_t> prior_a, prior_b;       // Per prior.
  // Per node: held constant (FIX, or the first node of a connected component
  // with no fixed node and no prior).
  std::vector<bool> held;

  // The node a prior is carried to when a method needs it on one node (the
  // nearer in time), and the pose of that node the prior then measures:
  // world_T_observation * node_T_observation^-1.
  size_t PriorNode(const PoseGraph2d& graph, size_t k) const;
  Rigid2d PriorNodeMeasurement(const PoseGraph2d& graph, size_t k) const;
};

// Builds the index of a graph that ValidatePoseGraph accepted.
GraphIndex BuildGraphIndex(const PoseGraph2d& graph);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_POSE_GRAPH_INTERNAL_GRAPH_INDEX_H_
