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
// from `scans_per_site` scans at its position (for benchmarks).
FingerprintMap GridMap(const SyntheticRadio& radio,
                       int sites,
                       double width_m,
                       double height_m,
                       int scans_per_site,
                       uint64_t seed);

}  // namespace rfs::fingerprint::testing

#endif  // RFS_FINGERPRINT_TESTING_SYNTHETIC_H_
