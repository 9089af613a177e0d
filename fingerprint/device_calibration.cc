#include "fingerprint/device_calibration.h"

#include <algorithm>
#include <cmath>

namespace rfs::fingerprint {

Status CalibrationOptions::Validate() const {
  if (history_queries < 1 || history_queries > 10000)
    return InvalidArgumentError("must be within [1, 10000]", "history_queries");
  if (min_queries < 1 || min_queries > history_queries)
    return InvalidArgumentError("must be within [1, history_queries]",
                                "min_queries");
  if (!(max_offset_db >= 0 && max_offset_db <= 60))
    return InvalidArgumentError("must be within [0, 60] dB", "max_offset_db");
  if (!(min_gain > 0 && min_gain <= 1 && max_gain >= 1 && max_gain <= 10))
    return InvalidArgumentError("need 0 < min_gain <= 1 <= max_gain <= 10",
                                "min_gain");
  if (!(min_gain_span_db > 0 && min_gain_span_db <= 150))
    return InvalidArgumentError("must be within (0, 150] dB",
                                "min_gain_span_db");
  if (!(censor_margin_db >= 0 && censor_margin_db <= 50))
    return InvalidArgumentError("must be within [0, 50] dB",
                                "censor_margin_db");
  if (!(max_match_cost_db2 > 0))
    return InvalidArgumentError("must be positive", "max_match_cost_db2");
  return Status::Ok();
}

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
  double weakest = 0;
  for (const WifiScan& scan : window) {
    for (const WifiReading& r : scan.readings)
      weakest = std::min(weakest, r.rssi_dbm);
  }
  history_.push_back({estimate.offset_db,
                      weakest,
                      std::move(estimate.pairs),
                      std::move(estimate.cost_by_offset_db)});
  while (static_cast<int>(history_.size()) > options_.history_queries)
    history_.pop_front();
  Fit();
  return true;
}

void DeviceCalibrator::Fit() {
  state_.queries = static_cast<int>(history_.size());
  state_.pairs = 0;
  for (const Query& q : history_)
    state_.pairs += static_cast<int>(q.pairs.size());
  state_.gain_fitted = false;
  state_.calibrated = state_.queries >= options_.min_queries;
  if (!state_.calibrated) {
    state_.correction = LevelCorrection();
    return;
  }
  // The offset: the least sum of the queries' cost curves (whole dB),
  // refined by the parabola through it and its neighbours.
  const size_t n = history_.front().cost_by_offset_db.size();
  std::vector<double> total(n, 0.0);
  for (const Query& q : history_) {
    for (size_t i = 0; i < n && i < q.cost_by_offset_db.size(); ++i)
      total[i] += std::isfinite(q.cost_by_offset_db[i])
                      ? q.cost_by_offset_db[i]
                      : options_.max_match_cost_db2;
  }
  const size_t best = static_cast<size_t>(
      std::min_element(total.begin(), total.end()) - total.begin());
  double offset = static_cast<double>(best) - static_cast<double>(n / 2);
  if (best > 0 && best + 1 < n) {
    const double a = total[best - 1], b = total[best], c = total[best + 1];
    const double curvature = a - 2 * b + c;
    if (curvature > 0) offset += 0.5 * (a - c) / curvature;
  }
  LevelCorrection c;
  c.offset_db =
      std::clamp(offset, -options_.max_offset_db, options_.max_offset_db);
  // The gain: least squares of (query + 60) on (site + 60) over the pairs
  // within 10 dB of the offset line (the rest are mismatches) and clear of
  // the device's threshold, when their site levels span enough.
  if (options_.fit_gain) {
    double floor = 0;
    for (const Query& q : history_) floor = std::min(floor, q.weakest_dbm);
    double lo = 1e9, hi = -1e9;
    double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
    for (const Query& q : history_) {
      for (const auto& [site, query] : q.pairs) {
        const double x = site + 60, y = query + 60;
        if (std::abs(y - x - c.offset_db) > 10) continue;
        if (site + c.offset_db < floor + options_.censor_margin_db) continue;
        lo = std::min(lo, site);
        hi = std::max(hi, site);
        n += 1;
        sx += x;
        sy += y;
        sxx += x * x;
        sxy += x * y;
      }
    }
    const double det = n * sxx - sx * sx;
    if (hi - lo >= options_.min_gain_span_db && det > 0) {
      const double g = std::clamp(
          (n * sxy - sx * sy) / det, options_.min_gain, options_.max_gain);
      c.gain = g;
      c.offset_db = std::clamp(
          (sy - g * sx) / n, -options_.max_offset_db, options_.max_offset_db);
      state_.gain_fitted = true;
    }
  }
  // The device's floor in the scanner's levels (see LevelCorrection).
  double floor = 0;
  for (const Query& q : history_) floor = std::min(floor, q.weakest_dbm);
  c.floor_dbm = (floor + 60 - c.offset_db) / c.gain - 60;
  state_.correction = c;
}

}  // namespace rfs::fingerprint
