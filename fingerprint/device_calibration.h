#ifndef RFS_FINGERPRINT_DEVICE_CALIBRATION_H_
#define RFS_FINGERPRINT_DEVICE_CALIBRATION_H_

#include <deque>
#include <utility>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "fingerprint/localizer.h"

namespace rfs::fingerprint {

// Learning a phone's levels online from its own queries (nobody calibrates
// a visitor's phone): each query the device sends is compared with the map
// by Localizer::EstimateOffset, which matches by the differences of its
// readings, not their levels; the APs both it and the best site heard give
// pairs (site mean, query reading). The device's correction is fitted to its
// recent queries: the offset that matches them best together (the least sum
// of their cost curves, so that a query whose pattern a wrong offset fits
// too is outvoted) and, with enough spread of levels, the gain by least
// squares over the pairs, both bounded.
struct CalibrationOptions {
  // The fit uses the pairs of this many recent queries (older ones are
  // forgotten: a phone's levels drift with its case, its battery, the hand
  // that holds it). Raising it steadies the estimate, lowering it follows
  // changes faster.
  int history_queries = 20;
  // Until this many queries were seen the correction stays the identity
  // (one query's offset scatters by 1-2 dB).
  int min_queries = 3;
  // Bounds of the correction.
  double max_offset_db = 15;
  double min_gain = 0.7;
  double max_gain = 1.4;
  // Fit the gain too, once the pairs span this many dB of site levels
  // (a narrow span cannot tell a gain from an offset).
  bool fit_gain = true;
  double min_gain_span_db = 20;
  // The fit leaves out pairs whose expected reading lies within this much
  // of the device's weakest reading: its detection threshold cuts off the
  // low draws there, so those that were heard read high and would flatten
  // the gain.
  double censor_margin_db = 6;
  // A query whose best site matches worse than this (mean squared residual,
  // dB^2) teaches nothing: it is off the map or hears too little.
  double max_match_cost_db2 = 40;

  // InvalidArgument naming the field.
  Status Validate() const;
};

// What a device's calibration holds.
struct CalibrationState {
  LevelCorrection correction;  // The identity until min_queries were seen.
  // Whether it has: until then a query is better aligned on its own
  // (LocateOptions::align_offset).
  bool calibrated = false;
  int queries = 0;  // Learned from, in the history.
  int pairs = 0;
  bool gain_fitted = false;
};

// Not thread-safe (it holds the device's history); a server keeps one per
// device behind its own lock.
class DeviceCalibrator {
 public:
  // InvalidArgument for bad options.
  static StatusOr<DeviceCalibrator> Create(
      const CalibrationOptions& options = {});

  // Learns from one query window as the device sent it (uncorrected)
  // against `localizer`'s map. A query no site matches well enough is
  // ignored (returns false); errors as EstimateOffset for a malformed one.
  StatusOr<bool> Observe(const Localizer& localizer,
                         const std::vector<WifiScan>& window);
  // The same from the query's EstimateOffset made elsewhere (a server
  // estimates outside the lock that guards the calibrator).
  bool Learn(OffsetEstimate estimate, const std::vector<WifiScan>& window);

  const CalibrationState& state() const { return state_; }
  // Forgets everything learned.
  void Reset();

 private:
  explicit DeviceCalibrator(const CalibrationOptions& options)
      : options_(options) {}
  void Fit();

  CalibrationOptions options_;
  struct Query {
    double offset_db = 0;
    double weakest_dbm = 0;  // Its weakest reading.
    std::vector<std::pair<double, double>> pairs;
    std::vector<double> cost_by_offset_db;
  };
  std::deque<Query> history_;
  CalibrationState state_;
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_DEVICE_CALIBRATION_H_
