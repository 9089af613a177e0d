#ifndef RFS_SLAM_POSE_GRAPH_INTERNAL_TREE_SGD_H_
#define RFS_SLAM_POSE_GRAPH_INTERNAL_TREE_SGD_H_

#include <functional>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "slam/pose_graph/internal/graph_index.h"
#include "slam/pose_graph/pose_graph.h"

namespace rfs::slam::internal {

// Stochastic gradient descent on a tree parameterisation: Olson, Leonard and
// Teller (ICRA 2006) with the tree of Grisetti, Stachniss, Grzonka and
// Burgard (RSS 2007), as TORO's treeoptimizer2.cpp implements it in 2D:
//  - a breadth-first spanning tree from the root (TORO's buildMST); each
//    node's parameter is its pose minus its parent's, component-wise in the
//    world frame, so a node's pose is the sum of the parameters up to the
//    root;
//  - constraints in order of the tree level of their top node (the lowest
//    common ancestor of their two nodes); per constraint the residual
//    r = (X_1 Z) - X_2 (component-wise, angle wrapped) with W = R_1 S R_1^T,
//    the step beta = l lambda 2 W r (l the tree path length, lambda =
//    1 / (gamma k) per component at sweep k, gamma the smallest diagonal of
//    any W), capped at r, and spread over the path's nodes in proportion to
//    1 / M_i (M the diagonal preconditioner: the summed diagonals of the W of
//    the constraints through each node), up from node 1 and down to node 2.
// Departures: the pose of a constraint's top node is recomputed from the
// root (TORO reuses a cached pose that goes stale when an ancestor moved
// earlier in the sweep); the preconditioner's W is rotated by node 1's
// current heading, as in propagateErrors (computePreconditioner uses the
// measurement's). Priors are constraints from a fixed world root (through
// the node nearer in time); held nodes other than the root are tied to it by
// stiff constraints.
struct TreeSgdResult {
  std::vector<Rigid2d> poses;  // Per node of the graph.
  int sweeps = 0;
  double total_path_length = 0;  // TORO's "complexity of an iteration".
};
StatusOr<TreeSgdResult> RunTreeSgd(
    const PoseGraph2d& graph,
    const GraphIndex& index,
    int sweeps,
    const std::function<void(double fraction)>& progress);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_POSE_GRAPH_INTERNAL_TREE_SGD_H_
