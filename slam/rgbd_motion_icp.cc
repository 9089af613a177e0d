// The RGB-D motion's ICP step (Henry et al.'s RGBD-ICP, or PCL's
// point-to-plane ICP or GICP): from the feature estimate, kept only when it
// converged, overlaps, fits the depth noise, stays near the features and
// still agrees with their inliers; or alone from the prior, with stricter
// checks. And the information of the result.
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <utility>

#include "slam/internal/rgbd_motion.h"

namespace rfs::slam::internal {
namespace {

// A RANSAC inlier "agrees" with the ICP result when its residual is within
// this many times its inlier threshold: the two estimates legitimately
// differ by a few millimetres (features carry the colour image's timing and
// keypoint noise, ICP the depth image's), while a diverged ICP moves them
// by centimetres.
constexpr double kAgreementFactor = 3.0;

// Translation and rotation angle of a ^-1 b.
std::pair<double, double> Difference(const Rigid3d& a, const Rigid3d& b) {
  const Rigid3d d = a.inverse() * b;
  return {d.translation().norm(), d.angle_rad()};
}

// The point-to-plane RMS in units of the depth noise.
double NormalizedRms(const DenseFit& fit) {
  return fit.correspondences > 0 ? std::sqrt(fit.chi2 / fit.correspondences)
                                 : 0.0;
}

void FillIcp(const IcpRun& run, MotionEstimate& est) {
  est.icp_iterations = run.iterations;
  est.icp_converged = run.converged;
  est.icp_source_points = run.fit.source_points;
  est.icp_correspondences = run.fit.correspondences;
  est.icp_overlap = run.fit.overlap;
  est.icp_rms_m = run.fit.rms_m;
  est.geometric_constraint = run.fit.constraint;
}

// The share of the feature inliers whose residual under `t` is within
// kAgreementFactor times their inlier threshold.
double FeatureAgreement(const std::vector<FeaturePair>& pairs,
                        const Rigid3d& t,
                        const RansacOptions& ransac) {
  int agreeing = 0;
  for (int k = 0; k < static_cast<int>(pairs.size()); ++k) {
    const FeaturePair& p = pairs[k];
    const double z = std::max(p.source.z(), p.target.z());
    const double th =
        kAgreementFactor *
        (ransac.inlier_threshold_m + ransac.inlier_threshold_per_m2 * z * z);
    if ((t * p.source - p.target).squaredNorm() < th * th) ++agreeing;
  }
  return static_cast<double>(agreeing) / static_cast<double>(pairs.size());
}

// Why an ICP run is not kept ("" when it is): it did not converge, overlaps
// less than `min_overlap`, fits worse than max_normalized_rms, or moved its
// start by more than `max_translation_m` or `max_rotation_rad` (`moved`
// words that from the distance, m, and angle, deg).
template <typename Moved>
std::string WhyRejected(const IcpRun& run,
                        double dt,
                        double dr,
                        double min_overlap,
                        double max_translation_m,
                        double max_rotation_rad,
                        const IcpOptions& icp,
                        const Moved& moved) {
  std::string why;
  if (!run.converged)
    why = "did not converge (" + run.stop_reason + ")";
  else if (run.fit.overlap < min_overlap)
    why = "overlap " + std::to_string(run.fit.overlap) + " < " +
          std::to_string(min_overlap);
  else if (NormalizedRms(run.fit) > icp.max_normalized_rms)
    why = "normalised rms " + std::to_string(NormalizedRms(run.fit)) + " > " +
          std::to_string(icp.max_normalized_rms);
  else if (dt > max_translation_m || dr > max_rotation_rad)
    why = moved(std::to_string(dt), std::to_string(RadToDeg(dr)));
  return why;
}

// The ICP run from the feature estimate, or nullopt when the geometry is
// too weak to run it (the PCL methods have only the dense term: there they
// would slide) or to trust its objective; sets est.icp_detail then.
StatusOr<std::optional<IcpRun>> RunUnlessDegenerate(
    const std::vector<Eigen::Vector3f>& source,
    const IcpCloud& reference,
    const FeatureMotion& features,
    const MotionOptions& options,
    MotionEstimate& est) {
  const IcpOptions& icp = options.icp;
  char detail[256];
  if (icp.method != IcpMethod::kRgbdIcp) {
    const DenseFit before = EvaluateDenseFit(source,
                                             reference,
                                             features.estimate,
                                             icp.max_correspondence_distance_m,
                                             options.noise);
    est.geometric_constraint = before.constraint;
    if (before.constraint < icp.min_constraint_ratio) {
      std::snprintf(detail,
                    sizeof(detail),
                    "geometry constraint %.4f < %.4f before ICP",
                    before.constraint,
                    icp.min_constraint_ratio);
      est.icp_detail = detail;
      return std::optional<IcpRun>();
    }
  }
  RFS_ASSIGN_OR_RETURN(IcpRun run,
                       RunIcp(source,
                              reference,
                              features.estimate,
                              features.pairs,
                              icp,
                              options.noise));
  FillIcp(run, est);
  if (run.objective_constraint < icp.min_constraint_ratio) {
    std::snprintf(detail,
                  sizeof(detail),
                  "objective constraint %.4f < %.4f",
                  run.objective_constraint,
                  icp.min_constraint_ratio);
    est.icp_detail = detail;
    return std::optional<IcpRun>();
  }
  return std::optional<IcpRun>(std::move(run));
}

}  // namespace

Matrix6d FeatureInformation(const std::vector<FeaturePair>& pairs,
                            const Rigid3d& t) {
  Matrix6d h = Matrix6d::Zero();
  if (pairs.empty()) return h;
  const Eigen::Matrix3d r = t.rotation().toRotationMatrix();
  double chi2 = 0;
  for (const FeaturePair& p : pairs) {
    const Eigen::Vector3d moved = t * p.source;
    const Eigen::Matrix3d w =
        (r * p.source_covariance * r.transpose() + p.target_covariance)
            .inverse();
    const Eigen::Vector3d e = moved - p.target;
    chi2 += e.dot(w * e);
    Eigen::Matrix<double, 3, 6> j;
    j.leftCols<3>() = Eigen::Matrix3d::Identity();
    j.rightCols<3>() = -Skew(moved);
    h += j.transpose() * w * j;
  }
  const double dof = std::max(1.0, 3.0 * pairs.size() - 6.0);
  return Matrix6d(h / std::max(1.0, chi2 / dof));
}

Matrix6d DenseInformation(const DenseFit& fit) {
  const double dof = std::max(1.0, fit.correspondences - 6.0);
  return Matrix6d(fit.information / std::max(1.0, fit.chi2 / dof));
}

Matrix6d CovarianceOf(const Matrix6d& information) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(information);
  const Eigen::Matrix<double, 6, 1> values = eig.eigenvalues();
  const double floor = std::max(values.maxCoeff(), 0.0) * 1e-12;
  Eigen::Matrix<double, 6, 1> inverse;
  for (int i = 0; i < 6; ++i)
    inverse(i) = values(i) > floor ? 1.0 / values(i) : 1e6;
  return eig.eigenvectors() * inverse.asDiagonal() *
         eig.eigenvectors().transpose();
}

StatusOr<IcpMotion> RefineWithIcp(const std::vector<Eigen::Vector3f>& source,
                                  const IcpCloud& reference,
                                  const FeatureMotion& features,
                                  const MotionOptions& options,
                                  MotionEstimate& est) {
  const IcpOptions& icp = options.icp;
  RFS_ASSIGN_OR_RETURN(
      std::optional<IcpRun> run,
      RunUnlessDegenerate(source, reference, features, options, est));
  IcpMotion m;
  if (!run) {
    est.icp = IcpOutcome::kRejectedDegenerate;
  } else {
    const auto [dt, dr] =
        Difference(features.estimate, run->reference_T_source);
    est.icp_correction_translation_m = dt;
    est.icp_correction_rotation_rad = dr;
    est.feature_agreement = FeatureAgreement(
        features.pairs, run->reference_T_source, options.ransac);
    std::string why = WhyRejected(
        *run,
        dt,
        dr,
        icp.min_overlap,
        icp.max_correction_translation_m,
        icp.max_correction_rotation_rad,
        icp,
        [](const std::string& m, const std::string& deg) {
          return "moved the feature estimate by " + m + " m, " + deg + " deg";
        });
    if (why.empty() && est.feature_agreement < icp.min_feature_agreement) {
      why = "only " + std::to_string(est.feature_agreement) +
            " of the feature inliers still agree";
    }
    if (why.empty()) {
      est.icp = IcpOutcome::kAccepted;
      m.result = run->reference_T_source;
      m.information = FeatureInformation(features.pairs, m.result) +
                      DenseInformation(run->fit);
    } else {
      est.icp = IcpOutcome::kRejectedDiverged;
      est.icp_detail = why;
    }
  }
  if (est.icp != IcpOutcome::kAccepted) {
    m.result = features.estimate;
    m.information = FeatureInformation(features.pairs, m.result);
  }
  est.source = est.icp == IcpOutcome::kAccepted ? MotionSource::kFeaturesAndIcp
                                                : MotionSource::kFeatures;
  return m;
}

StatusOr<IcpMotion> IcpFromPrior(const std::vector<Eigen::Vector3f>& source,
                                 const IcpCloud& reference,
                                 const Rigid3d& prior,
                                 const FeatureMotion& features,
                                 const MotionOptions& options,
                                 MotionEstimate& est) {
  const IcpOptions& icp = options.icp;
  RFS_ASSIGN_OR_RETURN(
      IcpRun run, RunIcp(source, reference, prior, {}, icp, options.noise));
  FillIcp(run, est);
  const auto [dt, dr] = Difference(prior, run.reference_T_source);
  est.icp_correction_translation_m = dt;
  est.icp_correction_rotation_rad = dr;
  const std::string features_said =
      options.use_features ? "features: " + features.detail + "; icp: "
                           : std::string("icp: ");
  IcpMotion m;
  if (run.fit.constraint < icp.min_constraint_ratio) {
    est.icp = IcpOutcome::kRejectedDegenerate;
    char detail[256];
    std::snprintf(detail,
                  sizeof(detail),
                  "geometry constraint %.4f < %.4f (a plane or a "
                  "corridor leaves the motion free)",
                  run.fit.constraint,
                  icp.min_constraint_ratio);
    m.failed = true;
    m.failure = MotionFailure::kDegenerateGeometry;
    m.detail = features_said + detail;
    return m;
  }
  const std::string why =
      WhyRejected(run,
                  dt,
                  dr,
                  options.icp_only_min_overlap,
                  options.icp_only_max_translation_m,
                  options.icp_only_max_rotation_rad,
                  icp,
                  [](const std::string& m, const std::string& deg) {
                    return "moved " + m + " m, " + deg + " deg from the prior";
                  });
  if (!why.empty()) {
    est.icp = IcpOutcome::kRejectedDiverged;
    est.icp_detail = why;
    m.failed = true;
    m.failure = MotionFailure::kIcpDiverged;
    m.detail = features_said + why;
    return m;
  }
  est.icp = IcpOutcome::kAccepted;
  est.source = MotionSource::kIcp;
  m.result = run.reference_T_source;
  m.information = DenseInformation(run.fit);
  return m;
}

}  // namespace rfs::slam::internal
