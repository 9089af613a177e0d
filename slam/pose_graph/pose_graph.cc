#include "slam/pose_graph/pose_graph.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <deque>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/angle.h"

namespace rfs::slam {
namespace {

bool Finite(const Rigid2d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) &&
         std::isfinite(p.theta());
}

}  // namespace

Status ValidateInformationMatrix(const Eigen::Matrix3d& info,
                                 const std::string& where) {
  if (!info.allFinite()) {
    return InvalidArgumentError("information matrix is not finite", where);
  }
  if ((info - info.transpose()).cwiseAbs().maxCoeff() >
      1e-9 * (1.0 + info.cwiseAbs().maxCoeff())) {
    return InvalidArgumentError("information matrix is not symmetric", where);
  }
  for (int i = 0; i < 3; ++i) {
    if (!(info(i, i) > 0)) {
      return InvalidArgumentError("information matrix diagonal entry " +
                                      std::to_string(i) + " is not positive",
                                  where);
    }
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(info);
  if (eig.eigenvalues().minCoeff() < -1e-9 * eig.eigenvalues().maxCoeff()) {
    return InvalidArgumentError(
        "information matrix is not positive semi-definite", where);
  }
  return Status::Ok();
}

namespace {

std::string EdgeName(size_t i, int64_t from, int64_t to) {
  return "edges[" + std::to_string(i) + "] (" + std::to_string(from) + " -> " +
         std::to_string(to) + ")";
}

double SeSyncTerm(const Eigen::Matrix3d& info,
                  const Rigid2d& predicted,
                  const Rigid2d& measured) {
  // ||R(a) - R(b)||_F^2 = 4 (1 - cos(a - b)).
  const double kappa = info(2, 2);
  const double tau = 2.0 / info.topLeftCorner<2, 2>().inverse().trace();
  const double dtheta = predicted.theta() - measured.theta();
  return kappa * 4.0 * (1.0 - std::cos(dtheta)) +
         tau * (predicted.translation() - measured.translation()).squaredNorm();
}

}  // namespace

int64_t PoseGraph2d::IndexOf(int64_t id) const {
  for (size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].id == id) return static_cast<int64_t>(i);
  }
  return -1;
}

Status ValidatePoseGraph(const PoseGraph2d& graph) {
  std::unordered_map<int64_t, size_t> index;
  index.reserve(graph.nodes.size());
  for (size_t i = 0; i < graph.nodes.size(); ++i) {
    const PoseGraphNode& n = graph.nodes[i];
    const std::string where =
        "nodes[" + std::to_string(i) + "] (id " + std::to_string(n.id) + ")";
    if (!index.emplace(n.id, i).second) {
      return InvalidArgumentError("duplicate node id", where);
    }
    if (!Finite(n.world_T_node)) {
      return InvalidArgumentError("pose is not finite", where);
    }
  }
  for (size_t i = 0; i < graph.edges.size(); ++i) {
    const PoseGraphEdge& e = graph.edges[i];
    const std::string where = EdgeName(i, e.from, e.to);
    if (!index.count(e.from) || !index.count(e.to)) {
      return InvalidArgumentError("names a node that does not exist", where);
    }
    if (e.from == e.to) return InvalidArgumentError("self-loop", where);
    if (!Finite(e.from_T_to)) {
      return InvalidArgumentError("measurement is not finite", where);
    }
    RFS_RETURN_IF_ERROR(ValidateInformationMatrix(e.information, where));
  }
  for (size_t i = 0; i < graph.priors.size(); ++i) {
    const PoseGraphPrior& p = graph.priors[i];
    const std::string where = "priors[" + std::to_string(i) + "]" +
                              (p.label.empty() ? "" : " (" + p.label + ")");
    if (!index.count(p.node_a) || !index.count(p.node_b)) {
      return InvalidArgumentError("names a node that does not exist", where);
    }
    if (!(p.fraction >= 0 && p.fraction <= 1)) {
      return InvalidArgumentError("fraction is not in [0, 1]", where);
    }
    if (!Finite(p.a_T_observation) || !Finite(p.b_T_observation) ||
        !Finite(p.world_T_observation)) {
      return InvalidArgumentError("pose is not finite", where);
    }
    RFS_RETURN_IF_ERROR(ValidateInformationMatrix(p.information, where));
  }
  return Status::Ok();
}

StatusOr<PoseGraphObjective> ParsePoseGraphObjective(std::string_view text) {
  if (text == "chi2" || text == "g2o") return PoseGraphObjective::kChi2;
  if (text == "g2o-edgese2") return PoseGraphObjective::kG2oEdgeSe2;
  if (text == "sesync") return PoseGraphObjective::kSeSync;
  return InvalidArgumentError("unknown objective '" + std::string(text) +
                              "' (expected chi2, g2o-edgese2 or sesync)");
}

std::string_view PoseGraphObjectiveName(PoseGraphObjective objective) {
  switch (objective) {
    case PoseGraphObjective::kChi2:
      return "chi2";
    case PoseGraphObjective::kG2oEdgeSe2:
      return "g2o-edgese2";
    case PoseGraphObjective::kSeSync:
      return "sesync";
  }
  return "?";
}

Eigen::Vector3d EdgeError(const PoseGraphEdge& edge,
                          const Rigid2d& world_T_from,
                          const Rigid2d& world_T_to,
                          bool g2o_convention) {
  const Rigid2d relative = world_T_from.inverse() * world_T_to;
  if (g2o_convention) {
    const Rigid2d e = edge.from_T_to.inverse() * relative;
    return Eigen::Vector3d(e.x(), e.y(), e.theta());
  }
  const Eigen::Vector2d t =
      relative.translation() - edge.from_T_to.translation();
  return Eigen::Vector3d(
      t.x(), t.y(), NormalizeAngle(relative.theta() - edge.from_T_to.theta()));
}

Rigid2d PriorPrediction(const PoseGraphPrior& prior,
                        const Rigid2d& world_T_a,
                        const Rigid2d& world_T_b) {
  const Rigid2d from_a = world_T_a * prior.a_T_observation;
  if (prior.node_a == prior.node_b || prior.fraction == 0) return from_a;
  return Interpolate(from_a, world_T_b * prior.b_T_observation, prior.fraction);
}

Eigen::Vector3d PriorError(const PoseGraphPrior& prior,
                           const Rigid2d& world_T_a,
                           const Rigid2d& world_T_b,
                           bool g2o_convention) {
  const Rigid2d p = PriorPrediction(prior, world_T_a, world_T_b);
  const Rigid2d& z = prior.world_T_observation;
  if (g2o_convention) {
    const Rigid2d e = z.inverse() * p;
    return Eigen::Vector3d(e.x(), e.y(), e.theta());
  }
  const Eigen::Vector2d t = p.translation() - z.translation();
  return Eigen::Vector3d(t.x(), t.y(), NormalizeAngle(p.theta() - z.theta()));
}

StatusOr<double> EvaluatePoseGraphCost(const PoseGraph2d& graph,
                                       PoseGraphObjective objective) {
  RFS_RETURN_IF_ERROR(ValidatePoseGraph(graph));
  std::unordered_map<int64_t, size_t> index;
  for (size_t i = 0; i < graph.nodes.size(); ++i) {
    index[graph.nodes[i].id] = i;
  }
  auto pose = [&](int64_t id) -> const Rigid2d& {
    return graph.nodes[index.at(id)].world_T_node;
  };
  const bool g2o = objective == PoseGraphObjective::kG2oEdgeSe2;
  double cost = 0;
  for (const PoseGraphEdge& e : graph.edges) {
    const Rigid2d& from = pose(e.from);
    const Rigid2d& to = pose(e.to);
    if (objective != PoseGraphObjective::kSeSync) {
      const Eigen::Vector3d r = EdgeError(e, from, to, g2o);
      cost += 0.5 * r.dot(e.information * r);
    } else {
      // ||t_to - t_from - R_from t_ij|| is the same norm in the from frame,
      // and ||R_to - R_from R_ij||_F = ||R_from^T R_to - R_ij||_F.
      cost += SeSyncTerm(e.information, from.inverse() * to, e.from_T_to);
    }
  }
  for (const PoseGraphPrior& p : graph.priors) {
    const Rigid2d& a = pose(p.node_a);
    const Rigid2d& b = pose(p.node_b);
    if (objective != PoseGraphObjective::kSeSync) {
      const Eigen::Vector3d r = PriorError(p, a, b, g2o);
      cost += 0.5 * r.dot(p.information * r);
    } else {
      cost += SeSyncTerm(
          p.information, PriorPrediction(p, a, b), p.world_T_observation);
    }
  }
  return cost;
}

StatusOr<PoseGraph2d> InitialGuessFromOdometry(PoseGraph2d graph) {
  RFS_RETURN_IF_ERROR(ValidatePoseGraph(graph));
  const size_t n = graph.nodes.size();
  std::unordered_map<int64_t, size_t> index;
  for (size_t i = 0; i < n; ++i) index[graph.nodes[i].id] = i;
  // Adjacency: (edge index, whether the edge leaves this node).
  std::vector<std::vector<std::pair<size_t, bool>>> adjacent(n);
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    adjacent[index[graph.edges[k].from]].push_back({k, true});
    adjacent[index[graph.edges[k].to]].push_back({k, false});
  }

  // Breadth-first from every node with a pose; with odometry_only, along
  // edges between consecutive ids only, so chains follow the robot's path
  // before any loop closure is used.
  auto flood = [&](bool odometry_only) {
    std::deque<size_t> queue;
    for (size_t i = 0; i < n; ++i) {
      if (graph.nodes[i].has_guess) queue.push_back(i);
    }
    while (!queue.empty()) {
      const size_t v = queue.front();
      queue.pop_front();
      for (const auto& [k, leaves] : adjacent[v]) {
        const PoseGraphEdge& e = graph.edges[k];
        PoseGraphNode& other = graph.nodes[index[leaves ? e.to : e.from]];
        if (other.has_guess) continue;
        if (odometry_only && e.to - e.from != 1 && e.from - e.to != 1) {
          continue;
        }
        const Rigid2d& base = graph.nodes[v].world_T_node;
        other.world_T_node =
            leaves ? base * e.from_T_to : base * e.from_T_to.inverse();
        other.has_guess = true;
        queue.push_back(index[other.id]);
      }
    }
  };
  // A component without any pose starts at the identity at its lowest id.
  auto seed_lowest = [&]() {
    int64_t best = -1;
    for (size_t i = 0; i < n; ++i) {
      if (graph.nodes[i].has_guess) continue;
      if (best < 0 ||
          graph.nodes[i].id < graph.nodes[static_cast<size_t>(best)].id) {
        best = static_cast<int64_t>(i);
      }
    }
    if (best < 0) return false;
    graph.nodes[static_cast<size_t>(best)].world_T_node = Rigid2d();
    graph.nodes[static_cast<size_t>(best)].has_guess = true;
    return true;
  };

  bool any_guess = false;
  for (const PoseGraphNode& node : graph.nodes) {
    any_guess = any_guess || node.has_guess;
  }
  if (!any_guess) seed_lowest();
  do {
    flood(true);
    flood(false);
  } while (seed_lowest());
  return graph;
}

}  // namespace rfs::slam
