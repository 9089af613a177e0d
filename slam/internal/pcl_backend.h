#ifndef RFS_SLAM_INTERNAL_PCL_BACKEND_H_
#define RFS_SLAM_INTERNAL_PCL_BACKEND_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "slam/rgbd_frame.h"
#include "slam/rgbd_odometry.h"

// Everything of slam/ that touches PCL sits behind this header, in one
// translation unit (PCL's headers take seconds to parse and its templates
// most of the build; see TOOLCHAIN.md section 4). No PCL type appears here.
namespace rfs::slam::internal {

// The ICP clouds of one frame: a voxel-sampled cloud to move (source), and,
// once built, the reference side (the organised grid of points with
// normals; for the PCL methods also a voxel grid of them). Move-only.
class IcpCloud {
 public:
  // Lifts every `pixel_stride`-th pixel and reduces it with
  // pcl::UniformSampling. Errors: Internal for a PCL exception.
  static StatusOr<IcpCloud> FromFrame(const RgbdFrame& frame,
                                      const IcpOptions& options);
  IcpCloud(IcpCloud&&) noexcept;
  IcpCloud& operator=(IcpCloud&&) noexcept;
  ~IcpCloud();

  // The organised grid with normals and, for the PCL methods, the voxel
  // grid of points with normals they search. Needs the frame the cloud was
  // built from. Idempotent. Errors: FailedPrecondition when the frame's
  // images were released; Internal for a PCL exception.
  Status BuildReference(const RgbdFrame& frame, const IcpOptions& options);
  bool has_reference() const;

  // The voxel-sampled points (camera frame).
  const std::vector<Eigen::Vector3f>& points() const;
  // Evenly thinned to at most max_points (every k-th voxel, deterministic).
  std::vector<Eigen::Vector3f> Sample(int max_points) const;
  // Reference grid cells with a point and a normal.
  int reference_points() const;

  // Defined in pcl_backend.cc, the only place that sees PCL types.
  struct Impl;

 private:
  explicit IcpCloud(std::unique_ptr<Impl> impl);
  friend struct IcpAccess;
  std::unique_ptr<Impl> impl_;
};

// A RANSAC inlier for the feature term of RGBD-ICP.
struct FeaturePair {
  Eigen::Vector3d source = Eigen::Vector3d::Zero();  // Current camera frame.
  Eigen::Vector3d target = Eigen::Vector3d::Zero();  // Reference frame.
  // Measurement covariances of the two points, each in its camera's frame.
  Eigen::Matrix3d source_covariance = Eigen::Matrix3d::Identity() * 1e-6;
  Eigen::Matrix3d target_covariance = Eigen::Matrix3d::Identity() * 1e-6;
};

// sigma of a depth measurement at z under the noise model.
inline double DepthSigma(const SensorNoiseModel& noise, double z) {
  return noise.depth_noise_floor_m + noise.depth_noise_per_m2 * z * z;
}

// Correspondence statistics of a source sample at a transform, and the
// point-to-plane Hessian they give (Gelfand et al.'s stability analysis).
struct DenseFit {
  int source_points = 0;
  int correspondences = 0;
  double overlap = 0;     // correspondences / source_points.
  double rms_m = 0;       // Point-to-plane.
  double constraint = 0;  // Smallest / largest eigenvalue, centroid-scaled.
  // sum J^T J / s_j^2 over the pairs, J = [n^T, (T p x n)^T], s_j the depth
  // noise at the reference point: the dense term's information for a left
  // perturbation (t, r) in the reference frame; chi2 = sum r_j^2 / s_j^2.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  double chi2 = 0;
};

// Pairs `source` (moved by reference_T_source) with the reference grid
// within max_distance_m (projective association over 3x3 cells). Needs
// target.has_reference().
DenseFit EvaluateDenseFit(const std::vector<Eigen::Vector3f>& source,
                          const IcpCloud& target,
                          const Rigid3d& reference_T_source,
                          double max_distance_m,
                          const SensorNoiseModel& noise);

struct IcpRun {
  Rigid3d reference_T_source;
  int iterations = 0;
  bool converged = false;
  std::string stop_reason;
  DenseFit fit;  // At the result, with min_correspondence_distance_m.
  // Gelfand's ratio of the whole objective that was solved (the feature
  // and dense terms, weighted).
  double objective_constraint = 0;
};

// ICP of the source sample against the reference cloud from `initial`, by
// options.method (kRgbdIcp uses `features`; the PCL methods ignore them).
// Errors: FailedPrecondition when the target has no reference side;
// Internal for a PCL exception.
StatusOr<IcpRun> RunIcp(const std::vector<Eigen::Vector3f>& source,
                        const IcpCloud& target,
                        const Rigid3d& initial,
                        std::span<const FeaturePair> features,
                        const IcpOptions& options,
                        const SensorNoiseModel& noise);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_PCL_BACKEND_H_
