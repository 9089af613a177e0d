#include "slam/pose_graph/qr_registration.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "core/angle.h"

namespace rfs::slam {
namespace {

bool Finite(const Rigid2d& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) &&
         std::isfinite(p.theta());
}

// The trajectory's pose at t, interpolated between the samples around it
// (t within the span).
Rigid2d PoseAt(const std::vector<OdometryPose>& poses, Time t) {
  auto it = std::lower_bound(
      poses.begin(), poses.end(), t, [](const OdometryPose& p, Time q) {
        return p.t < q;
      });
  if (it == poses.begin()) return poses.front().odom_T_base;
  if (it == poses.end()) return poses.back().odom_T_base;
  if (it->t == t) return it->odom_T_base;
  const OdometryPose& b = *it;
  const OdometryPose& a = *(it - 1);
  const double f = static_cast<double>((t - a.t).ns()) /
                   static_cast<double>((b.t - a.t).ns());
  return Interpolate(a.odom_T_base, b.odom_T_base, f);
}

// Covariance of T_ab * T_bc from those of T_ab and T_bc, each as (x, y,
// theta) perturbations added in the frame of its start (the chi2 edge
// error's convention).
Eigen::Matrix3d ComposeCovariance(const Rigid2d& ab,
                                  const Eigen::Matrix3d& cov_ab,
                                  const Rigid2d& bc,
                                  const Eigen::Matrix3d& cov_bc) {
  const Eigen::Vector2d rt = ab.rotation_matrix() * bc.translation();
  Eigen::Matrix3d j1 = Eigen::Matrix3d::Identity();
  j1(0, 2) = -rt.y();
  j1(1, 2) = rt.x();
  Eigen::Matrix3d j2 = Eigen::Matrix3d::Identity();
  j2.topLeftCorner<2, 2>() = ab.rotation_matrix();
  return j1 * cov_ab * j1.transpose() + j2 * cov_bc * j2.transpose();
}

// A robust first guess of building_T_map from the observations: the
// rotation the most candidates agree with (least summed angular distance),
// then the per-coordinate median of the translations it implies.
Rigid2d AlignMapToBuilding(const std::vector<Rigid2d>& map_T_base,
                           const std::vector<Rigid2d>& building_T_base) {
  const size_t n = map_T_base.size();
  std::vector<double> theta(n);
  for (size_t i = 0; i < n; ++i) {
    theta[i] =
        NormalizeAngle(building_T_base[i].theta() - map_T_base[i].theta());
  }
  size_t best = 0;
  double best_cost = 1e300;
  for (size_t i = 0; i < n; ++i) {
    double cost = 0;
    for (size_t j = 0; j < n; ++j) {
      cost += std::abs(NormalizeAngle(theta[j] - theta[i]));
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = i;
    }
  }
  const Rigid2d rotation(0, 0, theta[best]);
  std::vector<double> xs(n), ys(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d t =
        building_T_base[i].translation() -
        rotation.rotation_matrix() * map_T_base[i].translation();
    xs[i] = t.x();
    ys[i] = t.y();
  }
  std::nth_element(xs.begin(), xs.begin() + n / 2, xs.end());
  std::nth_element(ys.begin(), ys.begin() + n / 2, ys.end());
  return Rigid2d(xs[n / 2], ys[n / 2], theta[best]);
}

Status CheckTrajectory(const std::vector<OdometryPose>& poses) {
  if (poses.size() < 2) {
    return InvalidArgumentError("a trajectory needs at least two poses, got " +
                                std::to_string(poses.size()));
  }
  for (size_t i = 0; i < poses.size(); ++i) {
    const std::string where = "map_T_base[" + std::to_string(i) + "]";
    if (!Finite(poses[i].odom_T_base)) {
      return InvalidArgumentError("pose is not finite", where);
    }
    if (i > 0 && !(poses[i].t > poses[i - 1].t)) {
      return InvalidArgumentError("time is not after the previous pose's",
                                  where);
    }
  }
  return Status::Ok();
}

// Indices of the poses that become nodes: the first, one whenever the run
// has moved, turned or waited enough since the last, and the last.
std::vector<size_t> SelectKeyframes(const std::vector<OdometryPose>& poses,
                                    const QrRegistrationOptions& options) {
  std::vector<size_t> keyframes{0};
  for (size_t i = 1; i < poses.size(); ++i) {
    const Rigid2d& last = poses[keyframes.back()].odom_T_base;
    const Rigid2d motion = last.inverse() * poses[i].odom_T_base;
    const double dt = (poses[i].t - poses[keyframes.back()].t).seconds();
    if (motion.translation().norm() >= options.keyframe_distance_m ||
        std::abs(motion.theta()) >= options.keyframe_angle_rad ||
        (options.keyframe_interval_s > 0 &&
         dt >= options.keyframe_interval_s) ||
        i + 1 == poses.size()) {
      keyframes.push_back(i);
    }
  }
  return keyframes;
}

// The edge from keyframe k (pose `from`) to k + 1 (pose `to`), with the
// motion model's covariance composed step by step.
PoseGraphEdge OdometryEdge(const std::vector<OdometryPose>& poses,
                           size_t from,
                           size_t to,
                           size_t k,
                           const QrRegistrationOptions& options) {
  const double st2 = options.translation_sigma_per_sqrt_m *
                     options.translation_sigma_per_sqrt_m;
  const double sh2 =
      options.heading_sigma_per_sqrt_m * options.heading_sigma_per_sqrt_m;
  const double sr2 =
      options.heading_sigma_per_sqrt_rad * options.heading_sigma_per_sqrt_rad;
  Rigid2d acc;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (size_t i = from + 1; i <= to; ++i) {
    const Rigid2d step =
        poses[i - 1].odom_T_base.inverse() * poses[i].odom_T_base;
    const double d = step.translation().norm();
    const Eigen::Matrix3d step_cov =
        Eigen::Vector3d(
            st2 * d, st2 * d, sh2 * d + sr2 * std::abs(step.theta()))
            .asDiagonal();
    cov = ComposeCovariance(acc, cov, step, step_cov);
    acc = acc * step;
  }
  cov += Eigen::Vector3d(
             options.min_translation_sigma_m * options.min_translation_sigma_m,
             options.min_translation_sigma_m * options.min_translation_sigma_m,
             options.min_heading_sigma_rad * options.min_heading_sigma_rad)
             .asDiagonal();
  const Eigen::Matrix3d information = cov.inverse();
  return {static_cast<int64_t>(k),
          static_cast<int64_t>(k + 1),
          acc,
          0.5 * (information + information.transpose())};
}

Status CheckObservation(const QrAbsoluteObservation& o,
                        const std::string& where) {
  if (!Finite(o.building_T_base) || !o.covariance.allFinite()) {
    return InvalidArgumentError("pose or covariance is not finite", where);
  }
  const Eigen::LLT<Eigen::Matrix3d> llt(o.covariance);
  if (llt.info() != Eigen::Success ||
      (o.covariance - o.covariance.transpose()).cwiseAbs().maxCoeff() >
          1e-9 * o.covariance.cwiseAbs().maxCoeff()) {
    return InvalidArgumentError("covariance is not symmetric positive definite",
                                where);
  }
  return Status::Ok();
}

// Why a valid sighting is left out of the graph; empty when it is used.
std::string WhyNotUsed(const QrAbsoluteObservation& o,
                       const std::vector<OdometryPose>& poses,
                       const QrRegistrationOptions& options) {
  if (o.t < poses.front().t || o.t > poses.back().t) {
    return "outside the trajectory's time span";
  }
  if (o.distance_m > options.max_sighting_distance_m) {
    return "seen from farther than max_sighting_distance_m";
  }
  if (options.drop_inconsistent && !o.consistent) {
    return "depth and PnP disagreed";
  }
  return {};
}

// A sighting's prior on the keyframes around its time, which carry the
// run's pose at that time.
PoseGraphPrior SightingPrior(const QrAbsoluteObservation& o,
                             const std::vector<OdometryPose>& poses,
                             const std::vector<Time>& keyframe_times,
                             const PoseGraph2d& graph) {
  const size_t b = static_cast<size_t>(
      std::upper_bound(keyframe_times.begin(), keyframe_times.end(), o.t) -
      keyframe_times.begin());
  const size_t kb = std::min(b, keyframe_times.size() - 1);
  const size_t ka = b == 0 ? 0 : std::min(b - 1, keyframe_times.size() - 1);
  const Rigid2d map_T_obs = PoseAt(poses, o.t);
  PoseGraphPrior prior;
  prior.node_a = static_cast<int64_t>(ka);
  prior.node_b = static_cast<int64_t>(kb);
  prior.a_T_observation = graph.nodes[ka].world_T_node.inverse() * map_T_obs;
  prior.b_T_observation = graph.nodes[kb].world_T_node.inverse() * map_T_obs;
  prior.fraction =
      ka == kb ? 0.0
               : static_cast<double>((o.t - keyframe_times[ka]).ns()) /
                     static_cast<double>(
                         (keyframe_times[kb] - keyframe_times[ka]).ns());
  prior.world_T_observation = o.building_T_base;
  prior.information = o.covariance.inverse();
  prior.information = 0.5 * (prior.information + prior.information.transpose());
  prior.robust = true;
  char label[64];
  std::snprintf(label,
                sizeof(label),
                "qr i%03d at %.3f s",
                o.landmark_id.value(),
                (o.t - poses.front().t).seconds());
  prior.label = label;
  return prior;
}

StatusOr<PoseGraphPrior> StartPrior(const KnownStart& start) {
  if (!Finite(start.building_T_base) || !start.covariance.allFinite() ||
      Eigen::LLT<Eigen::Matrix3d>(start.covariance).info() != Eigen::Success) {
    return InvalidArgumentError(
        "pose or covariance is not finite and positive definite", "start");
  }
  PoseGraphPrior prior;
  prior.node_a = prior.node_b = 0;  // The first pose is the first keyframe.
  prior.world_T_observation = start.building_T_base;
  prior.information = start.covariance.inverse();
  prior.information = 0.5 * (prior.information + prior.information.transpose());
  prior.robust = false;
  prior.label = "start";
  return prior;
}

// What one round of outlier rejection keeps of a solved graph.
struct RejectionRound {
  PoseGraph2d kept;                  // Without the rejected priors.
  std::vector<size_t> kept_reports;  // The report of each kept sighting.
  int rejected = 0;
};

// Marks the sightings the robust loss gave less than `reject_weight_below`
// as rejected in their reports (report_of[k]: prior k's report).
RejectionRound RejectOutliers(const PoseGraphResult& solved,
                              const std::vector<size_t>& report_of,
                              double reject_weight_below,
                              std::vector<QrFactorReport>& factors) {
  RejectionRound round;
  round.kept = solved.graph;
  round.kept.priors.clear();
  for (size_t k = 0; k < report_of.size(); ++k) {
    QrFactorReport& r = factors[report_of[k]];
    if (solved.graph.priors[k].robust &&
        solved.prior_weight[k] < reject_weight_below) {
      char why[96];
      std::snprintf(why,
                    sizeof(why),
                    "rejected as an outlier (robust weight %.3g, whitened "
                    "error %.3g)",
                    solved.prior_weight[k],
                    solved.prior_whitened_error[k]);
      r.used = false;
      r.rejected = true;
      r.why_not = why;
      r.whitened_error = solved.prior_whitened_error[k];
      r.weight = solved.prior_weight[k];
      ++round.rejected;
    } else {
      round.kept.priors.push_back(solved.graph.priors[k]);
      round.kept_reports.push_back(report_of[k]);
    }
  }
  // The start's prior, after the sightings'.
  for (size_t k = report_of.size(); k < solved.graph.priors.size(); ++k) {
    round.kept.priors.push_back(solved.graph.priors[k]);
  }
  return round;
}

// Every pose, carried by the solved keyframes around it as the priors are.
std::vector<OdometryPose> CarryPoses(const std::vector<OdometryPose>& poses,
                                     const std::vector<size_t>& kf,
                                     const PoseGraph2d& solved) {
  std::vector<OdometryPose> building_T_base;
  building_T_base.reserve(poses.size());
  size_t k = 0;
  for (size_t i = 0; i < poses.size(); ++i) {
    while (k + 1 < kf.size() && kf[k + 1] <= i) ++k;
    const size_t kb = std::min(k + 1, kf.size() - 1);
    const Rigid2d& map_a = poses[kf[k]].odom_T_base;
    const Rigid2d& map_b = poses[kf[kb]].odom_T_base;
    PoseGraphPrior carry;
    carry.node_a = static_cast<int64_t>(k);
    carry.node_b = static_cast<int64_t>(kb);
    carry.a_T_observation = map_a.inverse() * poses[i].odom_T_base;
    carry.b_T_observation = map_b.inverse() * poses[i].odom_T_base;
    carry.fraction =
        kb == k
            ? 0.0
            : static_cast<double>((poses[i].t - poses[kf[k]].t).ns()) /
                  static_cast<double>((poses[kf[kb]].t - poses[kf[k]].t).ns());
    building_T_base.push_back({poses[i].t,
                               PriorPrediction(carry,
                                               solved.nodes[k].world_T_node,
                                               solved.nodes[kb].world_T_node)});
  }
  return building_T_base;
}

// The rigid least-squares fit of `from`'s positions onto `to`'s (2D
// Procrustes without scale: the rotation angle is atan2 of the summed cross
// and dot products of the centred positions).
Rigid2d FitRigid(const std::vector<OdometryPose>& from,
                 const std::vector<OdometryPose>& to) {
  Eigen::Vector2d mean_from = Eigen::Vector2d::Zero();
  Eigen::Vector2d mean_to = Eigen::Vector2d::Zero();
  for (size_t i = 0; i < from.size(); ++i) {
    mean_from += from[i].odom_T_base.translation();
    mean_to += to[i].odom_T_base.translation();
  }
  mean_from /= static_cast<double>(from.size());
  mean_to /= static_cast<double>(from.size());
  double cross = 0, dot = 0;
  for (size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2d a = from[i].odom_T_base.translation() - mean_from;
    const Eigen::Vector2d b = to[i].odom_T_base.translation() - mean_to;
    cross += a.x() * b.y() - a.y() * b.x();
    dot += a.dot(b);
  }
  const Rigid2d rotation(0, 0, std::atan2(cross, dot));
  return Rigid2d(mean_to - rotation.rotation_matrix() * mean_from,
                 rotation.theta());
}

}  // namespace

std::string QrRegistration::Summary() const {
  char buf[160];
  std::snprintf(buf,
                sizeof(buf),
                "registered %zu poses (%zu keyframes) with %d of %zu sightings "
                "of %d landmarks (%d rejected); ",
                building_T_base.size(),
                keyframes.size(),
                sightings_used,
                factors.size(),
                landmarks_used,
                sightings_rejected);
  return buf + summary.Summary();
}

StatusOr<RunPoseGraph> BuildRunPoseGraph(
    const std::vector<OdometryPose>& poses,
    const std::vector<QrAbsoluteObservation>& observations,
    const QrRegistrationOptions& options,
    const std::optional<KnownStart>& start) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(CheckTrajectory(poses));

  RunPoseGraph out;
  out.keyframes = SelectKeyframes(poses, options);
  PoseGraph2d& graph = out.graph;
  for (size_t k = 0; k < out.keyframes.size(); ++k) {
    graph.nodes.push_back({static_cast<int64_t>(k),
                           poses[out.keyframes[k]].odom_T_base,
                           false,
                           true});
  }
  for (size_t k = 0; k + 1 < out.keyframes.size(); ++k) {
    graph.edges.push_back(OdometryEdge(
        poses, out.keyframes[k], out.keyframes[k + 1], k, options));
  }

  // Sightings between the keyframes around their time.
  std::vector<Time> keyframe_times;
  for (const size_t i : out.keyframes) keyframe_times.push_back(poses[i].t);
  std::vector<Rigid2d> aligned_map, aligned_building;
  for (size_t j = 0; j < observations.size(); ++j) {
    const QrAbsoluteObservation& o = observations[j];
    QrFactorReport report;
    report.observation = j;
    RFS_RETURN_IF_ERROR(
        CheckObservation(o, "observations[" + std::to_string(j) + "]"));
    report.why_not = WhyNotUsed(o, poses, options);
    if (!report.why_not.empty()) {
      out.reports.push_back(report);
      continue;
    }
    const PoseGraphPrior prior = SightingPrior(o, poses, keyframe_times, graph);
    graph.priors.push_back(prior);
    aligned_map.push_back(PoseAt(poses, o.t));
    aligned_building.push_back(o.building_T_base);
    report.used = true;
    out.reports.push_back(report);
  }
  if (start) {
    RFS_ASSIGN_OR_RETURN(const PoseGraphPrior prior, StartPrior(*start));
    graph.priors.push_back(prior);
    aligned_map.push_back(poses.front().odom_T_base);
    aligned_building.push_back(start->building_T_base);
  }
  // The initial guess in the building frame (the chordal start does not
  // need it, a given start does).
  if (!aligned_map.empty()) {
    const Rigid2d building_T_map =
        AlignMapToBuilding(aligned_map, aligned_building);
    for (PoseGraphNode& n : graph.nodes) {
      n.world_T_node = building_T_map * n.world_T_node;
    }
  }
  return out;
}

StatusOr<QrRegistration> RegisterTrajectoryWithQr(
    const std::vector<OdometryPose>& poses,
    const std::vector<QrAbsoluteObservation>& observations,
    const QrRegistrationOptions& options,
    const std::optional<KnownStart>& start) {
  RFS_ASSIGN_OR_RETURN(RunPoseGraph run,
                       BuildRunPoseGraph(poses, observations, options, start));
  if (std::none_of(run.reports.begin(),
                   run.reports.end(),
                   [](const QrFactorReport& r) { return r.used; })) {
    return FailedPreconditionError(
        "none of the " + std::to_string(observations.size()) +
        " QR observations is usable: nothing ties the run to the building");
  }
  RFS_ASSIGN_OR_RETURN(PoseGraphResult solved,
                       OptimizePoseGraph(run.graph, options.solver));

  QrRegistration out;
  out.keyframes = run.keyframes;
  out.factors = std::move(run.reports);
  // Which report each prior came from.
  std::vector<size_t> report_of;
  for (size_t i = 0; i < out.factors.size(); ++i) {
    if (out.factors[i].used) report_of.push_back(i);
  }
  // Outliers: remove what the robust loss rejected and solve again from
  // there, until nothing more is rejected (a factor that survived the first
  // round can stand out once its fellows are gone).
  for (int round = 0; options.reject_weight_below > 0 && round < 8; ++round) {
    RejectionRound rejection = RejectOutliers(
        solved, report_of, options.reject_weight_below, out.factors);
    if (rejection.rejected == 0) break;
    out.sightings_rejected += rejection.rejected;
    if (rejection.kept_reports.empty()) {
      return FailedPreconditionError(
          "every QR sighting was rejected as an outlier: the codes disagree "
          "with each other and with the run's motion");
    }
    PoseGraphOptions again = options.solver;
    again.initialization = PoseGraphInitialization::kGiven;
    const int iterations = solved.summary.iterations;
    RFS_ASSIGN_OR_RETURN(solved, OptimizePoseGraph(rejection.kept, again));
    solved.summary.iterations += iterations;
    report_of = std::move(rejection.kept_reports);
  }
  out.summary = solved.summary;
  std::set<int> ids;
  for (size_t k = 0; k < report_of.size(); ++k) {
    QrFactorReport& r = out.factors[report_of[k]];
    r.whitened_error = solved.prior_whitened_error[k];
    r.weight = solved.prior_weight[k];
    ++out.sightings_used;
    ids.insert(observations[r.observation].landmark_id.value());
  }
  out.landmarks_used = static_cast<int>(ids.size());
  out.building_T_base = CarryPoses(poses, run.keyframes, solved.graph);
  out.building_T_map = FitRigid(poses, out.building_T_base);
  out.graph = std::move(solved.graph);
  return out;
}

}  // namespace rfs::slam
