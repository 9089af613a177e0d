#ifndef RFS_INGEST_BUNDLE_FORMAT_H_
#define RFS_INGEST_BUNDLE_FORMAT_H_

#include <optional>
#include <string>
#include <string_view>

#include "core/ids.h"

namespace rfs::ingest {

// Member names and CSV headers of bundle format v1 (docs/bundle-format.md).
// Writer and reader share them so the two cannot drift apart.
inline constexpr std::string_view kManifestMember = "manifest.json";
inline constexpr std::string_view kLandmarksMember = "landmarks.json";
inline constexpr std::string_view kOdometryMember = "odometry.csv";
inline constexpr std::string_view kOdometryPoseMember = "odometry_pose.csv";
inline constexpr std::string_view kCommandsMember = "commands.csv";
inline constexpr std::string_view kFramesMember = "frames.csv";
inline constexpr std::string_view kWifiMember = "wifi.csv";
inline constexpr std::string_view kSonarMember = "sonar.csv";
inline constexpr std::string_view kWheelEncodersMember = "wheel_encoders.csv";
inline constexpr std::string_view kScansMember = "scans.csv";
inline constexpr std::string_view kGroundTruthMember = "groundtruth.csv";
inline constexpr std::string_view kRgbDir = "rgb/";
inline constexpr std::string_view kDepthDir = "depth/";

inline constexpr std::string_view kOdometryHeader = "t_ns,distance_m";
inline constexpr std::string_view kOdometryPoseHeader =
    "t_ns,x_m,y_m,theta_rad";
inline constexpr std::string_view kCommandsHeader = "t_ns,command";
inline constexpr std::string_view kFramesHeader = "t_ns,rgb,depth";
inline constexpr std::string_view kWifiHeader =
    "t_ns,bssid,ssid,freq_mhz,rssi_dbm,noise_dbm";
inline constexpr std::string_view kSonarHeader = "t_ns,sensor,range_m";
inline constexpr std::string_view kWheelEncodersHeader =
    "t_ns,left_ticks,right_ticks";
inline constexpr std::string_view kScansHeader =
    "t_ns,angle_min_rad,angle_increment_rad,max_range_m,ranges_m";
inline constexpr std::string_view kGroundTruthHeader =
    "t_ns,x_m,y_m,z_m,qx,qy,qz,qw";

// Physical bounds the reader enforces on rows (a reading outside is an error,
// not a clamp).
inline constexpr double kMinRssiDbm = -120.0;
inline constexpr double kMaxRssiDbm = 0.0;
inline constexpr double kMinNoiseDbm = -150.0;
inline constexpr double kMaxRangeM = 100.0;
inline constexpr int kMaxScanBeams = 16384;
inline constexpr double kMaxAngleIncrementRad = 0.5;
// manifest.json and landmarks.json may nest arrays and objects this deep.
inline constexpr int kMaxJsonDepth = 64;

// One entry of landmarks.json: the QR code's text (which encodes its pose) and
// its printed size.
struct LandmarkEntry {
  std::string text;              // "i001 x4.6 y0.6 t-90"
  std::optional<double> size_m;  // Side of the printed code, for PnP.
  friend bool operator==(const LandmarkEntry&, const LandmarkEntry&) = default;
};

}  // namespace rfs::ingest

#endif  // RFS_INGEST_BUNDLE_FORMAT_H_
