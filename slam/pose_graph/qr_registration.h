#ifndef RFS_SLAM_POSE_GRAPH_QR_REGISTRATION_H_
#define RFS_SLAM_POSE_GRAPH_QR_REGISTRATION_H_

#include <Eigen/Core>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/pose_graph/optimizer.h"
#include "slam/pose_graph/pose_graph.h"
#include "slam/qr_pose.h"

namespace rfs::slam {

// Registers a run's trajectory to the building with QR sightings (paper
// section III-E and its Fig. 3c/d; the `*+qr` variants): keyframes of the
// trajectory become nodes, the trajectory's motion between them relative
// edges with a covariance, and every sighting an absolute factor
// interpolated between the two keyframes around its time; the pose graph is
// solved with a robust loss on the sightings, and every pose of the run is
// carried along with its keyframes.

struct QrRegistrationOptions {
  // A new keyframe when the run has moved this far or turned this much since
  // the last one (Cartographer's motion filter; the 0.5 m / 10 deg).
  // Lowering them gives more nodes (finer correction, slower solve).
  double keyframe_distance_m = 0.5;
  double keyframe_angle_rad = 10.0 * std::numbers::pi / 180.0;
  // And at least every this many seconds, so that a sighting during a long
  // stop still falls between nearby nodes. 0 disables.
  double keyframe_interval_s = 10.0;

  // The run's motion noise when the trajectory carries no covariance: per
  // step of length d turning by dtheta, sigma_xy^2 = s_t^2 d and
  // sigma_theta^2 = s_h^2 d + s_r^2 |dtheta|, plus floors per edge (a
  // stationary stretch would otherwise be infinitely certain). Raising them
  // lets the sightings bend the run more. The defaults suit wheel odometry
  // with bearing correction (the simulator's base drifts 0.0065 rad/m and
  // jitters 2 % per turn); SLAM runs (dpslam) drift less.
  double translation_sigma_per_sqrt_m = 0.03;
  double heading_sigma_per_sqrt_m = 0.02;
  double heading_sigma_per_sqrt_rad = 0.03;
  double min_translation_sigma_m = 0.005;
  double min_heading_sigma_rad = 0.002;

  // Sightings farther than this, or whose depth and PnP disagreed, are not
  // used (their pose is too uncertain or suspect).
  double max_sighting_distance_m = 4.0;
  bool drop_inconsistent = true;

  // The solve: chordal initialisation, Levenberg-Marquardt, and a robust
  // loss on the sightings (Cauchy, 2 whitened units: a code posted at the
  // wrong place weighs little once the other codes and the run's own motion
  // disagree with it).
  PoseGraphOptions solver;
  // Sightings the robust loss weighs below this after the solve are removed
  // and the graph solved again from there: a down-weighted factor still
  // pulls (Cauchy's force decays only as 1 / error), enough to bend the
  // stretch of a run that nothing else holds (before the first or after the
  // last good sighting). 0 keeps every factor.
  double reject_weight_below = 0.1;

  // Every option, the solver's by their own names (qr_registration_options.cc).
  static const OptionSchema<QrRegistrationOptions>& Schema();
  // InvalidArgument naming the field
  // ("QrRegistrationOptions.keyframe_distance_m", "solver:
  // PoseGraphOptions.max_iterations").
  Status Validate() const;
};

// Where the run started in the building, when that is known (the robot left
// its dock, or the operator gave its pose, as nav2's "initial pose"): a prior
// on the first keyframe beside the sightings, outside the robust loss. It
// holds the stretch before the first code is read, which the sightings can
// only reach through the run's own motion.
struct KnownStart {
  Rigid2d building_T_base;
  // (x, y, theta) in the building frame; by default the manifest's
  // start_pose defaults, 5 cm and 1 deg.
  Eigen::Matrix3d covariance =
      Eigen::Vector3d(0.05 * 0.05,
                      0.05 * 0.05,
                      (std::numbers::pi / 180) * (std::numbers::pi / 180))
          .asDiagonal();
};

// What became of one observation.
struct QrFactorReport {
  size_t observation = 0;  // Index into the input.
  bool used = false;
  bool rejected = false;      // Used at first, then rejected as an outlier.
  std::string why_not;        // When not used.
  double whitened_error = 0;  // After the solve, sqrt(e^T Omega e).
  double weight = 1;          // The robust loss's rho' (1: fully trusted).
};

struct QrRegistration {
  // Every pose of the input, registered: building_T_base at its time.
  std::vector<OdometryPose> building_T_base;
  // The rigid transform that best maps the input's map frame onto the
  // registered poses (for drawing the map frame in the building).
  Rigid2d building_T_map;
  std::vector<size_t> keyframes;  // Indices into the input.
  PoseGraph2d graph;              // Optimised (nodes in the building frame).
  PoseGraphSummary summary;
  std::vector<QrFactorReport> factors;
  int sightings_used = 0;
  int sightings_rejected = 0;  // By the robust loss (reject_weight_below).
  int landmarks_used = 0;      // Distinct ids among the used sightings.

  // "registered 1801 poses (161 keyframes) with 58 of 62 sightings of 4
  // landmarks (2 rejected); ceres/chi2 ...".
  std::string Summary() const;
};

// The pose graph of a run and its sightings, before solving: nodes at the
// keyframes (poses in the map frame as the initial guess), edges between
// consecutive keyframes, priors from the usable observations. Exposed for
// exports (rfsurvey export graph) and tests. `reports` receives one entry per
// observation (used or why not); `keyframes` the node indices.
struct RunPoseGraph {
  PoseGraph2d graph;
  std::vector<size_t> keyframes;
  std::vector<QrFactorReport> reports;
};
// With `start`, its prior comes last in graph.priors (label "start").
// Errors: InvalidArgument for bad options, fewer than two poses, poses out
// of time order or not finite, an observation's or the start's covariance
// that is not positive definite.
StatusOr<RunPoseGraph> BuildRunPoseGraph(
    const std::vector<OdometryPose>& map_T_base,
    const std::vector<QrAbsoluteObservation>& observations,
    const QrRegistrationOptions& options = {},
    const std::optional<KnownStart>& start = std::nullopt);

// Registers the run. Errors: as BuildRunPoseGraph; FailedPrecondition when no
// sighting is usable (a known start alone is no QR registration); what
// OptimizePoseGraph returns.
StatusOr<QrRegistration> RegisterTrajectoryWithQr(
    const std::vector<OdometryPose>& map_T_base,
    const std::vector<QrAbsoluteObservation>& observations,
    const QrRegistrationOptions& options = {},
    const std::optional<KnownStart>& start = std::nullopt);

}  // namespace rfs::slam

#endif  // RFS_SLAM_POSE_GRAPH_QR_REGISTRATION_H_
