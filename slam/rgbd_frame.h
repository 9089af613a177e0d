#ifndef RFS_SLAM_RGBD_FRAME_H_
#define RFS_SLAM_RGBD_FRAME_H_

#include <memory>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::slam {

// The geometry of an RGB-D camera, as the bundle manifest's sensors.rgbd
// block states it (the job runner converts ingest::RgbdSensor into this).
struct RgbdCalibration {
  // The colour camera, with its lens distortion.
  PinholeCamera rgb;
  // The depth (IR) camera, with its distortion. Ignored when
  // depth_registered: the depth pixels are then already those of `rgb`.
  PinholeCamera depth;
  // True when every depth pixel already lies on the RGB pixel of the same
  // coordinates (TUM, OpenNI's hardware registration).
  bool depth_registered = true;
  // Maps points of the depth optical frame into the RGB optical frame
  // (identity when registered). Kinect v1: the IR camera sits about 2.5 cm
  // from the RGB camera.
  Rigid3d camera_T_depth;

  // InvalidArgument naming the camera and field.
  Status Validate() const;
};

struct RgbdRegistrationOptions {
  // Depth outside [min_depth_m, max_depth_m] (along the optical axis) is
  // dropped as missing. The Kinect v1 measures from about 0.5 m and its
  // error grows with the square of the depth (about 4 cm at 5 m, Khoshelham
  // and Elberink 2012); lowering max_depth_m keeps only the precise near
  // field, raising it keeps far walls in view.
  double min_depth_m = 0.4;
  double max_depth_m = 5.5;

  // The options a run spec sets, with their ranges (rgbd_options.cc).
  static const OptionSchema<RgbdRegistrationOptions>& Schema();
  // InvalidArgument naming the field ("RgbdRegistrationOptions.max_depth_m").
  Status Validate() const;
};

// One RGB-D frame after registration: both images in one ideal pinhole
// camera (the RGB intrinsics without distortion), so a depth value sits on
// the RGB pixel that sees the same point.
struct RgbdFrame {
  Time t;
  // fx, fy, cx, cy of the RGB camera, no distortion, the RGB image's size.
  PinholeCamera camera;
  // The undistorted colour image (BGR).
  RgbImage rgb;
  // Depth along the optical axis in metres, row-major, one value per RGB
  // pixel; 0 where nothing was measured (or out of range).
  std::vector<float> depth_m;
  int valid_depth_pixels = 0;

  // InvalidArgument with `context` unless the colour image and the depth
  // have the camera's size.
  Status CheckSizes(std::string_view context) const;

  float depth_at(int x, int y) const {
    return depth_m[static_cast<size_t>(y) * camera.width_px + x];
  }
  // The 3D point of a pixel in the camera frame (x right, y down, z forward).
  Eigen::Vector3f PointAt(float x_px, float y_px, float depth) const {
    return {static_cast<float>((x_px - camera.cx) / camera.fx) * depth,
            static_cast<float>((y_px - camera.cy) / camera.fy) * depth,
            depth};
  }
};

// Registers and undistorts the frames of one RGB-D camera:
//  - colour: remapped into the ideal camera (bilinear; cv::remap with the
//    maps of cv::initUndistortRectifyMap, computed once);
//  - registered depth: remapped through the same maps with nearest-neighbour
//    sampling (depth values are never interpolated across edges);
//  - unregistered depth (7-Scenes, the simulator): every depth pixel is
//    back-projected through the depth camera (distortion removed), moved by
//    camera_T_depth and projected into the ideal RGB camera. As in
//    librealsense's align (rs2_align), the pixel's whole footprint (its
//    corners projected) is filled so that a denser RGB grid gets no holes,
//    and the nearest surface wins where several land (z-buffer).
// Construction precomputes the maps and rays; Register is const and
// thread-safe (the tracking pipeline registers frames on worker threads).
class RgbdRegistrar {
 public:
  // Errors: InvalidArgument for a bad calibration or options.
  static StatusOr<RgbdRegistrar> Create(
      const RgbdCalibration& calibration,
      const RgbdRegistrationOptions& options = {});
  RgbdRegistrar(RgbdRegistrar&&) noexcept;
  RgbdRegistrar& operator=(RgbdRegistrar&&) noexcept;
  ~RgbdRegistrar();

  // Errors: InvalidArgument when an image's size differs from its camera's
  // or its buffer does not match its size, or the depth scale is not
  // positive; Internal for an OpenCV exception.
  StatusOr<RgbdFrame> Register(Time t,
                               const RgbImage& rgb,
                               const DepthImage& depth) const;

  // The camera of the registered frames.
  const PinholeCamera& camera() const;

 private:
  struct Impl;
  explicit RgbdRegistrar(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rfs::slam

#endif  // RFS_SLAM_RGBD_FRAME_H_
