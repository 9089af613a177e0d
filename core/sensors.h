#ifndef RFS_CORE_SENSORS_H_
#define RFS_CORE_SENSORS_H_

#include <string>

#include "core/camera.h"
#include "core/rigid.h"

namespace rfs {

// A survey's sensors as its manifest (docs/bundle-format.md) describes them.

// The RGB-D camera: intrinsics of both images, how depth maps into the RGB
// frame, and where the RGB camera sits on the robot.
struct RgbdSensor {
  PinholeCamera rgb;
  PinholeCamera depth;
  // Metres per unit of the 16-bit depth images (Kinect via OpenNI: 0.001; TUM:
  // 1/5000).
  double depth_scale_m_per_unit = 0.001;
  // True when depth pixels are already registered to RGB pixels (TUM, OpenNI
  // registration), so `camera_T_depth` is the identity and `depth` equals
  // `rgb`.
  bool depth_registered = true;
  Rigid3d camera_T_depth;
  Rigid3d base_T_camera;
  double min_range_m = 0.5;
  double max_range_m = 5.5;
};

// The robot's motion hardware (paper section II-B).
struct MotionSensor {
  double encoder_resolution_m = 0.001;  // Distance per encoder tick.
  double forward_speed_mps = 0.23;
  double backward_speed_mps = 0.15;
  double turn_speed_radps = 0.46;
};

// A differential-drive robot's two wheel encoders (wheel_encoders.csv).
struct WheelSensor {
  double ticks_per_turn = 2000;
  double wheel_radius_m = 0.077;
  double half_axle_m = 0.165;  // Half the distance between the wheels.
  // Left wheel radius over right, for unequal wheels.
  double left_right_ratio = 1.0;
};

// A 2D laser scanner of an imported log (or a robot that has one).
struct LaserSensor {
  Rigid2d base_T_laser;
};

// Where the robot was in the building when the survey started (its dock, or
// the pose its operator gave), with how well that is known. The `*+qr`
// variants hold the run's first pose there beside the codes.
struct StartPose {
  Rigid2d building_T_base;
  double position_std_m = 0.05;
  double heading_std_deg = 1.0;
};

// What groundtruth.csv holds: the pose of `body` ("base" or "camera") in
// `frame` ("building" for simulations registered to the building, "world" for
// motion capture or reference SLAM poses).
struct GroundTruthInfo {
  std::string frame = "building";
  std::string body = "base";
  std::string
      source;  // "simulation", "motion capture", "GMapping-corrected", ...
};

}  // namespace rfs

#endif  // RFS_CORE_SENSORS_H_
