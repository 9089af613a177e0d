#include "core/streams.h"

#include <cmath>
#include <numbers>

#include "core/text.h"

namespace rfs::streams {

std::optional<std::string> CheckCumulativeDistance(const double& distance_m) {
  if (distance_m < 0) return "negative cumulative distance";
  return std::nullopt;
}

std::optional<std::string> CheckFrequency(const int& freq_mhz) {
  // 0 means unknown; otherwise the 2.4, 5 and 6 GHz bands.
  if (freq_mhz != 0 && (freq_mhz < 2400 || freq_mhz > 7125))
    return std::to_string(freq_mhz) + " MHz is not a WiFi channel frequency";
  return std::nullopt;
}

std::optional<std::string> CheckRssi(const double& rssi_dbm) {
  if (rssi_dbm < kMinRssiDbm || rssi_dbm > kMaxRssiDbm)
    return FormatDouble(rssi_dbm) + " dBm is outside [-120, 0]";
  return std::nullopt;
}

std::optional<std::string> CheckNoise(const std::optional<double>& noise_dbm) {
  if (noise_dbm && (*noise_dbm < kMinNoiseDbm || *noise_dbm > kMaxRssiDbm))
    return FormatDouble(*noise_dbm) + " dBm is outside [-150, 0]";
  return std::nullopt;
}

std::optional<std::string> CheckSonarSensor(const int& sensor) {
  if (sensor < 0 || sensor > 255) return "sensor index must be within [0, 255]";
  return std::nullopt;
}

std::optional<std::string> CheckSonarRange(const double& range_m) {
  if (range_m < 0 || range_m > kMaxRangeM)
    return "range must be within [0, 100] m";
  return std::nullopt;
}

std::optional<std::string> CheckAngleMin(const double& angle_min_rad) {
  if (std::abs(angle_min_rad) > 2 * std::numbers::pi)
    return "must be within [-2 pi, 2 pi]";
  return std::nullopt;
}

std::optional<std::string> CheckAngleIncrement(const double& increment_rad) {
  if (!(increment_rad > 0) || increment_rad > kMaxAngleIncrementRad)
    return "must be within (0, 0.5] rad";
  return std::nullopt;
}

std::optional<std::string> CheckMaxRange(const double& max_range_m) {
  if (!(max_range_m > 0) || max_range_m > kMaxRangeM)
    return "must be within (0, 100] m";
  return std::nullopt;
}

std::optional<std::string> CheckBeams(const std::vector<float>& ranges_m) {
  if (ranges_m.empty()) return "a scan needs at least one beam";
  if (ranges_m.size() > static_cast<size_t>(kMaxScanBeams))
    return "more than " + std::to_string(kMaxScanBeams) + " beams";
  for (size_t i = 0; i < ranges_m.size(); ++i) {
    if (ranges_m[i] < 0 || ranges_m[i] > kMaxRangeM)
      return "beam " + std::to_string(i) + " range outside [0, 100] m";
  }
  return std::nullopt;
}

std::optional<std::string> CheckFrameIndex(const int64_t& index) {
  if (index < 0) return "negative frame index";
  return std::nullopt;
}

std::optional<FieldError> Odometry::CheckAfter(const Row& previous,
                                               const Row& row) {
  const double before = std::get<1>(previous), now = std::get<1>(row);
  if (now >= before) return std::nullopt;
  return FieldError{"distance_m",
                    "the cumulative encoder distance decreased from " +
                        FormatDouble(before) + " to " + FormatDouble(now)};
}

std::optional<FieldError> Wifi::CheckItem(const Record& scan,
                                          const Item& reading) {
  for (const auto& r : scan.readings) {
    if (r.bssid == reading.bssid)
      return FieldError{
          "bssid", reading.bssid.ToString() + " appears twice in one scan"};
  }
  return std::nullopt;
}

std::optional<FieldError> Scans::CheckRow(const Row& row) {
  const auto& [t, angle_min, increment, max_range, ranges] = row;
  if (std::abs(angle_min + increment * (ranges.size() - 1)) >
      2 * std::numbers::pi) {
    return FieldError{"ranges_m", "the beams span more than [-2 pi, 2 pi]"};
  }
  return std::nullopt;
}

std::optional<FieldError> GroundTruth::CheckRow(const Row& row) {
  const auto& [t, x, y, z, qx, qy, qz, qw] = row;
  const double norm = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (std::abs(norm - 1) <= 1e-3) return std::nullopt;
  return FieldError{
      "qw", "the quaternion's norm is " + FormatDouble(norm) + ", not 1"};
}

Status GroundTruth::CheckStored(const Row& row) {
  const auto& [t, x, y, z, qx, qy, qz, qw] = row;
  if (qx * qx + qy * qy + qz * qz + qw * qw == 0)
    return DataLossError("stored quaternion is zero", "groundtruth");
  return Status::Ok();
}

}  // namespace rfs::streams
