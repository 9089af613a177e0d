#ifndef RFS_SLAM_QR_POSE_H_
#define RFS_SLAM_QR_POSE_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "core/camera.h"
#include "core/ids.h"
#include "core/image.h"
#include "core/options.h"
#include "core/qr_landmark.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "slam/qr_detection.h"

namespace rfs::slam {

// Where the RGB-D camera sits: the manifest's sensor block (ingest's
// RgbdSensor) in the terms slam/ takes.
struct RgbdGeometry {
  PinholeCamera rgb;
  PinholeCamera depth;
  // Depth pixels into the RGB optical frame (identity when the depth is
  // registered to RGB and `depth` equals `rgb`).
  Rigid3d camera_T_depth;
  Rigid3d base_T_camera;
};

// How a sighting becomes the robot's pose relative to the code (paper
// section III-E), and how sure that is.
struct QrPoseOptions {
  // Depth: the code's quadrilateral shrunk towards its centre by this
  // fraction of its size before depth pixels are taken, so that no pixel of
  // the wall around the poster or of a depth edge enters the plane fit.
  double quad_shrink_fraction = 0.1;
  // Fewer valid depth pixels than this inside the code: no depth estimate
  // (beyond the Kinect's range, or a dropout).
  int min_depth_points = 40;
  // RANSAC plane fit: a point is an inlier within
  // plane_inlier_m + plane_inlier_per_m2 * z^2 of the plane (the Kinect's
  // error grows with z^2: about 1.6 mm at 1 m and 4 cm at 5 m, with 1/8 px
  // disparity steps of 3 mm at 1 m, 7 cm at 5 m). Lowering them rejects
  // good points at range; raising them lets background in.
  double plane_inlier_m = 0.004;
  double plane_inlier_per_m2 = 0.006;
  int ransac_iterations = 64;
  // The fit needs at least this share of the points as inliers.
  double min_inlier_fraction = 0.5;
  uint64_t seed = 1;

  // PnP with the printed size (IPPE for squares) is solved when the size is
  // known. With depth, it cross-checks: disagreement beyond these makes the
  // sighting `consistent = false` (a wrong size in the registry, a code seen
  // in a mirror or on a screen) and the depth estimate is kept alone.
  double max_pnp_disagreement_m = 0.15;
  double max_pnp_disagreement_rad = 0.35;  // 20 degrees.
  // Corner noise for the PnP distance's sigma: d^2 corner_sigma / (f side).
  double corner_sigma_px = 0.7;

  // The covariance of base_T_qr in the camera's view (along the ray, across
  // it, heading), each sigma = (base + growth with distance) * (1 +
  // obliquity_gain * tan(obliquity)), obliquity the angle between the code's
  // normal and the direction to the camera: a code seen slanted has its
  // depth and normal less well constrained. Raising them trusts sightings
  // less against the run's own motion in the pose graph.
  double range_sigma_m = 0.01;
  double range_sigma_per_m2 = 0.006;
  double lateral_sigma_m = 0.005;
  double lateral_sigma_per_m = 0.003;
  double heading_sigma_rad = 0.01;     // 0.6 degrees.
  double heading_sigma_per_m = 0.006;  // 0.35 degrees per metre.
  double obliquity_gain = 1.0;
  // Where the poster hangs versus where its text says: added to the
  // building-frame covariance (the survey team's tape measure).
  double landmark_sigma_m = 0.02;
  double landmark_sigma_rad = 0.017;  // 1 degree.

  // Every option but the seed, with their ranges (qr_options.cc).
  static const OptionSchema<QrPoseOptions>& Schema();
  // InvalidArgument naming the field ("QrPoseOptions.range_sigma_m").
  Status Validate() const;
};

// The code's pose relative to the robot from one sighting.
struct QrRelativePose {
  // The code's centre and outward normal (qr frame: x along the normal, z
  // up) in the base frame, projected onto the floor.
  Rigid2d base_T_qr;
  // Covariance of base_T_qr as (x, y, theta).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  // In the RGB camera frame: centre (metres) and unit outward normal
  // (pointing towards the camera's side).
  Eigen::Vector3d camera_center_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d camera_normal = Eigen::Vector3d::UnitZ();
  double distance_m = 0;
  double obliquity_rad = 0;
  bool from_depth = false;
  bool from_pnp = false;
  // Depth and PnP agreed (true when only one was available).
  bool consistent = true;
  double pnp_disagreement_m = 0;
  double pnp_disagreement_rad = 0;
  int depth_points = 0;
  int plane_inliers = 0;
  double plane_rms_m = 0;

  // "depth+pnp: 2.13 m, 23.5 deg oblique, base_T_qr {...}, sigma 2.1 cm /
  // 0.9 deg".
  std::string Summary() const;
};

// The code's pose relative to the robot: through the depth (when given)
// back-projected into the RGB frame, the pixels inside the code fitted by a
// RANSAC plane refined by least squares, the centre where the ray through the
// code's projective centre (the diagonals' intersection) meets the plane, the
// normal the plane's, turned towards the camera; through PnP on the four
// corners when code_side_m is given (the printed symbol's side without quiet
// zone: the registry's size_m). Errors: InvalidArgument for bad options, a
// geometry whose cameras are invalid, a depth image of another size than the
// depth camera, or a non-positive size; FailedPrecondition when neither
// estimate is possible (no depth points and no size), naming why.
StatusOr<QrRelativePose> EstimateQrRelativePose(
    const QrSighting& sighting,
    const DepthImage* depth,
    const RgbdGeometry& geometry,
    std::optional<double> code_side_m,
    const QrPoseOptions& options = {});

// A sighting turned into an absolute measurement of the robot:
//   building_T_base = building_T_qr * (base_T_qr)^-1
// at the frame's time, building_T_qr from the landmark's text.
struct QrAbsoluteObservation {
  Time t;
  LandmarkId landmark_id;
  std::string text;
  Rigid2d building_T_base;
  // (x, y, theta) in the building frame: base_T_qr's covariance carried
  // through the inversion (a heading error swings the robot around the code
  // by the distance), plus the landmark's placement.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();
  double distance_m = 0;
  double obliquity_rad = 0;
  bool consistent = true;
};

// Errors: InvalidArgument for bad options.
StatusOr<QrAbsoluteObservation> AbsoluteFromSighting(
    const QrLandmark& landmark,
    const QrRelativePose& relative,
    Time t,
    const QrPoseOptions& options = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_QR_POSE_H_
