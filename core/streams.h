#ifndef RFS_CORE_STREAMS_H_
#define RFS_CORE_STREAMS_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "core/stream_traits.h"
#include "core/time.h"

// The survey's record streams, each declared once: its name, bundle member
// (docs/bundle-format.md), SQL table (docs/storage.md), columns with their
// physical bounds, and its typed record (core/records.h). The bundle reader,
// writer and sinks, the statistics and the survey store derive from these.
//
// Adding a stream: its record type (core/records.h), one struct here like
// those below, and its place in BuiltinStreams. The reader then reads and
// validates the member, the writer writes it, the sinks and the stats see
// it, and the store makes its table at open and appends and reads it.
namespace rfs::streams {

// Physical bounds the reader enforces on rows (a reading outside is an error,
// not a clamp).
inline constexpr double kMinRssiDbm = -120.0;
inline constexpr double kMaxRssiDbm = 0.0;
inline constexpr double kMinNoiseDbm = -150.0;
inline constexpr double kMaxRangeM = 100.0;
inline constexpr int kMaxScanBeams = 16384;
inline constexpr double kMaxAngleIncrementRad = 0.5;

// The bounds' checks (core/streams.cc).
std::optional<std::string> CheckCumulativeDistance(const double& distance_m);
std::optional<std::string> CheckFrequency(const int& freq_mhz);
std::optional<std::string> CheckRssi(const double& rssi_dbm);
std::optional<std::string> CheckNoise(const std::optional<double>& noise_dbm);
std::optional<std::string> CheckSonarSensor(const int& sensor);
std::optional<std::string> CheckSonarRange(const double& range_m);
std::optional<std::string> CheckAngleMin(const double& angle_min_rad);
std::optional<std::string> CheckAngleIncrement(const double& increment_rad);
std::optional<std::string> CheckMaxRange(const double& max_range_m);
std::optional<std::string> CheckBeams(const std::vector<float>& ranges_m);
std::optional<std::string> CheckFrameIndex(const int64_t& index);

// odometry.csv: the front wheel encoder's cumulative distance.
struct Odometry {
  using Record = OdometrySample;
  using Row = std::tuple<Time, double>;
  static constexpr std::string_view kName = "odometry";
  static constexpr std::string_view kMember = "odometry.csv";
  static constexpr std::string_view kTable = "odometry";
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<double>{.name = "distance_m", .check = CheckCumulativeDistance}};
  static Row ToRow(const Record& r) { return {r.t, r.distance_m}; }
  static Record FromRow(Row r) { return {std::get<0>(r), std::get<1>(r)}; }
  static std::optional<FieldError> CheckAfter(const Row& previous,
                                              const Row& row);
  // The survey's distance: the last sample's count less the first's.
  static double CumulativeDistanceM(const Record& r) { return r.distance_m; }
};

// odometry_pose.csv: full planar odometry `odom_T_base`, for robots and logs
// that have it.
struct OdometryPoses {
  using Record = OdometryPose;
  using Row = std::tuple<Time, double, double, double>;
  static constexpr std::string_view kName = "odometry_pose";
  static constexpr std::string_view kMember = "odometry_pose.csv";
  static constexpr std::string_view kTable = "odometry_poses";
  static constexpr std::tuple kColumns{kTimeColumn,
                                       Column<double>{.name = "x_m"},
                                       Column<double>{.name = "y_m"},
                                       Column<double>{.name = "theta_rad"}};
  static Row ToRow(const Record& r) {
    return {r.t, r.odom_T_base.x(), r.odom_T_base.y(), r.odom_T_base.theta()};
  }
  static Record FromRow(Row r) {
    auto [t, x, y, theta] = r;
    return {t, Rigid2d(x, y, theta)};
  }
  // Without an encoder, the survey's distance is the poses' path length.
  static double DistanceM(const Record& previous, const Record& r) {
    return (r.odom_T_base.translation() - previous.odom_T_base.translation())
        .norm();
  }
};

// commands.csv: the motor commands, each in force until the next.
struct Commands {
  using Record = MotorCommand;
  using Row = std::tuple<Time, MotorCommandKind>;
  static constexpr std::string_view kName = "commands";
  static constexpr std::string_view kMember = "commands.csv";
  static constexpr std::string_view kTable = "commands";
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<MotorCommandKind>{
          .name = "command",
          .sql_check =
              "command IN ('stop', 'forward', 'backward', 'left', 'right')"}};
  static Row ToRow(const Record& r) { return {r.t, r.kind}; }
  static Record FromRow(Row r) { return {std::get<0>(r), std::get<1>(r)}; }
};

// frames.csv: one RGB-D frame per row, naming its two image members. The
// store keeps the frame store's keys of the images and the row's index.
struct Frames {
  using Record = RgbdFrameRef;
  using Row = std::tuple<Time, std::string, std::string>;
  static constexpr std::string_view kName = "frames";
  static constexpr std::string_view kMember = "frames.csv";
  static constexpr std::string_view kTable = "frames";
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<std::string>{.name = "rgb", .member_dir = "rgb/"},
      Column<std::string>{.name = "depth", .member_dir = "depth/"}};
  static Row ToRow(const Record& r) { return {r.t, r.rgb_ref, r.depth_ref}; }
  static Record FromRow(Row r) {
    auto& [t, rgb, depth] = r;
    return {t, std::move(rgb), std::move(depth)};
  }

  using StoredRecord = StoredFrame;
  using StoredRow = std::
      tuple<Time, int64_t, std::string, std::string, std::string, std::string>;
  static constexpr std::tuple kStoredColumns{
      kTimeColumn,
      Column<int64_t>{
          .name = "idx", .check = CheckFrameIndex, .sql_check = "idx >= 0"},
      Column<std::string>{.name = "rgb_sha256"},
      Column<std::string>{.name = "depth_sha256"},
      Column<std::string>{.name = "rgb_name"},
      Column<std::string>{.name = "depth_name"}};
  // A frame's index is unique within its survey; the images' keys are looked
  // up when a frame store object may be removed.
  static constexpr std::string_view kSqlUnique = "idx";
  static constexpr std::string_view kSqlLookups[] = {"rgb_sha256",
                                                     "depth_sha256"};
  static StoredRow ToStoredRow(const StoredRecord& f) {
    return {
        f.t, f.index, f.rgb_sha256, f.depth_sha256, f.rgb_name, f.depth_name};
  }
  static StoredRecord FromStoredRow(StoredRow r) {
    auto& [t, index, rgb_sha256, depth_sha256, rgb_name, depth_name] = r;
    return {index,
            t,
            std::move(rgb_sha256),
            std::move(depth_sha256),
            std::move(rgb_name),
            std::move(depth_name)};
  }
};

// wifi.csv: one row per access point heard; consecutive rows of one time are
// one scan.
struct Wifi {
  using Record = WifiScan;
  using Item = WifiReading;
  using Row =
      std::tuple<Time, Bssid, std::string, int, double, std::optional<double>>;
  static constexpr std::string_view kName = "wifi";
  static constexpr std::string_view kMember = "wifi.csv";
  static constexpr std::string_view kTable = "wifi_scans";
  static constexpr std::string_view kItemTable = "wifi_readings";
  static constexpr std::string_view kItemParent = "scan";
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<Bssid>{.name = "bssid",
                    .sql_check = "bssid BETWEEN 0 AND 281474976710655"},
      Column<std::string>{.name = "ssid"},
      Column<int>{.name = "freq_mhz", .check = CheckFrequency},
      Column<double>{.name = "rssi_dbm", .check = CheckRssi},
      Column<std::optional<double>>{.name = "noise_dbm", .check = CheckNoise}};
  static Row ToRow(Time t, const Item& r) {
    return {t, r.bssid, r.ssid, r.freq_mhz, r.rssi_dbm, r.noise_dbm};
  }
  static Item ItemFromRow(Row r) {
    auto& [t, bssid, ssid, freq_mhz, rssi_dbm, noise_dbm] = r;
    return {bssid, std::move(ssid), freq_mhz, rssi_dbm, noise_dbm};
  }
  static std::vector<Item>& Items(Record& scan) { return scan.readings; }
  static const std::vector<Item>& Items(const Record& scan) {
    return scan.readings;
  }
  // An access point is heard once per scan.
  static std::optional<FieldError> CheckItem(const Record& scan,
                                             const Item& reading);
  // The statistics count distinct access points.
  static uint64_t DistinctKey(const Item& r) { return r.bssid.bits(); }
  static constexpr DistinctCount kDistinctCount{"distinct_bssids", "bssid"};
};

// sonar.csv: sonar echoes; several sensors may fire at one time.
struct Sonar {
  using Record = SonarReading;
  using Row = std::tuple<Time, int, double>;
  static constexpr std::string_view kName = "sonar";
  static constexpr std::string_view kMember = "sonar.csv";
  static constexpr std::string_view kTable = "sonar";
  static constexpr bool kEqualTimes = true;
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<int>{.name = "sensor", .check = CheckSonarSensor},
      Column<double>{.name = "range_m", .check = CheckSonarRange}};
  static Row ToRow(const Record& r) { return {r.t, r.sensor, r.range_m}; }
  static Record FromRow(Row r) {
    return {std::get<0>(r), std::get<1>(r), std::get<2>(r)};
  }
};

// wheel_encoders.csv: a differential-drive robot's cumulative ticks.
struct WheelEncoders {
  using Record = WheelEncoderSample;
  using Row = std::tuple<Time, int64_t, int64_t>;
  static constexpr std::string_view kName = "wheel_encoders";
  static constexpr std::string_view kMember = "wheel_encoders.csv";
  static constexpr std::string_view kTable = "wheel_encoders";
  static constexpr std::tuple kColumns{kTimeColumn,
                                       Column<int64_t>{.name = "left_ticks"},
                                       Column<int64_t>{.name = "right_ticks"}};
  static Row ToRow(const Record& r) {
    return {r.t, r.left_ticks, r.right_ticks};
  }
  static Record FromRow(Row r) {
    return {std::get<0>(r), std::get<1>(r), std::get<2>(r)};
  }
};

// scans.csv: planar laser scans, the beams' ranges space-separated.
struct Scans {
  using Record = Scan2d;
  using Row = std::tuple<Time, double, double, double, std::vector<float>>;
  static constexpr std::string_view kName = "scans";
  static constexpr std::string_view kMember = "scans.csv";
  static constexpr std::string_view kTable = "scans";
  static constexpr std::tuple kColumns{
      kTimeColumn,
      Column<double>{.name = "angle_min_rad", .check = CheckAngleMin},
      Column<double>{.name = "angle_increment_rad",
                     .check = CheckAngleIncrement},
      Column<double>{.name = "max_range_m", .check = CheckMaxRange},
      Column<std::vector<float>>{.name = "ranges_m",
                                 .check = CheckBeams,
                                 .sql_name = "ranges",
                                 .sql_check = "length(ranges) % 4 = 0"}};
  static Row ToRow(const Record& s) {
    return {
        s.t, s.angle_min_rad, s.angle_increment_rad, s.max_range_m, s.ranges_m};
  }
  static Record FromRow(Row r) {
    auto& [t, angle_min, increment, max_range, ranges] = r;
    return {t, angle_min, increment, max_range, std::move(ranges)};
  }
  // The beams must not span more than a turn either way.
  static std::optional<FieldError> CheckRow(const Row& row);
};

// groundtruth.csv: reference poses (simulation, motion capture).
struct GroundTruth {
  using Record = GroundTruthPose;
  using Row =
      std::tuple<Time, double, double, double, double, double, double, double>;
  static constexpr std::string_view kName = "groundtruth";
  static constexpr std::string_view kMember = "groundtruth.csv";
  static constexpr std::string_view kTable = "groundtruth";
  static constexpr std::tuple kColumns{kTimeColumn,
                                       Column<double>{.name = "x_m"},
                                       Column<double>{.name = "y_m"},
                                       Column<double>{.name = "z_m"},
                                       Column<double>{.name = "qx"},
                                       Column<double>{.name = "qy"},
                                       Column<double>{.name = "qz"},
                                       Column<double>{.name = "qw"}};
  static Row ToRow(const Record& p) {
    const auto& t = p.reference_T_body.translation();
    const auto& q = p.reference_T_body.rotation();
    return {p.t, t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
  }
  // The quaternion goes through Rigid3d's constructor, which normalises it.
  static Record FromRow(Row r) {
    auto [t, x, y, z, qx, qy, qz, qw] = r;
    return {
        t,
        Rigid3d(Eigen::Vector3d(x, y, z), Eigen::Quaterniond(qw, qx, qy, qz))};
  }
  // The quaternion must be a rotation (unit norm within 1e-3).
  static std::optional<FieldError> CheckRow(const Row& row);
  // A stored quaternion of zero cannot be normalised: kDataLoss.
  static Status CheckStored(const Row& row);
};

// The streams of bundle format v1 and of the store, in the bundle writer's
// member order.
using BuiltinStreams = StreamList<Commands,
                                  Odometry,
                                  OdometryPoses,
                                  Frames,
                                  Wifi,
                                  Sonar,
                                  WheelEncoders,
                                  Scans,
                                  GroundTruth>;

}  // namespace rfs::streams

#endif  // RFS_CORE_STREAMS_H_
