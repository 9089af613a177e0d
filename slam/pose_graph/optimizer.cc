#include "slam/pose_graph/optimizer.h"

#include <Eigen/Eigenvalues>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "slam/pose_graph/internal/cost_functions.h"
#include "slam/pose_graph/internal/graph_index.h"
#include "slam/pose_graph/internal/tree_sgd.h"

namespace rfs::slam {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

// S with S^T S = Omega (Omega positive semi-definite).
Eigen::Matrix3d SqrtInformation(const Eigen::Matrix3d& info) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(info);
  const Eigen::Vector3d root = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  return root.asDiagonal() * eig.eigenvectors().transpose();
}

double Kappa(const Eigen::Matrix3d& info) { return info(2, 2); }
double Tau(const Eigen::Matrix3d& info) {
  return 2.0 / info.topLeftCorner<2, 2>().inverse().trace();
}

std::unique_ptr<ceres::LossFunction> MakeLoss(RobustLoss loss, double scale) {
  switch (loss) {
    case RobustLoss::kNone:
      return nullptr;
    case RobustLoss::kHuber:
      return std::make_unique<ceres::HuberLoss>(scale);
    case RobustLoss::kCauchy:
      return std::make_unique<ceres::CauchyLoss>(scale);
  }
  return nullptr;
}

class ProgressCallback : public ceres::IterationCallback {
 public:
  ProgressCallback(const PoseGraphProgressFn& fn, int max_iterations)
      : fn_(fn), max_iterations_(max_iterations) {}
  ceres::CallbackReturnType operator()(
      const ceres::IterationSummary& summary) override {
    fn_(std::min(1.0, static_cast<double>(summary.iteration) / max_iterations_),
        "ceres");
    return ceres::SOLVER_CONTINUE;
  }

 private:
  const PoseGraphProgressFn& fn_;
  int max_iterations_;
};

std::string TerminationName(ceres::TerminationType type) {
  switch (type) {
    case ceres::CONVERGENCE:
      return "CONVERGENCE";
    case ceres::NO_CONVERGENCE:
      return "NO_CONVERGENCE";
    case ceres::FAILURE:
      return "FAILURE";
    case ceres::USER_SUCCESS:
      return "USER_SUCCESS";
    case ceres::USER_FAILURE:
      return "USER_FAILURE";
  }
  return "UNKNOWN";
}

struct PriorDiagnostics {
  std::vector<double> whitened;
  std::vector<double> weight;
};

PriorDiagnostics DiagnosePriors(const PoseGraph2d& graph,
                                const internal::GraphIndex& g,
                                const PoseGraphOptions& options) {
  PriorDiagnostics d;
  const std::unique_ptr<ceres::LossFunction> loss =
      MakeLoss(options.robust_loss, options.robust_loss_scale);
  for (size_t k = 0; k < graph.priors.size(); ++k) {
    const PoseGraphPrior& p = graph.priors[k];
    const Eigen::Vector3d e =
        PriorError(p,
                   graph.nodes[g.prior_a[k]].world_T_node,
                   graph.nodes[g.prior_b[k]].world_T_node,
                   options.objective == PoseGraphObjective::kG2oEdgeSe2);
    const double s = e.dot(p.information * e);
    d.whitened.push_back(std::sqrt(s));
    double rho[3] = {s, 1, 0};
    if (loss && p.robust) loss->Evaluate(s, rho);
    d.weight.push_back(rho[1]);
  }
  return d;
}

// Solves from the graph's poses with TORO's tree SGD, in place.
Status SolveWithSgd(const internal::GraphIndex& g,
                    const PoseGraphOptions& options,
                    PoseGraph2d& graph,
                    PoseGraphSummary& summary) {
  const auto solve_start = std::chrono::steady_clock::now();
  auto sgd = internal::RunTreeSgd(
      graph, g, options.sgd_iterations, [&](double fraction) {
        if (options.progress) options.progress(fraction, "sgd");
      });
  if (!sgd.ok()) return sgd.status();
  for (size_t i = 0; i < graph.nodes.size(); ++i) {
    graph.nodes[i].world_T_node = sgd->poses[i];
  }
  summary.solve_s = SecondsSince(solve_start);
  summary.iterations = sgd->sweeps;
  summary.initial_cost = summary.initialized_cost;
  RFS_ASSIGN_OR_RETURN(summary.final_cost,
                       EvaluatePoseGraphCost(graph, options.objective));
  summary.final_cost_unrobust = summary.final_cost;
  summary.termination = "SWEEPS";
  summary.message =
      std::to_string(sgd->sweeps) + " sweeps, total tree path length " +
      std::to_string(static_cast<int64_t>(sgd->total_path_length));
  summary.usable = std::isfinite(summary.final_cost);
  if (!summary.usable) {
    return InternalError("SGD ended with a non-finite cost");
  }
  return Status::Ok();
}

using NodeParameters = std::vector<std::array<double, 3>>;  // x, y, theta.

ceres::CostFunction* NewEdgeCost(const PoseGraphEdge& e,
                                 PoseGraphObjective objective) {
  if (objective == PoseGraphObjective::kSeSync) {
    return internal::SeSyncEdgeCost::Create(
        e.from_T_to, Kappa(e.information), Tau(e.information));
  }
  if (objective == PoseGraphObjective::kG2oEdgeSe2) {
    return internal::Chi2EdgeCost::Create(
        e.from_T_to, SqrtInformation(e.information), true);
  }
  return new internal::AnalyticChi2EdgeCost(e.from_T_to,
                                            SqrtInformation(e.information));
}

// The options' robust loss for a robust factor, none for another; the
// problem owns it.
ceres::LossFunction* NewLoss(bool robust, const PoseGraphOptions& options) {
  return robust ? MakeLoss(options.robust_loss, options.robust_loss_scale)
                      .release()
                : nullptr;
}

// The edges' residuals, then the priors' (on one node, or interpolated
// between two).
void AddResiduals(const PoseGraph2d& graph,
                  const internal::GraphIndex& g,
                  const PoseGraphOptions& options,
                  NodeParameters& x,
                  ceres::Problem& problem) {
  for (size_t k = 0; k < graph.edges.size(); ++k) {
    const PoseGraphEdge& e = graph.edges[k];
    ceres::CostFunction* cost = NewEdgeCost(e, options.objective);
    ceres::LossFunction* loss =
        NewLoss(options.robust_edges || e.robust, options);
    problem.AddResidualBlock(
        cost, loss, x[g.edge_from[k]].data(), x[g.edge_to[k]].data());
  }
  const bool sesync = options.objective == PoseGraphObjective::kSeSync;
  const bool g2o = options.objective == PoseGraphObjective::kG2oEdgeSe2;
  for (size_t k = 0; k < graph.priors.size(); ++k) {
    const PoseGraphPrior& p = graph.priors[k];
    auto* functor =
        new internal::InterpolatedPriorCost(p.a_T_observation,
                                            p.b_T_observation,
                                            p.fraction,
                                            p.world_T_observation,
                                            SqrtInformation(p.information),
                                            sesync,
                                            g2o,
                                            Kappa(p.information),
                                            Tau(p.information));
    ceres::LossFunction* loss = NewLoss(p.robust, options);
    if (g.prior_a[k] == g.prior_b[k]) {
      problem.AddResidualBlock(
          new ceres::AutoDiffCostFunction<internal::InterpolatedPriorCost,
                                          4,
                                          3>(functor),
          loss,
          x[g.prior_a[k]].data());
    } else {
      problem.AddResidualBlock(
          new ceres::
              AutoDiffCostFunction<internal::InterpolatedPriorCost, 4, 3, 3>(
                  functor),
          loss,
          x[g.prior_a[k]].data(),
          x[g.prior_b[k]].data());
    }
  }
}

ceres::Solver::Options SolverOptions(const PoseGraphOptions& options) {
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  return solver_options;
}

// Solves from the graph's poses with Ceres's Levenberg-Marquardt, in place.
Status SolveWithCeres(const internal::GraphIndex& g,
                      const PoseGraphOptions& options,
                      PoseGraph2d& graph,
                      PoseGraphSummary& summary) {
  const auto solve_start = std::chrono::steady_clock::now();
  NodeParameters x(graph.nodes.size());
  for (size_t i = 0; i < graph.nodes.size(); ++i) {
    const Rigid2d& p = graph.nodes[i].world_T_node;
    x[i] = {p.x(), p.y(), p.theta()};
  }
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::unique_ptr<ceres::Manifold> manifold(internal::NewPoseManifold());
  for (size_t i = 0; i < x.size(); ++i) {
    problem.AddParameterBlock(x[i].data(), 3, manifold.get());
  }
  AddResiduals(graph, g, options, x, problem);
  for (size_t i = 0; i < x.size(); ++i) {
    if (g.held[i]) problem.SetParameterBlockConstant(x[i].data());
  }

  ceres::Solver::Options solver_options = SolverOptions(options);
  ProgressCallback callback(options.progress, options.max_iterations);
  if (options.progress) solver_options.callbacks.push_back(&callback);
  std::string why_not;
  if (!solver_options.IsValid(&why_not)) {
    return InternalError("Ceres refused the solver options: " + why_not);
  }
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(solver_options, &problem, &ceres_summary);
  summary.solve_s = SecondsSince(solve_start);
  summary.iterations =
      ceres_summary.num_successful_steps + ceres_summary.num_unsuccessful_steps;
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.termination = TerminationName(ceres_summary.termination_type);
  summary.message = ceres_summary.message;
  summary.usable = ceres_summary.IsSolutionUsable();
  if (!summary.usable || !std::isfinite(summary.final_cost)) {
    return InternalError("pose graph solve failed (" + summary.termination +
                         "): " + ceres_summary.message);
  }
  for (size_t i = 0; i < x.size(); ++i) {
    graph.nodes[i].world_T_node = Rigid2d(x[i][0], x[i][1], x[i][2]);
  }
  RFS_ASSIGN_OR_RETURN(summary.final_cost_unrobust,
                       EvaluatePoseGraphCost(graph, options.objective));
  return Status::Ok();
}

}  // namespace

StatusOr<PoseGraphInitialization> ParsePoseGraphInitialization(
    std::string_view text) {
  if (text == "given" || text == "odometry") {
    return PoseGraphInitialization::kGiven;
  }
  if (text == "chordal") return PoseGraphInitialization::kChordal;
  return InvalidArgumentError("unknown initialisation '" + std::string(text) +
                              "' (expected chordal or given)");
}

std::string_view PoseGraphInitializationName(PoseGraphInitialization init) {
  return init == PoseGraphInitialization::kChordal ? "chordal" : "given";
}

StatusOr<PoseGraphOptimizer> ParsePoseGraphOptimizer(std::string_view text) {
  if (text == "ceres") return PoseGraphOptimizer::kCeres;
  if (text == "sgd" || text == "toro") return PoseGraphOptimizer::kSgd;
  return InvalidArgumentError("unknown optimizer '" + std::string(text) +
                              "' (expected ceres or sgd)");
}

std::string_view PoseGraphOptimizerName(PoseGraphOptimizer optimizer) {
  return optimizer == PoseGraphOptimizer::kCeres ? "ceres" : "sgd";
}

StatusOr<RobustLoss> ParseRobustLoss(std::string_view text) {
  if (text == "none") return RobustLoss::kNone;
  if (text == "huber") return RobustLoss::kHuber;
  if (text == "cauchy") return RobustLoss::kCauchy;
  return InvalidArgumentError("unknown robust loss '" + std::string(text) +
                              "' (expected none, huber or cauchy)");
}

std::string_view RobustLossName(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone:
      return "none";
    case RobustLoss::kHuber:
      return "huber";
    case RobustLoss::kCauchy:
      return "cauchy";
  }
  return "?";
}

std::string PoseGraphSummary::Summary() const {
  char buf[512];
  std::snprintf(
      buf,
      sizeof(buf),
      "%s/%s from %s: %d nodes, %d edges, %d priors; %d iterations, "
      "cost %.6g -> %.6g (%s), %.3f + %.3f s",
      std::string(PoseGraphOptimizerName(optimizer)).c_str(),
      std::string(PoseGraphObjectiveName(objective)).c_str(),
      std::string(PoseGraphInitializationName(initialization)).c_str(),
      nodes,
      edges,
      priors,
      iterations,
      initial_cost,
      final_cost,
      termination.c_str(),
      initialization_s,
      solve_s);
  return buf;
}

StatusOr<PoseGraphResult> OptimizePoseGraph(const PoseGraph2d& input,
                                            const PoseGraphOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_ASSIGN_OR_RETURN(PoseGraph2d graph, InitialGuessFromOdometry(input));
  PoseGraphResult result;
  PoseGraphSummary& summary = result.summary;
  summary.optimizer = options.optimizer;
  summary.objective = options.objective;
  summary.initialization = options.initialization;
  summary.nodes = static_cast<int>(graph.nodes.size());
  summary.edges = static_cast<int>(graph.edges.size());
  summary.priors = static_cast<int>(graph.priors.size());
  RFS_ASSIGN_OR_RETURN(summary.given_cost,
                       EvaluatePoseGraphCost(graph, options.objective));

  const auto init_start = std::chrono::steady_clock::now();
  if (options.initialization == PoseGraphInitialization::kChordal) {
    if (options.progress) options.progress(0.0, "chordal");
    RFS_ASSIGN_OR_RETURN(graph, ChordalInitialization(graph));
  }
  summary.initialization_s = SecondsSince(init_start);
  RFS_ASSIGN_OR_RETURN(summary.initialized_cost,
                       EvaluatePoseGraphCost(graph, options.objective));
  const internal::GraphIndex g = internal::BuildGraphIndex(graph);
  if (options.optimizer == PoseGraphOptimizer::kSgd) {
    RFS_RETURN_IF_ERROR(SolveWithSgd(g, options, graph, summary));
  } else {
    RFS_RETURN_IF_ERROR(SolveWithCeres(g, options, graph, summary));
  }
  if (options.progress) options.progress(1.0, "done");
  PriorDiagnostics d = DiagnosePriors(graph, g, options);
  result.prior_whitened_error = std::move(d.whitened);
  result.prior_weight = std::move(d.weight);
  result.graph = std::move(graph);
  return result;
}

}  // namespace rfs::slam
