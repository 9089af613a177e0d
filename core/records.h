#ifndef RFS_CORE_RECORDS_H_
#define RFS_CORE_RECORDS_H_

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs {

// The robot's four motion commands (paper section II-B) plus stop.
enum class MotorCommandKind {
  kStop,
  kForward,
  kBackward,
  kTurnLeft,
  kTurnRight
};

// "stop", "forward", "backward", "left", "right": the words of commands.csv.
std::string_view MotorCommandName(MotorCommandKind kind);
StatusOr<MotorCommandKind> ParseMotorCommand(std::string_view text);

// A motor command issued at `t`; it stays in force until the next one.
struct MotorCommand {
  Time t;
  MotorCommandKind kind = MotorCommandKind::kStop;
  friend bool operator==(const MotorCommand&, const MotorCommand&) = default;
};

// The front wheel encoder: cumulative distance travelled since the survey
// started, metres. It cannot tell forward from backward nor measure rotation;
// the motor commands in force say which.
struct OdometrySample {
  Time t;
  double distance_m = 0;
  friend bool operator==(const OdometrySample&,
                         const OdometrySample&) = default;
};

// Full planar odometry, for robots and logs that have it: `odom_T_base` at t.
struct OdometryPose {
  Time t;
  Rigid2d odom_T_base;
};

// One RGB-D frame: references to its images inside the survey (decoded only
// inside slam/).
struct RgbdFrameRef {
  Time t;
  std::string
      rgb_ref;  // Path inside the bundle or content hash in the frame store.
  std::string depth_ref;  // Same, for the 16-bit depth image.
  friend bool operator==(const RgbdFrameRef&, const RgbdFrameRef&) = default;
};

// One row of frames.csv once its images are in the frame store: `index` is
// the row's position from 0, the hashes are the frame store keys and the
// names are the members' paths inside the bundle ("rgb/000017.jpg").
struct StoredFrame {
  int64_t index = 0;
  Time t;
  std::string rgb_sha256;
  std::string depth_sha256;
  std::string rgb_name;
  std::string depth_name;
  friend bool operator==(const StoredFrame&, const StoredFrame&) = default;
};

// A planar range scan in the sensor frame: beam i has bearing angle_min + i *
// increment (counter-clockwise, 0 ahead). A range of 0 means no return; a
// range at or above max_range_m means nothing was seen within reach.
struct Scan2d {
  Time t;
  double angle_min_rad = 0;
  double angle_increment_rad = 0;
  double max_range_m = 0;
  std::vector<float> ranges_m;
  friend bool operator==(const Scan2d&, const Scan2d&) = default;
};

// One access point heard in a WiFi scan. `noise_dbm` is the scanner's noise
// floor if it reports one (NetStumbler does), so SNR = rssi - noise.
struct WifiReading {
  Bssid bssid;
  std::string ssid;
  int freq_mhz = 0;
  double rssi_dbm = 0;
  std::optional<double> noise_dbm;
  friend bool operator==(const WifiReading&, const WifiReading&) = default;
};

// All access points heard by one scan started at `t`. An AP absent from
// `readings` was not heard.
struct WifiScan {
  Time t;
  std::vector<WifiReading> readings;
  friend bool operator==(const WifiScan&, const WifiScan&) = default;
};

// Cumulative tick counts of a differential-drive robot's two wheel encoders
// (the tinySLAM logs). The manifest's wheel block gives ticks per turn, wheel
// radius and axle length.
struct WheelEncoderSample {
  Time t;
  int64_t left_ticks = 0;
  int64_t right_ticks = 0;
  friend bool operator==(const WheelEncoderSample&,
                         const WheelEncoderSample&) = default;
};

// One sonar echo; `sensor` indexes the manifest's sonar list.
struct SonarReading {
  Time t;
  int sensor = 0;
  double range_m = 0;
  friend bool operator==(const SonarReading&, const SonarReading&) = default;
};

// A ground-truth pose of the robot base (simulation, motion capture) or of the
// camera (TUM), as stated by the bundle manifest: `reference_T_body` at t.
struct GroundTruthPose {
  Time t;
  Rigid3d reference_T_body;
};

}  // namespace rfs

#endif  // RFS_CORE_RECORDS_H_
