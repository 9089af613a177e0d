#ifndef RFS_SLAM_RGBD_ODOMETRY_H_
#define RFS_SLAM_RGBD_ODOMETRY_H_

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/rgbd_frame.h"

namespace rfs::slam {

// RGB-D odometry after Henry, Krainin, Herbst, Ren and Fox, "RGB-D Mapping:
// Using Depth Cameras for Dense 3D Modeling of Indoor Environments" (ISER
// 2010), the method of the paper's section III-C: sparse visual features
// (SIFT, or ORB as a faster option) matched between two frames and lifted to
// 3D through the registered depth, a RANSAC over minimal 3-point samples with
// the closed-form SVD rigid transform (Arun, Huang and Blostein 1987;
// Umeyama 1991), re-estimation on the inliers, then ICP refinement on the
// dense, voxel-downsampled clouds (Henry's RGBD-ICP, which keeps the feature
// inliers in the objective, or PCL's point-to-plane ICP or GICP). Every
// estimate says how it was obtained, how well it is constrained and, when it
// cannot be trusted, why: too few features or inliers, degenerate geometry
// (a blank wall at close range), ICP divergence. It never silently returns
// the identity.

// ---------------------------------------------------------------- features

enum class FeatureType {
  kSift,  // Lowe 2004 (cv::SIFT, OpenCV's main module since 4.4).
  kOrb,   // Rublee et al. 2011 (cv::ORB): about ten times faster, binary.
};
std::string_view FeatureTypeName(FeatureType type);  // "sift", "orb".

struct FeatureOptions {
  FeatureType type = FeatureType::kSift;
  // The strongest keypoints kept per frame (SIFT's nfeatures by contrast,
  // ORB's by Harris score). More keypoints give more inliers on weak texture
  // and cost extraction and matching time (matching is quadratic).
  int max_features = 1000;
  // SIFT, with Lowe's defaults: 3 layers per octave, contrast threshold 0.04
  // (raising it drops weak keypoints on blank walls), edge threshold 10,
  // base blur 1.6.
  int sift_octave_layers = 3;
  double sift_contrast_threshold = 0.04;
  double sift_edge_threshold = 10;
  double sift_sigma = 1.6;
  // Lowe doubles the image before building the first octave (OpenCV always
  // does). Off (the default), the pyramid starts at the image's own
  // resolution: the image is halved before cv::SIFT so that its doubling
  // restores it (keypoints are scaled back). Measured on TUM fr1_xyz and
  // 7-Scenes (docs/algorithms.md): the doubled octave triples the extraction
  // time (57 -> 19 ms a 640x480 frame on one core) and keeps about 1.5x the
  // keypoints, for no better trajectory (TUM ATE 4.5 vs 4.0 mm, 7-Scenes 9.1
  // vs 11.1 mm, both far inside the targets); a Kinect's fine-scale keypoints
  // sit on its noisiest depth. On for weak texture, at three times the cost.
  bool sift_double_image = false;
  // ORB: pyramid scale step and levels, FAST threshold (OpenCV's defaults).
  double orb_scale_factor = 1.2;
  int orb_levels = 8;
  int orb_fast_threshold = 20;
  // A keypoint takes the depth of its pixel; it is dropped when that pixel
  // has none, or when the valid depths of its 3x3 neighbourhood spread over
  // more than this fraction of it (an occluding edge, where the keypoint may
  // belong to either surface). Raising it keeps more keypoints on
  // silhouettes at the risk of 3D points on the wrong surface.
  double max_depth_spread_fraction = 0.03;

  // The options a run spec sets, with their ranges (rgbd_options.cc).
  static const OptionSchema<FeatureOptions>& Schema();
  // InvalidArgument naming the field ("FeatureOptions.max_features").
  Status Validate() const;
};

// A keypoint with a valid depth, in the frame's ideal (undistorted) camera.
struct Keypoint3d {
  Eigen::Vector2f pixel = Eigen::Vector2f::Zero();
  Eigen::Vector3f point_m = Eigen::Vector3f::Zero();  // Camera frame.
  float size_px = 0;  // Diameter of the keypoint's neighbourhood.
};

// The features of one frame: only the keypoints with a valid 3D point.
struct FrameFeatures {
  FeatureType type = FeatureType::kSift;
  std::vector<Keypoint3d> keypoints;
  // Row i describes keypoints[i]: 128 floats per SIFT keypoint, 32 bytes per
  // ORB keypoint; the other vector is empty.
  std::vector<float> sift_descriptors;
  std::vector<uint8_t> orb_descriptors;
  int detected = 0;       // Before the depth filter.
  int without_depth = 0;  // Dropped: no depth at the pixel.
  int on_depth_edge = 0;  // Dropped: depth spread in the neighbourhood.
  double elapsed_ms = 0;
};

// Extracts features. Holds the OpenCV detector; not thread-safe (one per
// thread: the tracking pipeline gives each worker its own). Move-only.
class FeatureExtractor {
 public:
  // Errors: InvalidArgument for bad options.
  static StatusOr<FeatureExtractor> Create(const FeatureOptions& options);
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;
  ~FeatureExtractor();

  // Errors: InvalidArgument for a frame whose buffers do not match its
  // camera; Internal for an OpenCV exception. A blank image is not an error:
  // it gives no keypoints.
  StatusOr<FrameFeatures> Extract(const RgbdFrame& frame);

  const FeatureOptions& options() const;

 private:
  struct Impl;
  explicit FeatureExtractor(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// ------------------------------------------------- closed form and RANSAC

// The rigid transform target_T_source minimising sum_i w_i |T s_i - t_i|^2,
// in closed form (Arun et al. 1987, with Umeyama's 1991 reflection guard: the
// SVD of the weighted cross-covariance, R = U diag(1, 1, det(U V^T)) V^T).
// Empty weights mean 1 each. Errors: InvalidArgument for fewer than 3 pairs,
// sizes that differ, negative or non-finite weights or points, or points
// that are (nearly) collinear, which leave a rotation undetermined.
StatusOr<Rigid3d> EstimateRigidTransformSvd(
    std::span<const Eigen::Vector3d> source,
    std::span<const Eigen::Vector3d> target,
    std::span<const double> weights = {});

struct RansacOptions {
  // Adaptive stopping (Fischler and Bolles 1981; Hartley and Zisserman
  // 4.7.1): after each better hypothesis the number of samples needed to
  // draw one outlier-free sample with this confidence is recomputed from the
  // inlier ratio; max_iterations caps it. Raising confidence draws more
  // samples on hard pairs.
  double confidence = 0.999;
  int max_iterations = 2000;
  // A pair is an inlier when |T s - t| is below
  //   inlier_threshold_m + inlier_threshold_per_m2 * z^2,
  // z the farther of the two points' depths: the Kinect's depth error grows
  // with z^2 (Khoshelham and Elberink 2012: 1.4 mm at 1 m, 3.6 cm at 5 m).
  // Raising them accepts noisier points and more outliers.
  double inlier_threshold_m = 0.01;
  double inlier_threshold_per_m2 = 0.004;
  // Fewer inliers than this is a failure: too little evidence for a motion.
  int min_inliers = 15;
  // Inlier re-estimation: the transform is refitted on all inliers (SVD,
  // weighted by 1 / threshold(z)^2) and the inliers recomputed, this many
  // times at most (it stops when the set no longer changes). EstimateMotion
  // then refines once more under the sensor noise model (see
  // SensorNoiseModel).
  int refinement_rounds = 5;
  // A sample whose three points span a triangle with a side shorter than
  // this (or that are nearly collinear) is redrawn: it would fix the
  // rotation poorly. Pairs whose mutual distances differ by more than the
  // inlier thresholds are rejected before any SVD (a rigid motion keeps
  // distances), which skips most outlier samples cheaply.
  double min_sample_side_m = 0.05;

  static const OptionSchema<RansacOptions>& Schema();
  Status Validate() const;
};

struct RansacResult {
  Rigid3d target_T_source;
  std::vector<int> inliers;  // Indices into the pairs, increasing.
  int iterations = 0;        // Samples drawn.
  double inlier_rms_m = 0;   // Of the inliers under the final transform.
};

// RANSAC over minimal 3-point samples with the SVD transform, then inlier
// re-estimation. Deterministic in `seed`. Errors: InvalidArgument for bad
// options or sizes that differ; FailedPrecondition ("too few inliers") when
// fewer than min_inliers pairs agree on any hypothesis.
StatusOr<RansacResult> RansacRigidTransform(
    std::span<const Eigen::Vector3d> source,
    std::span<const Eigen::Vector3d> target,
    const RansacOptions& options,
    uint64_t seed);

// ---------------------------------------------------------------- motion

// Lowe's ratio test and mutual consistency, over exact (brute-force)
// nearest neighbours: L2 for SIFT, Hamming for ORB.
struct MatchingOptions {
  // A match is kept when its distance is below this fraction of the second
  // nearest (Lowe 2004: 0.8 removes 90 % of false matches and 5 % of
  // correct ones). Lowering it keeps fewer, surer matches.
  double ratio = 0.8;
  // Also require that the reference keypoint's nearest neighbour in the
  // current frame is the keypoint that chose it.
  bool mutual = true;

  static const OptionSchema<MatchingOptions>& Schema();
  Status Validate() const;
};

enum class IcpMethod {
  kNone,  // Feature estimate only.
  // Henry et al.'s RGBD-ICP: Gauss-Newton on
  //   alpha / |A_f| sum_i e_i^T (R S_s,i R^T + S_t,i)^-1 e_i,
  //     e_i = T f_s,i - f_t,i,
  //   + (1 - alpha) / |A_d| sum_j ((T p_s,j - p_t,j) . n_t,j)^2 / s_j^2,
  // with the sensor's point covariances S and depth noise s (Henry's
  // per-point weights w_i, w_j, here from SensorNoiseModel),
  // the RANSAC inliers A_f (point to point) and the dense pairs A_d (point
  // to plane) of the current frame's voxel-sampled cloud with the
  // keyframe's organised cloud, until the update is below the convergence
  // thresholds. The closest point is searched among the 3x3 grid cells
  // around each point's projection into the keyframe (projective
  // association, as KinectFusion; PCL's kd-tree took 2.6 us a query here,
  // about 60 ms a frame). The feature term keeps the problem well posed
  // where the geometry alone is not (a corridor, a wall).
  kRgbdIcp,
  // pcl::IterativeClosestPointWithNormals (point to plane, linear least
  // squares; its own kd-tree over the keyframe's 1 cm voxel grid), dense
  // term only; not run where the geometry is degenerate (its normal
  // equations are inverted as they are).
  kPointToPlane,
  // pcl::GeneralizedIterativeClosestPoint (Segal et al. 2009; plane to
  // plane on 20-neighbour covariances), dense only, likewise.
  kGeneralized,
};
std::string_view IcpMethodName(IcpMethod method);  // "none", "rgbd-icp", ...

struct IcpOptions {
  IcpMethod method = IcpMethod::kRgbdIcp;
  // Clouds: every pixel_stride-th pixel of each row and column is lifted to
  // 3D (the keyframe keeps this organised grid). The moving cloud is then
  // reduced on a voxel grid of this leaf, keeping per voxel the measured
  // point nearest its centre (pcl::UniformSampling; a centroid would sit
  // off the surface at edges and bias ICP), so that near and far surfaces
  // weigh by area, not by pixel count. Smaller voxels keep more points.
  int pixel_stride = 2;
  double voxel_size_m = 0.02;
  // The moving (current) cloud is thinned evenly to at most this many
  // points. ICP's cost is linear in it.
  int max_source_points = 2500;
  // Reference normals, on the reference's organised grid (every
  // pixel_stride-th pixel): the cross product of tangents spanning +-this
  // many grid cells, then averaged over 3x3 cells of the same surface.
  // Longer spans average more depth noise (the Kinect's 1.5-3 mm at 1 m)
  // and round edges off.
  int normal_step_cells = 3;
  // A source point pairs with the closest reference point only within this
  // distance (farther pairs are occlusions or non-overlap). The first
  // iterations use max_correspondence_distance_m; it shrinks geometrically to
  // min_correspondence_distance_m over the iterations, so that a coarse start
  // still finds pairs and the end is not pulled by outliers.
  double max_correspondence_distance_m = 0.05;
  double min_correspondence_distance_m = 0.015;
  // Henry's stopping rule: the update's translation and rotation both below
  // these, or max_iterations.
  int max_iterations = 20;
  double convergence_translation_m = 1e-4;
  double convergence_rotation_rad = 1e-4;
  // alpha of RGBD-ICP: the weight of the feature term against the dense
  // term. 0 is dense-only ICP, 1 ignores the geometry. Each term is a mean
  // over its pairs, so at 0.5 one of ~300 keypoints weighs as much as ~8 of
  // the 2500 dense points. The keypoints' 3D points mix the RGB image's
  // pixel with the depth image's range, which a Kinect takes up to 17 ms
  // apart (TUM's pairing): on a hand-held camera that is millimetres of
  // inconsistency the dense term does not have. Measured on TUM fr1_xyz /
  // 7-Scenes (SIFT), RPE per frame: alpha 0.5 gives 6.2 / 3.4 mm, 0.1
  // 5.4 / -, 0.02 4.3 / 2.8 mm. At 0.02 the features still fix the
  // directions the geometry leaves free (a wall: their Hessian block there
  // is otherwise empty). Synchronised streams with a structured depth error
  // (the simulator's quantised far range) want more: 0.1-0.2.
  double feature_weight = 0.02;
  // Divergence and degeneracy checks (see MotionEstimate). The share of
  // source points paired at the end; lower means the clouds do not overlap
  // (or ICP slid away).
  double min_overlap = 0.5;
  // The point-to-plane RMS residual at the end in units of the depth noise
  // (sqrt(chi2 / pairs), SensorNoiseModel); above it, ICP did not settle on
  // a consistent surface. 1 is a perfect fit to the noise model; TUM's
  // unsynchronised depth and the simulator's quantised far depth give 1-2.
  double max_normalized_rms = 3.0;
  // When features gave an estimate, ICP must not move it by more than this
  // (both), and at least min_feature_agreement of the RANSAC inliers must
  // remain inliers under the ICP result: otherwise ICP diverged and the
  // feature estimate is kept.
  double max_correction_translation_m = 0.05;
  double max_correction_rotation_rad = 3 * std::numbers::pi / 180;
  double min_feature_agreement = 0.6;
  // Gelfand et al. (3DIM 2003) stability: the smallest over the largest
  // eigenvalue of the 6x6 point-to-plane Hessian, with rotations about the
  // cloud's centroid scaled by its mean radius. A plane leaves three
  // directions free (ratio 0), a corridor one; below this the geometry
  // alone cannot fix the motion.
  double min_constraint_ratio = 0.02;

  static const OptionSchema<IcpOptions>& Schema();
  Status Validate() const;
};

// The RGB-D sensor's measurement noise, which weighs every residual: a
// keypoint's 3D point is uncertain along its ray by the depth noise and
// across it by the keypoint's pixel noise; a dense point-to-plane residual
// by the depth noise. Far points, whose depth error grows with z^2, count
// correspondingly less.
struct SensorNoiseModel {
  // Keypoint localisation (SIFT and ORB refine to a fraction of a pixel).
  double pixel_noise_px = 0.5;
  // Depth noise sigma_z = depth_noise_floor_m + depth_noise_per_m2 * z^2:
  // Khoshelham and Elberink (Sensors 2012) measured the Kinect v1's random
  // error at about 1.5 mm at 1 m, growing to 4 cm at 5 m.
  double depth_noise_floor_m = 0.0005;
  double depth_noise_per_m2 = 0.0015;

  static const OptionSchema<SensorNoiseModel>& Schema();
  Status Validate() const;
};

struct MotionOptions {
  bool use_features = true;  // Off: ICP alone from the prior.
  SensorNoiseModel noise;
  MatchingOptions matching;
  RansacOptions ransac;
  IcpOptions icp;
  // When the features fail, ICP alone from the prior is accepted only with
  // this stronger overlap and within this distance of the prior, since
  // nothing else vouches for it.
  double icp_only_min_overlap = 0.75;
  double icp_only_max_translation_m = 0.1;
  double icp_only_max_rotation_rad = 6 * std::numbers::pi / 180;
  // An estimate beyond these between a frame and its reference is reported
  // as implausible (a survey robot moves about 5 cm between frames at 5 Hz,
  // keyframes are a few decimetres apart).
  double max_translation_m = 1.0;
  double max_rotation_rad = 45 * std::numbers::pi / 180;
  // Frames with fewer valid depth pixels than this share are unusable.
  double min_valid_depth_fraction = 0.05;

  // Its own options and its parts' under "noise.", "matching.", "ransac.",
  // "icp." (rgbd_options.cc).
  static const OptionSchema<MotionOptions>& Schema();
  // InvalidArgument naming the field ("RansacOptions.min_inliers"), or
  // "MotionOptions.use_features" when features and ICP are both off.
  Status Validate() const;
};

enum class MotionFailure {
  kNone,
  kNoDepth,             // Too little valid depth in either frame.
  kTooFewFeatures,      // ... with depth, in either frame.
  kTooFewMatches,       // After the ratio and mutual tests.
  kTooFewInliers,       // RANSAC found no consistent motion.
  kDegenerateGeometry,  // No features, and the geometry leaves a
                        // direction free (a plane, a corridor).
  kIcpDiverged,         // No features, and ICP did not converge or
                        // settled without overlap or far from the prior.
  kImplausibleMotion,   // Beyond max_translation_m / max_rotation_rad.
};
std::string_view MotionFailureName(MotionFailure failure);

// Where the estimate came from.
enum class MotionSource {
  kNone,            // Failed.
  kFeaturesAndIcp,  // RANSAC, then ICP accepted.
  kFeatures,        // RANSAC; ICP off, skipped or rejected.
  kIcp,             // Features failed; ICP alone from the prior passed
                    // the stricter checks.
};
std::string_view MotionSourceName(MotionSource source);

// What the ICP step did.
enum class IcpOutcome {
  kNotRun,              // ICP off, or the pair failed before it.
  kAccepted,            // Its result is the estimate.
  kRejectedDegenerate,  // Geometry too weak: ICP not trusted.
  kRejectedDiverged,    // Ran, failed a divergence check.
};
std::string_view IcpOutcomeName(IcpOutcome outcome);

struct MotionEstimate {
  MotionFailure failure = MotionFailure::kNone;
  std::string failure_detail;  // Human text with the numbers.
  MotionSource source = MotionSource::kNone;
  // Maps points of the current camera frame into the reference's (the
  // camera's motion). Meaningful only when ok().
  Rigid3d reference_T_current;
  // The Gauss-Newton information (J^T J / sigma^2, residual variance from
  // the fit) of the accepted estimate, over a left perturbation
  // (tx, ty, tz, rx, ry, rz) in the reference frame; covariance its inverse
  // (pseudo-inverse with 1e6 in directions the data leave free). Optimistic:
  // neighbouring dense residuals are not independent.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();

  int reference_features = 0;
  int current_features = 0;
  int matches = 0;  // After the ratio and mutual tests.
  int ransac_iterations = 0;
  int ransac_inliers = 0;  // After re-estimation.
  double feature_rms_m = 0;

  IcpOutcome icp = IcpOutcome::kNotRun;
  int icp_iterations = 0;
  bool icp_converged = false;  // The update fell below the thresholds.
  int icp_source_points = 0;
  int icp_correspondences = 0;
  double icp_overlap = 0;  // Paired share of the source points.
  double icp_rms_m = 0;    // Point-to-plane RMS at the end.
  // Gelfand's ratio of the dense term (see IcpOptions); and of the whole
  // objective that was solved.
  double geometric_constraint = 0;
  double icp_correction_translation_m = 0;  // ICP result vs the feature one.
  double icp_correction_rotation_rad = 0;
  double feature_agreement = 0;  // RANSAC inliers still inliers after ICP.
  std::string icp_detail;

  double match_ms = 0;
  double ransac_ms = 0;
  double icp_ms = 0;
  double elapsed_ms = 0;

  bool ok() const { return failure == MotionFailure::kNone; }
  // "features+icp: t 0.0213 m, r 1.02 deg; 412 matches, 301 inliers (rms
  // 4.1 mm); icp 6 it, overlap 0.93, rms 3.2 mm, constraint 0.21; 18.2 ms"
  // or "failed (too-few-inliers): 9 inliers of 40 matches (need 15)".
  std::string Summary() const;
};

// A frame ready for motion estimation: its registered images, features and
// ICP cloud. As a reference (keyframe) it also needs normals and a search
// tree, built once by PrepareAsReference. Move-only; not thread-safe.
class OdometryFrame {
 public:
  // Builds the ICP cloud (strided pixels, PCL VoxelGrid) from the frame.
  // Errors: InvalidArgument for bad options or a frame whose buffers do not
  // match its camera.
  static StatusOr<OdometryFrame> Create(RgbdFrame frame,
                                        FrameFeatures features,
                                        const IcpOptions& icp);
  OdometryFrame(OdometryFrame&&) noexcept;
  OdometryFrame& operator=(OdometryFrame&&) noexcept;
  ~OdometryFrame();

  const RgbdFrame& frame() const;
  const FrameFeatures& features() const;
  Time t() const;
  int cloud_points() const;

  // Normals and the kd-tree (idempotent; EstimateMotion calls it on its
  // reference). Errors: Internal for a PCL exception.
  Status PrepareAsReference();
  // Frees the images (features and clouds stay), for frames kept only as
  // references.
  void ReleaseImages();

 private:
  friend StatusOr<MotionEstimate> EstimateMotion(OdometryFrame&,
                                                 const OdometryFrame&,
                                                 const MotionOptions&,
                                                 const Rigid3d&,
                                                 uint64_t);
  struct Impl;
  explicit OdometryFrame(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The motion of the camera from `reference` to `current`. `prior` is the
// expected reference_T_current (from wheel odometry or the previous motion;
// identity when nothing is known): ICP starts from it when the features
// fail. RANSAC is seeded with `seed`. An unusable pair is not an error: the
// estimate says why (failure, failure_detail). The frames may come from
// different cameras (everything is matched in metric 3D). Errors:
// InvalidArgument for bad options or frames with different feature types;
// Internal for a PCL or OpenCV exception.
StatusOr<MotionEstimate> EstimateMotion(OdometryFrame& reference,
                                        const OdometryFrame& current,
                                        const MotionOptions& options,
                                        const Rigid3d& prior,
                                        uint64_t seed);

}  // namespace rfs::slam

#endif  // RFS_SLAM_RGBD_ODOMETRY_H_
