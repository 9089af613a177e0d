#include "slam/pose_graph/internal/tree_sgd.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <numeric>

#include "core/angle.h"

namespace rfs::slam::internal {
namespace {

struct Constraint {
  size_t v1 = 0;
  size_t v2 = 0;
  Rigid2d z;  // Pose of v2 in the frame of v1.
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  size_t top = 0;
  int length = 0;
};

Eigen::Matrix3d RotateInformation(const Eigen::Matrix3d& s, double theta) {
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  r(0, 0) = std::cos(theta);
  r(0, 1) = -std::sin(theta);
  r(1, 0) = std::sin(theta);
  r(1, 1) = std::cos(theta);
  return r * s * r.transpose();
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
  const size_t kWorld = n;

  std::vector<Eigen::Vector3d> pose(vertices, Eigen::Vector3d::Zero());
  for (size_t i = 0; i < n; ++i) {
    const Rigid2d& p = graph.nodes[i].world_T_node;
    pose[i] = Eigen::Vector3d(p.x(), p.y(), p.theta());
  }

  std::vector<Constraint> constraints;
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
  size_t root = kWorld;
  for (size_t i = 0; i < n; ++i) {
    if (!index.held[i]) continue;
    if (!world) {
      root = i;
    } else {
      constraints.push_back({kWorld,
                             i,
                             graph.nodes[i].world_T_node,
                             1e3 * stiff * Eigen::Matrix3d::Identity()});
    }
  }

  // Breadth-first spanning tree from the root (TORO's buildMST).
  std::vector<std::vector<size_t>> adjacent(vertices);
  for (size_t k = 0; k < constraints.size(); ++k) {
    adjacent[constraints[k].v1].push_back(constraints[k].v2);
    adjacent[constraints[k].v2].push_back(constraints[k].v1);
  }
  constexpr size_t kNone = std::numeric_limits<size_t>::max();
  std::vector<size_t> parent(vertices, kNone);
  std::vector<int> level(vertices, -1);
  level[root] = 0;
  std::deque<size_t> queue{root};
  while (!queue.empty()) {
    const size_t v = queue.front();
    queue.pop_front();
    for (const size_t w : adjacent[v]) {
      if (level[w] >= 0) continue;
      level[w] = level[v] + 1;
      parent[w] = v;
      queue.push_back(w);
    }
  }
  for (size_t v = 0; v < vertices; ++v) {
    if (level[v] < 0) {
      return InternalError("SGD: node " + std::to_string(graph.nodes[v].id) +
                           " is not connected to the tree's root");
    }
  }

  // Parameters: pose minus parent pose, in the world frame.
  std::vector<Eigen::Vector3d> param(vertices, Eigen::Vector3d::Zero());
  for (size_t v = 0; v < vertices; ++v) {
    if (parent[v] == kNone) continue;
    param[v] = pose[v] - pose[parent[v]];
    param[v].z() = NormalizeAngle(param[v].z());
  }
  auto pose_of = [&](size_t v) {
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    while (parent[v] != kNone) {
      p += param[v];
      v = parent[v];
    }
    return Eigen::Vector3d(p + pose[v]);  // pose[root] never changes.
  };

  // Top node and path length of every constraint; order by top level.
  double total_length = 0;
  for (Constraint& c : constraints) {
    size_t a = c.v1, b = c.v2;
    int length = 0;
    while (a != b) {
      if (level[a] > level[b]) {
        a = parent[a];
        ++length;
      } else if (level[b] > level[a]) {
        b = parent[b];
        ++length;
      } else {
        a = parent[a];
        b = parent[b];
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
                     return level[x.top] < level[y.top];
                   });

  std::vector<Eigen::Vector3d> m(vertices);
  int iteration = 1;
  for (int sweep = 0; sweep < sweeps; ++sweep) {
    // Preconditioner.
    std::fill(m.begin(), m.end(), Eigen::Vector3d::Zero());
    Eigen::Vector3d gamma =
        Eigen::Vector3d::Constant(std::numeric_limits<double>::max());
    for (const Constraint& c : constraints) {
      const Eigen::Vector3d w =
          RotateInformation(c.s, pose_of(c.v1).z()).diagonal();
      for (const size_t start : {c.v1, c.v2}) {
        for (size_t v = start; v != c.top; v = parent[v]) {
          m[v] += w;
          gamma = gamma.cwiseMin(w);
        }
      }
    }
    ++iteration;
    for (const Constraint& c : constraints) {
      if (c.length == 0) continue;
      const Eigen::Vector3d p1 = pose_of(c.v1);
      const Eigen::Vector3d p2 = pose_of(c.v2);
      const Rigid2d t12 = Rigid2d(p1.x(), p1.y(), p1.z()) * c.z;
      Eigen::Vector3d r(t12.x() - p2.x(),
                        t12.y() - p2.y(),
                        NormalizeAngle(t12.theta() - p2.z()));
      const Eigen::Vector3d d = 2.0 * RotateInformation(c.s, p1.z()) * r;
      Eigen::Vector3d tw = Eigen::Vector3d::Zero();
      for (const size_t start : {c.v1, c.v2}) {
        for (size_t v = start; v != c.top; v = parent[v]) {
          tw += m[v].cwiseInverse();
        }
      }
      Eigen::Vector3d beta;
      for (int k = 0; k < 3; ++k) {
        const double alpha = 1.0 / (gamma[k] * iteration);
        beta[k] = c.length * alpha * d[k];
        if (std::abs(beta[k]) > std::abs(r[k])) beta[k] = r[k];
      }
      for (const size_t start : {c.v1, c.v2}) {
        const double sign = start == c.v1 ? -1.0 : 1.0;
        for (size_t v = start; v != c.top; v = parent[v]) {
          param[v] += sign * beta.cwiseQuotient(m[v].cwiseProduct(tw));
        }
      }
    }
    if (progress) progress(static_cast<double>(sweep + 1) / sweeps);
  }

  TreeSgdResult result;
  result.poses.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = pose_of(i);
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
