// Chordal initialisation (Carlone et al., ICRA 2015, section III-B) on SO(2).
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <cmath>
#include <vector>

#include "slam/pose_graph/internal/graph_index.h"
#include "slam/pose_graph/optimizer.h"

namespace rfs::slam {
namespace {

// Accumulates the normal equations H x = b of a linear least-squares problem
// over 2-vector unknowns, one per free node; held nodes enter as constants.
class NormalEquations {
 public:
  explicit NormalEquations(const std::vector<int64_t>& unknown_of)
      : unknown_of_(unknown_of) {
    int64_t count = 0;
    for (const int64_t u : unknown_of) count += u >= 0 ? 1 : 0;
    b_ = Eigen::VectorXd::Zero(2 * count);
    size_ = 2 * count;
  }

  // Adds the residual  A_to x_to + A_from x_from + c  with weight W, where
  // x_from is known (value_from) when its node is held; to == from is
  // allowed for a one-node residual (pass A_from zero).
  void Add(size_t to,
           const Eigen::Matrix2d& a_to,
           size_t from,
           const Eigen::Matrix2d& a_from,
           Eigen::Vector2d c,
           const Eigen::Matrix2d& w,
           const std::vector<Eigen::Vector2d>& values) {
    const int64_t ut = unknown_of_[to];
    const int64_t uf = unknown_of_[from];
    const bool two = from != to;
    if (ut < 0) c += a_to * values[to];
    if (two && uf < 0) c += a_from * values[from];
    auto block = [&](int64_t r, int64_t col, const Eigen::Matrix2d& m) {
      for (int i = 0; i < 2; ++i) {
        for (int j = 0; j < 2; ++j) {
          if (m(i, j) != 0)
            triplets_.emplace_back(2 * r + i, 2 * col + j, m(i, j));
        }
      }
    };
    if (ut >= 0) {
      block(ut, ut, a_to.transpose() * w * a_to);
      b_.segment<2>(2 * ut) -= a_to.transpose() * w * c;
    }
    if (two && uf >= 0) {
      block(uf, uf, a_from.transpose() * w * a_from);
      b_.segment<2>(2 * uf) -= a_from.transpose() * w * c;
    }
    if (two && ut >= 0 && uf >= 0) {
      block(ut, uf, a_to.transpose() * w * a_from);
      block(uf, ut, a_from.transpose() * w * a_to);
    }
  }

  StatusOr<Eigen::VectorXd> Solve(const char* what) {
    if (size_ == 0) return Eigen::VectorXd();
    Eigen::SparseMatrix<double> h(size_, size_);
    h.setFromTriplets(triplets_.begin(), triplets_.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(h);
    if (solver.info() != Eigen::Success) {
      return InternalError(std::string("chordal initialisation: the ") + what +
                           " system could not be factorised");
    }
    Eigen::VectorXd x = solver.solve(b_);
    if (solver.info() != Eigen::Success || !x.allFinite()) {
      return InternalError(std::string("chordal initialisation: the ") + what +
                           " system has no finite solution");
    }
    return x;
  }

 private:
  const std::vector<int64_t>& unknown_of_;
  std::vector<Eigen::Triplet<double>> triplets_;
  Eigen::VectorXd b_;
  int64_t size_ = 0;
};

Eigen::Matrix2d Rot(double theta) {
  Eigen::Matrix2d r;
  r << std::cos(theta), -std::sin(theta), std::sin(theta), std::cos(theta);
  return r;
}

}  // namespace

StatusOr<PoseGraph2d> ChordalInitialization(const PoseGraph2d& input) {
  RFS_ASSIGN_OR_RETURN(PoseGraph2d graph, InitialGuessFromOdometry(input));
  const internal::GraphIndex g = internal::BuildGraphIndex(graph);
  const size_t n = graph.nodes.size();
  std::vector<int64_t> unknown_of(n, -1);
  int64_t unknowns = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!g.held[i]) unknown_of[i] = unknowns++;
  }
  const Eigen::Matrix2d identity = Eigen::Matrix2d::Identity();
  const Eigen::Matrix2d zero = Eigen::Matrix2d::Zero();

  // Rotations: r = (cos theta, sin theta) is the first column of R, and
  // R_to = R_from R_ij reads r_to = R(theta_ij) r_from.
  std::vector<Eigen::Vector2d> r(n);
  for (size_t i = 0; i < n; ++i) {
    const double t = graph.nodes[i].world_T_node.theta();
    r[i] = Eigen::Vector2d(std::cos(t), std::sin(t));
  }
  {
    NormalEquations eq(unknown_of);
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const PoseGraphEdge& e = graph.edges[k];
      const double kappa = e.information(2, 2);
      eq.Add(g.edge_to[k],
             identity,
             g.edge_from[k],
             -Rot(e.from_T_to.theta()),
             Eigen::Vector2d::Zero(),
             kappa * identity,
             r);
    }
    for (size_t k = 0; k < graph.priors.size(); ++k) {
      const size_t node = g.PriorNode(graph, k);
      const double theta = g.PriorNodeMeasurement(graph, k).theta();
      eq.Add(node,
             identity,
             node,
             zero,
             -Eigen::Vector2d(std::cos(theta), std::sin(theta)),
             graph.priors[k].information(2, 2) * identity,
             r);
    }
    RFS_ASSIGN_OR_RETURN(const Eigen::VectorXd x, eq.Solve("rotation"));
    for (size_t i = 0; i < n; ++i) {
      if (unknown_of[i] < 0) continue;
      const Eigen::Vector2d v = x.segment<2>(2 * unknown_of[i]);
      graph.nodes[i].world_T_node = Rigid2d(
          graph.nodes[i].world_T_node.translation(), std::atan2(v.y(), v.x()));
    }
  }

  // Translations with the rotations fixed: t_to - t_from - R_from t_ij, its
  // information (given in the frame of `from` for the chi2 error) rotated
  // into the world frame; a prior's is in the world frame already.
  std::vector<Eigen::Vector2d> t(n);
  for (size_t i = 0; i < n; ++i)
    t[i] = graph.nodes[i].world_T_node.translation();
  {
    NormalEquations eq(unknown_of);
    for (size_t k = 0; k < graph.edges.size(); ++k) {
      const PoseGraphEdge& e = graph.edges[k];
      const Eigen::Matrix2d r_from =
          graph.nodes[g.edge_from[k]].world_T_node.rotation_matrix();
      eq.Add(g.edge_to[k],
             identity,
             g.edge_from[k],
             -identity,
             -(r_from * e.from_T_to.translation()),
             r_from * e.information.topLeftCorner<2, 2>() * r_from.transpose(),
             t);
    }
    for (size_t k = 0; k < graph.priors.size(); ++k) {
      const size_t node = g.PriorNode(graph, k);
      const Rigid2d measured = g.PriorNodeMeasurement(graph, k);
      eq.Add(node,
             identity,
             node,
             zero,
             -measured.translation(),
             graph.priors[k].information.topLeftCorner<2, 2>(),
             t);
    }
    RFS_ASSIGN_OR_RETURN(const Eigen::VectorXd x, eq.Solve("translation"));
    for (size_t i = 0; i < n; ++i) {
      if (unknown_of[i] < 0) continue;
      graph.nodes[i].world_T_node = Rigid2d(
          x.segment<2>(2 * unknown_of[i]), graph.nodes[i].world_T_node.theta());
    }
  }
  return graph;
}

}  // namespace rfs::slam
