#ifndef RFS_SLAM_POSE_GRAPH_OPTIMIZER_H_
#define RFS_SLAM_POSE_GRAPH_OPTIMIZER_H_

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/status.h"
#include "slam/pose_graph/pose_graph.h"

namespace rfs::slam {

// Progress of long work: a fraction in [0, 1] and the stage's name.
using PoseGraphProgressFn =
    std::function<void(double fraction, std::string_view stage)>;

// How the solver starts.
enum class PoseGraphInitialization {
  // The nodes' poses as given (a file's VERTEX lines, a run's trajectory).
  kGiven,
  // Chordal relaxation of the rotations, then the translations by linear
  // least squares (Carlone, Tron, Daniilidis, Dellaert, "Initialization
  // techniques for 3D SLAM: a survey on rotation estimation and its use in
  // pose graph optimization", ICRA 2015, section III-B, here on SO(2)):
  // independent of the odometry, so long drifting chains and poor guesses
  // neither cost hundreds of iterations nor end in local minima.
  kChordal,
};
// "given" (also "odometry"), "chordal".
StatusOr<PoseGraphInitialization> ParsePoseGraphInitialization(
    std::string_view text);
std::string_view PoseGraphInitializationName(PoseGraphInitialization init);

enum class PoseGraphOptimizer {
  // Levenberg-Marquardt in Ceres with sparse Cholesky (SuiteSparse CHOLMOD)
  // on the normal equations.
  kCeres,
  // Stochastic gradient descent on a tree parameterisation (Olson, Leonard,
  // Teller, ICRA 2006; Grisetti, Stachniss, Grzonka, Burgard, RSS 2007: the
  // TORO 2D optimiser), for comparison as the paper did with [11].
  kSgd,
};
// "ceres", "sgd" (also "toro").
StatusOr<PoseGraphOptimizer> ParsePoseGraphOptimizer(std::string_view text);
std::string_view PoseGraphOptimizerName(PoseGraphOptimizer optimizer);

enum class RobustLoss {
  kNone,
  // Quadratic within `robust_loss_scale` whitened units, linear beyond.
  kHuber,
  // log(1 + s / c^2): a factor at ten scales weighs 1/100 of a quadratic one.
  kCauchy,
};
// "none", "huber", "cauchy".
StatusOr<RobustLoss> ParseRobustLoss(std::string_view text);
std::string_view RobustLossName(RobustLoss loss);

struct PoseGraphOptions {
  PoseGraphObjective objective = PoseGraphObjective::kChi2;
  PoseGraphOptimizer optimizer = PoseGraphOptimizer::kCeres;
  PoseGraphInitialization initialization = PoseGraphInitialization::kChordal;

  // Robust loss on the priors marked robust (QR sightings). Huber keeps a
  // convex problem; Cauchy gives gross outliers (a code posted at the wrong
  // place) far less pull. The scale is in whitened units (sqrt(e^T Omega e)):
  // raising it trusts sightings further from the consensus, lowering it
  // discounts good ones too. Relative edges carry no robust loss unless
  // robust_edges is set or the edge is marked robust (odometry does not
  // have outliers; loop closures of a front end might).
  RobustLoss robust_loss = RobustLoss::kCauchy;
  double robust_loss_scale = 2.0;
  bool robust_edges = false;

  // Ceres: the iteration cap of Levenberg-Marquardt. Raising it lets poor
  // starts converge (from odometry, manhattan needs hundreds); the chordal
  // start converges in a handful.
  int max_iterations = 200;
  // Ceres's relative cost decrease tolerance (its function_tolerance, Ceres's
  // default): the benchmark optima are reached to better than 1e-5 with it;
  // lowering it polishes longer for digits nobody needs.
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  // Threads for Ceres's Jacobian evaluation and linear algebra. The result
  // is the same for any count.
  int num_threads = 1;

  // SGD: iterations over all constraints (TORO's default, 100). Each is
  // linear in the total tree path length of the constraints.
  int sgd_iterations = 100;

  // Called with the fraction done and the stage ("chordal", "ceres",
  // "sgd"); may be empty.
  PoseGraphProgressFn progress;

  // Every option but the progress callback, with their ranges
  // (optimizer_options.cc).
  static const OptionSchema<PoseGraphOptions>& Schema();
  // InvalidArgument naming the field ("PoseGraphOptions.max_iterations").
  Status Validate() const;
};

// Why and how the solve ended.
struct PoseGraphSummary {
  PoseGraphOptimizer optimizer = PoseGraphOptimizer::kCeres;
  PoseGraphObjective objective = PoseGraphObjective::kChi2;
  PoseGraphInitialization initialization = PoseGraphInitialization::kChordal;
  int nodes = 0;
  int edges = 0;
  int priors = 0;
  int iterations = 0;  // Ceres's successful + unsuccessful steps; SGD sweeps.
  // The objective (with the robust loss) at the start of the solver, after
  // the initialisation, and at the end.
  double initial_cost = 0;
  double final_cost = 0;
  // The objective without robust loss at the given poses, after the
  // initialisation and at the end (equal to the costs above when no robust
  // loss applies).
  double given_cost = 0;
  double initialized_cost = 0;
  double final_cost_unrobust = 0;
  // "CONVERGENCE", "NO_CONVERGENCE" (the iteration cap), "FAILURE",
  // "USER_FAILURE"; SGD: "SWEEPS" (it ran its sweeps).
  std::string termination;
  std::string message;  // Ceres's explanation.
  // Ceres's IsSolutionUsable(): a converged or capped solve. An unusable one
  // is returned as an error, never as a result.
  bool usable = false;
  double initialization_s = 0;
  double solve_s = 0;

  // "ceres/g2o from chordal: 3500 nodes, 5453 edges, 0 priors; 7 iterations,
  // cost 1.2e+04 -> 1766.73 (CONVERGENCE), 0.03 + 0.21 s".
  std::string Summary() const;
};

struct PoseGraphResult {
  PoseGraph2d graph;  // The input with the optimised node poses.
  PoseGraphSummary summary;
  // Per prior, after the solve: its whitened error norm sqrt(e^T Omega e)
  // and the weight the robust loss gives it there (rho'(s), 1 for a
  // quadratic factor; SGD applies no loss, the weight is what Ceres's would
  // be): how far a sighting stands from the consensus.
  std::vector<double> prior_whitened_error;
  std::vector<double> prior_weight;
};

// Optimises the graph. Nodes without a guess (has_guess false) get one from
// InitialGuessFromOdometry first. Gauge: fixed nodes stay; in a connected
// component with no fixed node and no prior, the first node is held where
// it is (the guess; the chordal start keeps it too), since the objective
// cannot tell where such a component lies. Errors: InvalidArgument for bad
// options or what ValidatePoseGraph refuses; Internal with the solver's
// message for an unusable solve (a NaN, a failed factorisation).
StatusOr<PoseGraphResult> OptimizePoseGraph(
    const PoseGraph2d& graph, const PoseGraphOptions& options = {});

// The chordal initialisation alone (see kChordal): rotations from the
// relaxed linear problem r_to = R(theta_ij) r_from over r = (cos, sin),
// weighted by Omega(2, 2) and projected back onto SO(2), then translations
// from t_to - t_from = R_from t_ij weighted by the translational
// information. Anchors as in OptimizePoseGraph; priors act as edges from the
// fixed world origin (through the node nearer in time). Errors: as
// OptimizePoseGraph; Internal when the sparse factorisation fails.
StatusOr<PoseGraph2d> ChordalInitialization(const PoseGraph2d& graph);

}  // namespace rfs::slam

#endif  // RFS_SLAM_POSE_GRAPH_OPTIMIZER_H_
