#ifndef RFS_FINGERPRINT_DEVICE_CALIBRATION_H_
#define RFS_FINGERPRINT_DEVICE_CALIBRATION_H_

#include <deque>
#include <utility>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/status.h"
#include "fingerprint/localizer.h"

namespace rfs::fingerprint {

// Learning a phone's levels online from its own queries (nobody calibrates
// a visitor's phone): each query the device sends is compared with the map
// by Localizer::EstimateOffset, which finds the sites whose pattern it
// matches by the differences of its readings, not their levels, and the
// likelihood of its readings there under each offset and gain of a grid
// (censoring by the device's threshold and the map's included). The
// device's correction is the most likely transfer for its recent queries
// together (the sum of their log-likelihoods, so that a query a wrong
// offset fits too is outvoted) under a Gaussian prior about the identity,
// refined between grid cells by a parabola, and bounded.
struct CalibrationOptions {
  // The fit uses this many recent queries (older ones are forgotten: a
  // phone's levels drift with its case, its battery, the hand that holds
  // it). Raising it steadies the estimate, lowering it follows changes
  // faster.
  int history_queries = 20;
  // Until this many queries were seen the correction stays the identity
  // (one query's offset scatters by 1-2 dB).
  int min_queries = 3;
  // Bounds of the correction (within the localizer's OffsetOptions grid).
  double max_offset_db = 15;
  double min_gain = 0.7;
  double max_gain = 1.4;
  // Fit the gain too (else it stays 1).
  bool fit_gain = true;
  // The prior's spreads about offset 0 and gain 1: lowering them shrinks
  // the correction toward the identity (a phone read like the scanner
  // keeps its levels), raising them lets fewer queries move it. Chosen on
  // the development splits (docs/algorithms.md).
  double prior_offset_std_db = 4;
  double prior_gain_std = 0.1;
  // A query whose best site matches worse than this (mean squared residual,
  // dB^2) teaches nothing: it is off the map or hears too little.
  double max_match_cost_db2 = 40;

  // The options' one description (fingerprint/localizer_options.cc).
  static const OptionSchema<CalibrationOptions>& Schema();
  // InvalidArgument naming the field ("history_queries"): the schema's
  // ranges, then min_queries against history_queries.
  Status Validate() const;
};

// What a device's calibration holds.
struct CalibrationState {
  LevelCorrection correction;  // The identity until min_queries were seen.
  // Whether it has: until then a query is better aligned on its own
  // (LocateOptions::align_offset).
  bool calibrated = false;
  int queries = 0;  // Learned from, in the history.
  // APs both the queries of the history and their best sites heard.
  int pairs = 0;
  bool gain_fitted = false;  // Fitted (fit_gain and calibrated).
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
    double weakest_dbm = 0;  // Its weakest reading.
    int pairs = 0;
    OffsetLikelihood likelihood;
  };
  std::deque<Query> history_;
  CalibrationState state_;
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_DEVICE_CALIBRATION_H_
