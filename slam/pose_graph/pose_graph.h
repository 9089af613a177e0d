#ifndef RFS_SLAM_POSE_GRAPH_POSE_GRAPH_H_
#define RFS_SLAM_POSE_GRAPH_POSE_GRAPH_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"

namespace rfs::slam {

// A planar pose graph (paper section III-E; Grisetti et al., "A tutorial on
// graph-based SLAM", 2010): nodes are poses in one frame (`world`: a file's
// own frame, or `building` once QR factors register a run), edges are
// measured relative motions between two nodes, and priors are absolute
// measurements of the body's pose in `world`, taken at a time between two
// nodes. Information matrices are 3x3 in the order (x, y, theta), for the
// error vector each residual below states.

struct PoseGraphNode {
  int64_t id = 0;
  Rigid2d world_T_node;
  // A fixed node keeps its pose (g2o's FIX); the optimiser fixes the first
  // node when nothing else anchors the graph (no fixed node, no prior).
  bool fixed = false;
  // False when a file gave no initial pose for the node (manhattan.g2o has no
  // VERTEX lines); InitialGuessFromOdometry fills it.
  bool has_guess = true;
};

// The relative motion of node `to` in the frame of node `from`, weighted by
// `information`. Its error (the default objective, kChi2) is the one of
// Ceres's pose_graph_2d example and of TORO, in the frame of `from`:
//   e = [R_from^T (t_to - t_from) - t_ij;  wrap(theta_to - theta_from -
//        theta_ij)].
// g2o's EdgeSE2 (kG2oEdgeSe2) rotates the translation part into the frame of
// the measurement: the (x, y, theta) vector of Z^-1 * (X_from^-1 X_to), i.e.
// R_ij^T times the above; the two differ when the translational information
// is not isotropic (both benchmark files).
struct PoseGraphEdge {
  int64_t from = 0;
  int64_t to = 0;
  Rigid2d from_T_to;
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  // The optimiser's robust loss applies to this edge (a loop closure of a
  // front end, which may be wrong), as it does to every edge with
  // PoseGraphOptions::robust_edges.
  bool robust = false;
};

// An absolute measurement of the body's pose at a time between two nodes (a
// QR sighting; Cartographer's landmark cost function does the same for
// landmarks seen between nodes). Each node predicts the body's pose at that
// time through the trajectory's own motion since the node
// (`a_T_observation`, `b_T_observation`), and the prediction is their
// interpolation (translation linear, angle along the shorter arc) at
// `fraction` (0 at a, 1 at b):
//   P = Interpolate(world_T_a * a_T_obs, world_T_b * b_T_obs, fraction).
// Its error (kChi2) is an edge's from the world origin:
//   e = [t_P - t_Z (world frame);  wrap(theta_P - theta_Z)],
// so the information of a QR sighting is the inverse of its covariance in
// the building frame; g2o's EdgeSE2Prior (kG2oEdgeSe2) takes the vector of
// Z^-1 * P. A prior on one node has node_a == node_b, fraction 0 and an
// identity offset (g2o's EDGE_PRIOR_SE2).
struct PoseGraphPrior {
  int64_t node_a = 0;
  int64_t node_b = 0;
  double fraction = 0;
  Rigid2d a_T_observation;
  Rigid2d b_T_observation;
  Rigid2d world_T_observation;
  Eigen::Matrix3d information = Eigen::Matrix3d::Identity();
  // Whether the optimiser's robust loss applies (QR sightings: yes, so that a
  // code posted at the wrong place is down-weighted).
  bool robust = true;
  std::string label;  // For reports ("qr i003 at 123.4 s").
};

struct PoseGraph2d {
  std::vector<PoseGraphNode> nodes;
  std::vector<PoseGraphEdge> edges;
  std::vector<PoseGraphPrior> priors;

  // The index of the node with this id in `nodes`, or -1. Linear; callers
  // that look up many ids build their own map (the optimiser does).
  int64_t IndexOf(int64_t id) const;
};

// Checks what the optimisers rely on: unique node ids, every edge and prior
// naming existing nodes, no self-loop, finite values, symmetric positive
// semi-definite information with positive diagonal, fractions in [0, 1].
// InvalidArgument naming the element ("edges[12] (3 -> 3): self-loop").
Status ValidatePoseGraph(const PoseGraph2d& graph);
// The information-matrix part of it; `where` becomes the error's context.
Status ValidateInformationMatrix(const Eigen::Matrix3d& information,
                                 const std::string& where);

// The objective a solve minimises.
enum class PoseGraphObjective {
  // 1/2 sum e^T Omega e over edges and priors with the errors above (the
  // chi2 halved, Ceres's cost); the maximum-likelihood objective for
  // Gaussian noise with the files' full information matrices. The issue's
  // reference optima (intel 22.209, manhattan 1766.73) are of this one.
  kChi2,
  // The same with g2o's EdgeSE2 / EdgeSE2Prior error vectors (g2o's own
  // chi2, halved): intel 22.502, manhattan 1774.52 at their optima.
  kG2oEdgeSe2,
  // SE-Sync's objective (Rosen et al., IJRR 2019, problem (P)), with the
  // parameters SE-Sync derives from a g2o edge (SESync_utils.cpp
  // read_g2o_file): kappa = Omega(2, 2), tau = 2 / trace(Omega_tt^-1):
  //   sum kappa ||R_to - R_from R_ij||_F^2
  //       + tau ||t_to - t_from - R_from t_ij||^2
  // (no 1/2; the published optima f* are of this sum). Priors enter as edges
  // from a fixed world node.
  kSeSync,
};
// "chi2" (also "g2o", the name for the default), "g2o-edgese2",
// "sesync".
StatusOr<PoseGraphObjective> ParsePoseGraphObjective(std::string_view text);
std::string_view PoseGraphObjectiveName(PoseGraphObjective objective);

// The objective's value at the graph's node poses (all edges and priors, no
// robust loss). Errors: as ValidatePoseGraph.
StatusOr<double> EvaluatePoseGraphCost(const PoseGraph2d& graph,
                                       PoseGraphObjective objective);

// The error vector of one edge / prior at the given poses: kChi2's (see
// above), or g2o's (kG2oEdgeSe2) when `g2o_convention`.
Eigen::Vector3d EdgeError(const PoseGraphEdge& edge,
                          const Rigid2d& world_T_from,
                          const Rigid2d& world_T_to,
                          bool g2o_convention = false);
Eigen::Vector3d PriorError(const PoseGraphPrior& prior,
                           const Rigid2d& world_T_a,
                           const Rigid2d& world_T_b,
                           bool g2o_convention = false);
// The prior's predicted body pose P at the given node poses.
Rigid2d PriorPrediction(const PoseGraphPrior& prior,
                        const Rigid2d& world_T_a,
                        const Rigid2d& world_T_b);

// Gives every node without a guess (has_guess false) an initial pose by
// chaining edges: first odometry (edges between consecutive ids, i -> i + 1
// or back, as Olson's M3500 and the g2o benchmarks are ordered), then any
// remaining edge breadth-first; a component without any guessed node starts
// at the identity at its lowest id. What "chained odometry" means for
// manhattan.g2o. Errors: as ValidatePoseGraph.
StatusOr<PoseGraph2d> InitialGuessFromOdometry(PoseGraph2d graph);

}  // namespace rfs::slam

#endif  // RFS_SLAM_POSE_GRAPH_POSE_GRAPH_H_
