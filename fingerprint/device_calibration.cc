#include "fingerprint/device_calibration.h"

#include <algorithm>
#include <cmath>

namespace rfs::fingerprint {

StatusOr<DeviceCalibrator> DeviceCalibrator::Create(
    const CalibrationOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  return DeviceCalibrator(options);
}

void DeviceCalibrator::Reset() {
  history_.clear();
  state_ = CalibrationState();
}

StatusOr<bool> DeviceCalibrator::Observe(const Localizer& localizer,
                                         const std::vector<WifiScan>& window) {
  StatusOr<OffsetEstimate> estimate = localizer.EstimateOffset(window);
  if (!estimate.ok()) {
    if (estimate.status().code() == StatusCode::kFailedPrecondition)
      return false;
    return estimate.status();
  }
  return Learn(std::move(*estimate), window);
}

bool DeviceCalibrator::Learn(OffsetEstimate estimate,
                             const std::vector<WifiScan>& window) {
  if (!(estimate.cost_db2 <= options_.max_match_cost_db2)) return false;
  if (estimate.likelihood.per_scan.empty()) return false;
  double weakest = 0;
  for (const WifiScan& scan : window) {
    for (const WifiReading& r : scan.readings)
      weakest = std::min(weakest, r.rssi_dbm);
  }
  // A map of another grid (the server swapped maps): start again.
  if (!history_.empty() &&
      !history_.front().likelihood.SameGrid(estimate.likelihood))
    history_.clear();
  history_.push_back({weakest,
                      static_cast<int>(estimate.pairs.size()),
                      std::move(estimate.likelihood)});
  while (static_cast<int>(history_.size()) > options_.history_queries)
    history_.pop_front();
  Fit();
  return true;
}

namespace {

// The vertex of the parabola through (-1, a), (0, b), (1, c), within half a
// step of 0 (b the largest).
double VertexOf(double a, double b, double c) {
  const double curvature = a - 2 * b + c;
  if (!(curvature < 0)) return 0;
  return std::clamp(0.5 * (a - c) / curvature, -0.5, 0.5);
}

}  // namespace

void DeviceCalibrator::Fit() {
  state_.queries = static_cast<int>(history_.size());
  state_.pairs = 0;
  for (const Query& q : history_) state_.pairs += q.pairs;
  state_.gain_fitted = false;
  state_.calibrated = state_.queries >= options_.min_queries;
  if (!state_.calibrated) {
    state_.correction = LevelCorrection();
    return;
  }
  // The log posterior over the grid: the queries' log-likelihoods and the
  // prior, over the cells within the bounds (the gain 1 row alone without
  // fit_gain).
  const OffsetLikelihood& grid = history_.front().likelihood;
  const int no = grid.offsets, ng = grid.gains;
  auto offset_of = [&](int i) {
    return grid.first_offset_db + i * grid.offset_step_db;
  };
  auto gain_of = [&](int j) { return grid.first_gain + j * grid.gain_step; };
  auto inside = [&](int i, int j) {
    if (i < 0 || i >= no || j < 0 || j >= ng) return false;
    const double g = gain_of(j);
    if (!options_.fit_gain) return std::abs(g - 1) < 0.5 * grid.gain_step;
    return std::abs(offset_of(i)) <= options_.max_offset_db + 1e-9 &&
           g >= options_.min_gain - 1e-9 && g <= options_.max_gain + 1e-9;
  };
  std::vector<double> post(static_cast<size_t>(no) * ng, 0.0);
  int best_i = -1, best_j = -1;
  for (int j = 0; j < ng; ++j) {
    for (int i = 0; i < no; ++i) {
      if (!inside(i, j)) continue;
      const size_t k = static_cast<size_t>(j) * no + i;
      const double zo = offset_of(i) / options_.prior_offset_std_db;
      const double zg = (gain_of(j) - 1) / options_.prior_gain_std;
      double sum = -0.5 * (zo * zo + zg * zg);
      for (const Query& q : history_) sum += q.likelihood.per_scan[k];
      post[k] = sum;
      if (best_i < 0 || sum > post[static_cast<size_t>(best_j) * no + best_i]) {
        best_i = i;
        best_j = j;
      }
    }
  }
  LevelCorrection c;
  if (best_i >= 0) {
    auto at = [&](int i, int j) {
      return post[static_cast<size_t>(j) * no + i];
    };
    double di = 0, dj = 0;
    if (inside(best_i - 1, best_j) && inside(best_i + 1, best_j))
      di = VertexOf(
          at(best_i - 1, best_j), at(best_i, best_j), at(best_i + 1, best_j));
    if (inside(best_i, best_j - 1) && inside(best_i, best_j + 1))
      dj = VertexOf(
          at(best_i, best_j - 1), at(best_i, best_j), at(best_i, best_j + 1));
    c.offset_db = std::clamp(offset_of(best_i) + di * grid.offset_step_db,
                             -options_.max_offset_db,
                             options_.max_offset_db);
    c.gain = options_.fit_gain
                 ? std::clamp(gain_of(best_j) + dj * grid.gain_step,
                              options_.min_gain,
                              options_.max_gain)
                 : 1.0;
    state_.gain_fitted = options_.fit_gain;
  }
  // The device's floor in the scanner's levels (see LevelCorrection).
  double floor = 0;
  for (const Query& q : history_) floor = std::min(floor, q.weakest_dbm);
  c.floor_dbm = (floor + 60 - c.offset_db) / c.gain - 60;
  state_.correction = c;
}

}  // namespace rfs::fingerprint
