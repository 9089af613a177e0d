#include "slam/pose_graph/internal/tree_sgd.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>
#include <utility>

#include "core/angle.h"

namespace rfs::slam::internal {
namespace {

constexpr size_t kNone = std::numeric_limits<size_t>::max();

struct Constraint {
  size_t v1 = 0;
  size_t v2 = 0;
  Rigid2d z;  // Pose of v2 in the frame of v1.
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  size_t top = 0;
  int length = 0;
};

// The constraints over the graph's nodes and, when `world`, a fixed world
// root at index n.
struct ConstraintSet {
  std::vector<Constraint> constraints;
  size_t root = 0;
};

// The spanning tree and its parameters: a vertex's pose is the sum of the
// parameters up to the root, plus the root's pose.
struct Tree {
  std::vector<size_t> parent;
  std::vector<int> level;
  std::vector<Eigen::Vector3d> pose;   // Initial poses; the root's is used.
  std::vector<Eigen::Vector3d> param;  // Pose minus parent pose, world frame.

  Eigen::Vector3d PoseOf(size_t v) const {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    while (parent[v] != kNone) {
      p += param[v];
      v = parent[v];
    }
    return Eigen::Vector3d(p + pose[v]);  // pose[root] never changes.
  }
};

// The diagonal preconditioner M per vertex and gamma, the smallest diagonal
// of any constraint's rotated information.
struct Preconditioner {
  std::vector<Eigen::Vector3d> m;
  Eigen::Vector3d gamma;
};

Eigen::Matrix3d RotateInformation(const Eigen::Matrix3d& s, double theta) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  r(0, 0) = std::cos(theta);
  r(0, 1) = -std::sin(theta);
  r(1, 0) = std::sin(theta);
  r(1, 1) = std::cos(theta);
  return r * s * r.transpose();
}

ConstraintSet BuildConstraints(const PoseGraph2d& graph,
                               const GraphIndex& index,
                               bool world,
                               size_t held_count) {
  const size_t n = graph.nodes.size();
  const size_t kWorld = n;
  ConstraintSet set;
  std::vector<Constraint>& constraints = set.constraints;
  constraints.reserve(graph.edges.size() + graph.priors.size() + held_count);
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    constraints.push_back({index.edge_from[k],
                           index.edge_to[k],
                           graph.edges[k].from_T_to,
                           graph.edges[k].information});
  }
  double stiff = 1.0;
  for (const Constraint& c : constraints) {
    stiff = std::max(stiff, c.s.diagonal().maxCoeff());
  }
  for (size_t k = 0; k < graph.priors.size(); ++k) {
    constraints.push_back({kWorld,
                           index.PriorNode(graph, k),
                           index.PriorNodeMeasurement(graph, k),
                           graph.priors[k].information});
    stiff = std::max(stiff, graph.priors[k].information.diagonal().maxCoeff());
  }
  set.root = kWorld;
  for (size_t i = 0; i < n; ++i) {
    if (!index.held[i]) continue;
    if (!world) {
      set.root = i;
    } else {
      constraints.push_back({kWorld,
                             i,
                             graph.nodes[i].world_T_node,
                             1e3 * stiff * Eigen::Matrix3d::Identity()});
    }
  }
  return set;
}

// Breadth-first spanning tree from the root (TORO's buildMST), with each
// vertex's parameter initialised from the poses.
StatusOr<Tree> BuildSpanningTree(const PoseGraph2d& graph,
                                 const ConstraintSet& set,
                                 std::vector<Eigen::Vector3d> pose) {
  const size_t vertices = pose.size();
  std::vector<std::vector<size_t>> adjacent(vertices);
  for (const Constraint& c : set.constraints) {
    adjacent[c.v1].push_back(c.v2);
    adjacent[c.v2].push_back(c.v1);
  }
  Tree tree;
  tree.parent.assign(vertices, kNone);
  tree.level.assign(vertices, -1);
  tree.level[set.root] = 0;
  std::deque<size_t> queue{set.root};
  while (!queue.empty()) {
    const size_t v = queue.front();
    queue.pop_front();
    for (const size_t w : adjacent[v]) {
      if (tree.level[w] >= 0) continue;
      tree.level[w] = tree.level[v] + 1;
      tree.parent[w] = v;
      queue.push_back(w);
    }
  }
  for (size_t v = 0; v < vertices; ++v) {
    if (tree.level[v] < 0) {
      return InternalError("SGD: node " + std::to_string(graph.nodes[v].id) +
                           " is not connected to the tree's root");
    }
  }
  tree.param.assign(vertices, Eigen::Vector3d::Zero());
  for (size_t v = 0; v < vertices; ++v) {
    if (tree.parent[v] == kNone) continue;
    tree.param[v] = pose[v] - pose[tree.parent[v]];
    tree.param[v].z() = NormalizeAngle(tree.param[v].z());
  }
  tree.pose = std::move(pose);
  return tree;
}

// Sets every constraint's top node and path length and orders them by the
// top's level; returns the summed path length.
double OrderByTopNode(const Tree& tree, std::vector<Constraint>& constraints) {
  double total_length = 0;
  for (Constraint& c : constraints) {
    size_t a = c.v1, b = c.v2;
    int length = 0;
    while (a != b) {
      if (tree.level[a] > tree.level[b]) {
        a = tree.parent[a];
        ++length;
      } else if (tree.level[b] > tree.level[a]) {
        b = tree.parent[b];
        ++length;
      } else {
        a = tree.parent[a];
        b = tree.parent[b];
        length += 2;
      }
    }
    c.top = a;
    c.length = length;
    total_length += length;
  }
  std::stable_sort(constraints.begin(),
                   constraints.end(),
                   [&](const Constraint& x, const Constraint& y) {
                     return tree.level[x.top] < tree.level[y.top];
                   });
  return total_length;
}

Preconditioner ComputePreconditioner(
    const Tree& tree, const std::vector<Constraint>& constraints) {
  Preconditioner pre;
  pre.m.assign(tree.parent.size(), Eigen::Vector3d::Zero());
  pre.gamma = Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
  for (const Constraint& c : constraints) {
    const Eigen::Vector3d w =
        RotateInformation(c.s, tree.PoseOf(c.v1).z()).diagonal();
    for (const size_t start : {c.v1, c.v2}) {
      for (size_t v = start; v != c.top; v = tree.parent[v]) {
        pre.m[v] += w;
        pre.gamma = pre.gamma.cwiseMin(w);
      }
    }
  }
  return pre;
}

// One constraint's step at `iteration`, spread over its path's parameters.
void ApplyConstraint(const Constraint& c,
                     const Preconditioner& pre,
                     int iteration,
                     Tree& tree) {
  const Eigen::Vector3d p1 = tree.PoseOf(c.v1);
  const Eigen::Vector3d p2 = tree.PoseOf(c.v2);
  const Rigid2d t12 = Rigid2d(p1.x(), p1.y(), p1.z()) * c.z;
  Eigen::Vector3d r(
      t12.x() - p2.x(), t12.y() - p2.y(), NormalizeAngle(t12.theta() - p2.z()));
  const Eigen::Vector3d d = 2.0 * RotateInformation(c.s, p1.z()) * r;
  Eigen::Vector3d tw = Eigen::Vector3d::Zero();
  for (const size_t start : {c.v1, c.v2}) {
    for (size_t v = start; v != c.top; v = tree.parent[v]) {
      tw += pre.m[v].cwiseInverse();
    }
  }
  Eigen::Vector3d beta;
  for (int k = 0; k < 3; ++k) {
    const double alpha = 1.0 / (pre.gamma[k] * iteration);
    beta[k] = c.length * alpha * d[k];
    if (std::abs(beta[k]) > std::abs(r[k])) beta[k] = r[k];
  }
  for (const size_t start : {c.v1, c.v2}) {
    const double sign = start == c.v1 ? -1.0 : 1.0;
    for (size_t v = start; v != c.top; v = tree.parent[v]) {
      tree.param[v] += sign * beta.cwiseQuotient(pre.m[v].cwiseProduct(tw));
    }
  }
}

}  // namespace

StatusOr<TreeSgdResult> RunTreeSgd(
    const PoseGraph2d& graph,
    const GraphIndex& index,
    int sweeps,
    const std::function<void(double fraction)>& progress) {
  const size_t n = graph.nodes.size();
  size_t held_count = 0;
  for (size_t i = 0; i < n; ++i) held_count += index.held[i] ? 1 : 0;
  // A world root when priors or several held nodes anchor the graph.
  const bool world = !graph.priors.empty() || held_count != 1;
  const size_t vertices = n + (world ? 1 : 0);

  std::vector<Eigen::Vector3d> pose(vertices, Eigen::Vector3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    const Rigid2d& p = graph.nodes[i].world_T_node;
    pose[i] = Eigen::Vector3d(p.x(), p.y(), p.theta());
  }
  ConstraintSet set = BuildConstraints(graph, index, world, held_count);
  RFS_ASSIGN_OR_RETURN(Tree tree,
                       BuildSpanningTree(graph, set, std::move(pose)));
  const double total_length = OrderByTopNode(tree, set.constraints);

  int iteration = 1;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    const Preconditioner pre = ComputePreconditioner(tree, set.constraints);
    ++iteration;
    for (const Constraint& c : set.constraints) {
      if (c.length == 0) continue;
      ApplyConstraint(c, pre, iteration, tree);
    }
    if (progress) progress(static_cast<double>(sweep + 1) / sweeps);
  }

  TreeSgdResult result;
  result.poses.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = tree.PoseOf(i);
    result.poses.emplace_back(p.x(), p.y(), p.z());
    if (!result.poses.back().translation().allFinite() ||
        !std::isfinite(result.poses.back().theta())) {
      return InternalError("SGD diverged: node " +
                           std::to_string(graph.nodes[i].id) +
                           " has a non-finite pose");
    }
  }
  result.sweeps = sweeps;
  result.total_path_length = total_length;
  return result;
}

}  // namespace rfs::slam::internal
