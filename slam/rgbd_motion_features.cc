// The RGB-D motion from sparse features (Henry et al. 2010, section III-C):
// the matches lifted to 3D, RANSAC over 3-point samples with the SVD
// transform, then Gauss-Newton under the sensor noise model (each point
// uncertain along its ray by the depth noise, across it by the pixel
// noise) and the inliers again, until they settle.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "slam/internal/rgbd_motion.h"

namespace rfs::slam::internal {
namespace {

// Rounds of noise-model re-estimation and inlier recomputation after
// RANSAC; the set settles in two or three.
constexpr int kNoiseRefinementRounds = 4;

// The covariance of a back-projected keypoint p = z (x_n, y_n, 1): depth
// noise along (x_n, y_n, 1), pixel noise scaled by z / f across.
Eigen::Matrix3d PointCovariance(const Eigen::Vector3d& p,
                                const PinholeCamera& camera,
                                const SensorNoiseModel& noise) {
  const double z = std::max(p.z(), 1e-3);
  const Eigen::Vector3d ray = p / z;
  const double sz = DepthSigma(noise, z);
  const double sx = z * noise.pixel_noise_px / camera.fx;
  const double sy = z * noise.pixel_noise_px / camera.fy;
  Eigen::Matrix3d c = sz * sz * ray * ray.transpose();
  c(0, 0) += sx * sx;
  c(1, 1) += sy * sy;
  return c;
}

// Gauss-Newton on sum e_i^T (R S_s R^T + S_t)^-1 e_i, e_i = T s_i - t_i,
// from `start` (left perturbations; a few iterations from the SVD
// estimate).
Rigid3d RefineUnderNoise(const std::vector<FeaturePair>& pairs,
                         const Rigid3d& start) {
  Rigid3d t = start;
  for (int it = 0; it < 10; ++it) {
    const Eigen::Matrix3d r = t.rotation().toRotationMatrix();
    Matrix6d h = Matrix6d::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (const FeaturePair& p : pairs) {
      const Eigen::Vector3d moved = t * p.source;
      const Eigen::Matrix3d w =
          (r * p.source_covariance * r.transpose() + p.target_covariance)
              .inverse();
      Eigen::Matrix<double, 3, 6> j;
      j.leftCols<3>() = Eigen::Matrix3d::Identity();
      j.rightCols<3>() = -Skew(moved);
      h += j.transpose() * w * j;
      g += j.transpose() * w * (moved - p.target);
    }
    const Eigen::Matrix<double, 6, 1> step = -h.ldlt().solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d w = step.tail<3>();
    const double angle = w.norm();
    const Eigen::Quaterniond q =
        angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                  : Eigen::Quaterniond::Identity();
    t = Rigid3d(step.head<3>(), q) * t;
    if (step.head<3>().norm() < 1e-7 && angle < 1e-8) break;
  }
  return t;
}

// The matched 3D points (src in the current frame, dst in the reference)
// and their noise-model covariances, for the pairs `inliers`.
struct MatchedPoints {
  std::vector<Eigen::Vector3d> src, dst;
  const PinholeCamera* ref_camera = nullptr;
  const PinholeCamera* cur_camera = nullptr;
  const SensorNoiseModel* noise = nullptr;

  std::vector<FeaturePair> Pairs(const std::vector<int>& inliers) const {
    std::vector<FeaturePair> pairs;
    for (int i : inliers) {
      pairs.push_back({src[i],
                       dst[i],
                       PointCovariance(src[i], *cur_camera, *noise),
                       PointCovariance(dst[i], *ref_camera, *noise)});
    }
    return pairs;
  }
};

// From RANSAC's transform and inliers: re-estimation under the noise model,
// then the inliers again, until they settle; the final inlier pairs.
std::pair<Rigid3d, std::vector<int>> RefineInliers(
    const MatchedPoints& m,
    const RansacResult& ransac,
    const RansacOptions& options) {
  Rigid3d t = ransac.target_T_source;
  std::vector<int> inliers = ransac.inliers;
  for (int round = 0; round < kNoiseRefinementRounds; ++round) {
    t = RefineUnderNoise(m.Pairs(inliers), t);
    std::vector<int> again;
    for (int i = 0; i < static_cast<int>(m.src.size()); ++i) {
      const double z = std::max(m.src[i].z(), m.dst[i].z());
      const double th =
          options.inlier_threshold_m + options.inlier_threshold_per_m2 * z * z;
      if ((t * m.src[i] - m.dst[i]).squaredNorm() < th * th) again.push_back(i);
    }
    if (static_cast<int>(again.size()) < options.min_inliers) break;
    const bool same = again == inliers;
    inliers = std::move(again);
    if (same) break;
  }
  return {t, std::move(inliers)};
}

}  // namespace

StatusOr<FeatureMotion> MotionFromFeatures(const FrameFeatures& reference,
                                           const PinholeCamera& ref_camera,
                                           const FrameFeatures& current,
                                           const PinholeCamera& cur_camera,
                                           const MotionOptions& options,
                                           uint64_t seed,
                                           MotionEstimate& est) {
  FeatureMotion fm;
  const int need = options.ransac.min_inliers;
  if (est.reference_features < need || est.current_features < need) {
    fm.failure = MotionFailure::kTooFewFeatures;
    fm.detail = std::to_string(est.reference_features) + " and " +
                std::to_string(est.current_features) +
                " features with depth (need " + std::to_string(need) + ")";
    return fm;
  }
  const auto match_start = Clock::now();
  RFS_ASSIGN_OR_RETURN(std::vector<Match> matches,
                       MatchFeatures(reference, current, options.matching));
  est.match_ms = MsSince(match_start);
  est.matches = static_cast<int>(matches.size());
  if (est.matches < need) {
    fm.failure = MotionFailure::kTooFewMatches;
    fm.detail = std::to_string(est.matches) +
                " matches pass the ratio and mutual tests (need " +
                std::to_string(need) + ")";
    return fm;
  }
  MatchedPoints m;
  m.ref_camera = &ref_camera;
  m.cur_camera = &cur_camera;
  m.noise = &options.noise;
  for (const Match& match : matches) {
    m.src.push_back(current.keypoints[match.current].point_m.cast<double>());
    m.dst.push_back(
        reference.keypoints[match.reference].point_m.cast<double>());
  }
  const auto ransac_start = Clock::now();
  auto ransac = RansacRigidTransform(m.src, m.dst, options.ransac, seed);
  est.ransac_ms = MsSince(ransac_start);
  if (!ransac.ok()) {
    if (ransac.status().code() != StatusCode::kFailedPrecondition)
      return ransac.status();
    fm.failure = MotionFailure::kTooFewInliers;
    fm.detail = ransac.status().message();
    return fm;
  }
  fm.ok = true;
  est.ransac_iterations = ransac->iterations;
  auto [t, inliers] = RefineInliers(m, *ransac, options.ransac);
  fm.pairs = m.Pairs(inliers);
  double sum_sq = 0;
  for (int i : inliers) sum_sq += (t * m.src[i] - m.dst[i]).squaredNorm();
  fm.estimate = t;
  est.ransac_inliers = static_cast<int>(inliers.size());
  est.feature_rms_m = std::sqrt(sum_sq / static_cast<double>(inliers.size()));
  return fm;
}

}  // namespace rfs::slam::internal
