#ifndef RFS_FINGERPRINT_TESTING_SYNTHETIC_H_
#define RFS_FINGERPRINT_TESTING_SYNTHETIC_H_

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "core/records.h"
#include "core/time.h"
#include "fingerprint/fingerprint_map.h"
#include "fingerprint/map_builder.h"

namespace rfs::fingerprint::testing {

// A toy radio for unit tests and benchmarks: log-distance path loss from
// point APs, Gaussian noise per reading, a sensitivity floor. BSSIDs are
// 02:00:00:00:hh:ll by AP index.
struct SyntheticRadio {
  std::vector<Eigen::Vector2d> aps_m;
  double rssi_at_1m_dbm = -35;
  double path_loss_exponent = 3.0;
  double noise_std_db = 2.0;
  double sensitivity_dbm = -95;
};

Bssid SyntheticApBssid(size_t index);

// APs spread uniformly over [0, width] x [0, height], from a seed.
SyntheticRadio RandomRadio(int aps,
                           double width_m,
                           double height_m,
                           uint64_t seed);

// One scan at a position; readings rounded to whole dBm.
WifiScan SyntheticScan(const SyntheticRadio& radio,
                       Time t,
                       const Eigen::Vector2d& position_m,
                       std::mt19937_64& rng);

// A straight path from a to b at speed, poses at rate_hz, from t0.
std::vector<StampedPose2d> StraightPath(const Eigen::Vector2d& a_m,
                                        const Eigen::Vector2d& b_m,
                                        double speed_mps,
                                        Time t0,
                                        double rate_hz);

// Scans every period_s along a trajectory (positions interpolated).
std::vector<WifiScan> ScansAlong(const SyntheticRadio& radio,
                                 const std::vector<StampedPose2d>& path,
                                 double period_s,
                                 uint64_t seed);

// A map of `sites` sites on a grid covering the radio's area, each built
// from `scans_per_site` scans at its position (for benchmarks; it keeps no
// scan fingerprints, which the one-floor benchmarks do not use).
FingerprintMap GridMap(const SyntheticRadio& radio,
                       int sites,
                       double width_m,
                       double height_m,
                       int scans_per_site,
                       uint64_t seed);

// A toy campus for benchmarks: `buildings` buildings of `floors` floors,
// each floor 60 m x 20 m (buildings 80 m apart along x, floors 3.5 m
// apart), with `aps_per_floor` APs at random on each. A reading is the
// toy radio's log-distance loss over the 3D distance, less 18 dB a floor
// between and 24 dB between buildings (two outer walls), with its noise.
struct SyntheticCampus {
  int buildings = 3;
  int floors = 4;
  double floor_height_m = 3.5;
  double floor_loss_db = 18;
  double building_loss_db = 24;
  SyntheticRadio radio;  // Path loss, noise, sensitivity; aps_m unused.
  std::vector<Eigen::Vector3d> aps_m;  // Absolute heights.
  std::vector<int> ap_building;
};
SyntheticCampus RandomCampus(int buildings,
                             int floors,
                             int aps_per_floor,
                             uint64_t seed);
// A scan at `position_m` (z absolute) in `building`.
WifiScan CampusScan(const SyntheticCampus& campus,
                    Time t,
                    const Eigen::Vector3d& position_m,
                    int building,
                    std::mt19937_64& rng);
// A campus map as the robot would survey it: on every floor of every
// building, corridors along x 2 m apart driven at 0.23 m/s with a scan a
// second (BuildFingerprintMap's defaults: a site every metre), enough of
// them for at least `sites` sites in all, the floors' maps combined.
FingerprintMap CampusMap(const SyntheticCampus& campus,
                         int sites,
                         uint64_t seed);

}  // namespace rfs::fingerprint::testing

#endif  // RFS_FINGERPRINT_TESTING_SYNTHETIC_H_
