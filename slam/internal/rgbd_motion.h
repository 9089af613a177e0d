#ifndef RFS_SLAM_INTERNAL_RGBD_MOTION_H_
#define RFS_SLAM_INTERNAL_RGBD_MOTION_H_

// What the RGB-D odometry's files share (slam/rgbd_odometry.cc, the
// options and the motion's steps; rgbd_features.cc, extraction and
// matching; rgbd_ransac.cc, the closed form and RANSAC;
// rgbd_motion_features.cc, the motion from the feature matches;
// rgbd_motion_icp.cc, its ICP refinement). Private to slam/.

#include <Eigen/Core>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "slam/internal/pcl_backend.h"
#include "slam/rgbd_odometry.h"

namespace rfs::slam::internal {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Clock = std::chrono::steady_clock;

inline constexpr int kSiftDescriptorFloats = 128;
inline constexpr int kOrbDescriptorBytes = 32;

inline double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start)
      .count();
}

inline bool Finite(double v) { return std::isfinite(v); }

inline double RadToDeg(double r) { return r * 180.0 / std::numbers::pi; }

inline Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// ------------------------------------------------- matching (features.cc)

struct Match {
  int reference = 0;
  int current = 0;
};

// Brute-force distances (every current descriptor against every reference
// one, one OpenCV batchDistance), then Lowe's ratio test on each current
// row and, optionally, mutual consistency against each reference column.
// Errors: Internal for an OpenCV exception.
StatusOr<std::vector<Match>> MatchFeatures(const FrameFeatures& reference,
                                           const FrameFeatures& current,
                                           const MatchingOptions& options);

// --------------------------------------- motion from features (motion_*)

// The feature step's outcome: the estimate and its inlier pairs (with
// their noise-model covariances) when `ok`, else why not.
struct FeatureMotion {
  bool ok = false;
  MotionFailure failure = MotionFailure::kNone;
  std::string detail;
  Rigid3d estimate;
  std::vector<FeaturePair> pairs;
};

// Matches, RANSAC, then re-estimation under the sensor noise model until
// the inliers settle. Fills `est`'s feature counts, timings and RMS. A pair
// that cannot be matched is not an error (FeatureMotion says why); errors:
// Internal for an OpenCV exception, RANSAC's other than too few inliers.
StatusOr<FeatureMotion> MotionFromFeatures(const FrameFeatures& reference,
                                           const PinholeCamera& ref_camera,
                                           const FrameFeatures& current,
                                           const PinholeCamera& cur_camera,
                                           const MotionOptions& options,
                                           uint64_t seed,
                                           MotionEstimate& est);

// The feature term's information at `t` (sum J^T W J under the pairs'
// covariances), deflated by the residuals' variance factor when the
// residuals are larger than the model says.
Matrix6d FeatureInformation(const std::vector<FeaturePair>& pairs,
                            const Rigid3d& t);
// The dense term's information, deflated the same way.
Matrix6d DenseInformation(const DenseFit& fit);
// Pseudo-inverse of an information matrix: directions with (numerically)
// no information get a variance of 1e6.
Matrix6d CovarianceOf(const Matrix6d& information);

// The ICP step's outcome: the motion and its information, or (`failed`) why
// there is none.
struct IcpMotion {
  Rigid3d result;
  Matrix6d information = Matrix6d::Zero();
  bool failed = false;
  MotionFailure failure = MotionFailure::kNone;
  std::string detail;
};

// ICP from the feature estimate, kept when it passes its checks (else the
// feature estimate stands). Fills `est`'s ICP fields (but icp_ms) and
// source.
StatusOr<IcpMotion> RefineWithIcp(const std::vector<Eigen::Vector3f>& source,
                                  const IcpCloud& reference,
                                  const FeatureMotion& features,
                                  const MotionOptions& options,
                                  MotionEstimate& est);

// ICP alone from `prior` (the features failed or are off), with the
// stricter checks, since nothing else vouches for it. Fills `est`'s ICP
// fields (but icp_ms) and, when it is kept, source.
StatusOr<IcpMotion> IcpFromPrior(const std::vector<Eigen::Vector3f>& source,
                                 const IcpCloud& reference,
                                 const Rigid3d& prior,
                                 const FeatureMotion& features,
                                 const MotionOptions& options,
                                 MotionEstimate& est);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_RGBD_MOTION_H_
