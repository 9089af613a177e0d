#ifndef RFS_SIM_RADIO_H_
#define RFS_SIM_RADIO_H_

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "core/time.h"
#include "sim/internal/gaussian_field.h"
#include "sim/world.h"

namespace rfs::sim {

// The WiFi model: log-distance path loss with per-wall attenuation (the
// multi-wall model of Motley and Keenan), a spatially correlated shadowing
// field per access point, temporal noise per scan, a sensitivity floor and a
// noise floor reported as NetStumbler does. The expected received power of AP
// k at receiver position x is
//   mean_k(x) = tx_k - PL0(f_k) - 10 n log10(max(d, d_min) / 1 m)
//               - min(sum of crossed walls' attenuation, max_wall_loss_db)
//               + S_k(x),
// with PL0 the free-space loss at 1 m for the AP's frequency and S_k a
// Gaussian random field (std shadowing_std_db, Gaussian correlation that falls
// to 1/e at shadowing_correlation_m) fixed by the environment seed and the AP's
// BSSID and position. A scan reads mean + N(0, temporal_noise_std_db^2),
// rounded to whole dBm, and omits APs below sensitivity_dbm or lost with
// miss_probability.
struct RadioOptions {
  // Path-loss exponent n: raising it makes signals fade faster with distance.
  double path_loss_exponent = 2.2;
  // Distances are clamped to at least this (the near field).
  double min_distance_m = 0.5;
  // Cap on summed wall losses (diffraction through doors keeps a floor under
  // the loss of many walls).
  double max_wall_loss_db = 30;
  // Shadowing field: std, correlation distance (raising it gives smoother
  // maps), and grid cell (lowering it costs memory, 0.1 MB per AP at 0.5 m).
  double shadowing_std_db = 4.0;
  double shadowing_correlation_m = 3.0;
  double shadowing_cell_m = 0.5;
  // Scan-to-scan noise of each reading.
  double temporal_noise_std_db = 2.0;
  // Readings below this are not heard (absent from the scan).
  double sensitivity_dbm = -92;
  // The noise level the scanner reports (noise_dbm), and its scan-to-scan
  // jitter; SNR = rssi_dbm - noise_dbm.
  double noise_floor_dbm = -96;
  double noise_floor_std_db = 1.0;
  // Chance that an audible AP is missing from a scan (a lost beacon).
  double miss_probability = 0.03;
  // Round RSSI and noise to whole dBm, as NetStumbler reports them.
  bool integer_dbm = true;
  // Whether scans report noise_dbm (NetStumbler does; phones and most
  // scanners of today report RSSI only).
  bool report_noise = true;

  Status Validate() const;
};

// A phone's WiFi receiver as a localiser sees it: it reports
//   rssi' = -60 + gain * (rssi + 60) + offset_db
// for a true rssi (dBm), rounded, and hears only readings at or above its
// detection threshold; it reports no noise level. Phones of different makes
// differ by several dB in all three (antennas, front ends, firmware
// calibration), which is why a fingerprint map surveyed with one scanner
// must be calibrated to another.
struct PhoneModel {
  std::string name;
  double offset_db = 0;
  double gain = 1;  // About -60 dBm.
  double detection_threshold_dbm = -92;

  // InvalidArgument naming the field ("phone.gain").
  Status Validate() const;
};

// The phones `rfsurvey simulate --phones` knows by name (docs/simulator.md):
// phone-a (the survey scanner's levels), phone-b (-8 dB), phone-c (+6 dB,
// gain 1.05), phone-d (-3 dB, gain 1.2, a -88 dBm threshold) and phone-e
// (-10 dB, gain 0.9, -85 dBm).
std::vector<PhoneModel> PhoneCatalogue();
// A catalogue name, or NAME:OFFSET_DB:GAIN:THRESHOLD_DBM for another phone.
// InvalidArgument naming the choices otherwise.
StatusOr<PhoneModel> ParsePhoneModel(std::string_view spec);

// One scan at time t from the expected received power of every AP
// (`mean_dbm[i]` for aps[i]): each AP heard draws N(0,
// temporal_noise_std_db^2) and is lost with miss_probability; readings below
// sensitivity_dbm (or, with a phone, below its threshold after its transfer)
// are not heard. The noise comes from `noise_seed` only; every AP draws its
// numbers whether heard or not, so one AP's fate never shifts another's.
WifiScan ScanFromMeans(Time t,
                       const std::vector<AccessPoint>& aps,
                       const std::vector<double>& mean_dbm,
                       const RadioOptions& options,
                       uint64_t noise_seed,
                       const PhoneModel* phone = nullptr);

// Free-space path loss at 1 m for a carrier frequency, dB (40.2 at 2437 MHz).
double FreeSpaceLossAt1mDb(int freq_mhz);

// The radio environment of one survey. Immutable and thread-safe after
// Create.
class RadioModel {
 public:
  // `access_points` may differ from world.access_points (an AP moved or
  // switched off). InvalidArgument naming the option when options are bad.
  static StatusOr<RadioModel> Create(const World& world,
                                     std::vector<AccessPoint> access_points,
                                     const RadioOptions& options,
                                     uint64_t environment_seed);

  const std::vector<AccessPoint>& access_points() const { return aps_; }
  const RadioOptions& options() const { return options_; }

  // The terms of the model for AP `ap` (index into access_points()) at a
  // receiver position (building frame, z above the floor).
  double MeanRssiDbm(size_t ap, const Eigen::Vector3d& receiver_m) const;
  double DistanceLossDb(size_t ap, const Eigen::Vector3d& receiver_m) const;
  double WallLossDb(size_t ap, const Eigen::Vector2d& receiver_m) const;
  double ShadowingDb(size_t ap, const Eigen::Vector2d& point_m) const;

  // One scan at time t: every AP heard, in access_points() order, by the
  // survey's scanner or by `phone` (ScanFromMeans).
  WifiScan Scan(Time t,
                const Eigen::Vector3d& receiver_m,
                uint64_t noise_seed,
                const PhoneModel* phone = nullptr) const;

 private:
  RadioModel() = default;

  std::vector<Wall> walls_;
  std::vector<AccessPoint> aps_;
  RadioOptions options_;
  std::vector<internal::ShadowingField> fields_;
};

}  // namespace rfs::sim

#endif  // RFS_SIM_RADIO_H_
