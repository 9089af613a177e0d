// A device's level offset against the map (the nearest site's mean RSSI
// differences, with misses and the device's threshold), and the level
// correction it gives; per-device calibration builds on both.
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::kInf;

std::vector<WifiScan> LevelCorrection::Apply(
    const std::vector<WifiScan>& window) const {
  std::vector<WifiScan> out = window;
  for (WifiScan& scan : out) {
    for (WifiReading& r : scan.readings) {
      r.rssi_dbm =
          std::clamp((r.rssi_dbm + 60 - offset_db) / gain - 60, -150.0, 0.0);
    }
  }
  return out;
}

StatusOr<OffsetEstimate> Localizer::EstimateOffset(
    const std::vector<WifiScan>& window) const {
  return c_->EstimateOffsetOf(window);
}

StatusOr<OffsetEstimate> Localizer::Compiled::EstimateOffsetOf(
    const std::vector<WifiScan>& window) const {
  const Compiled& c = *this;
  const FingerprintMap& map = c.map;
  const OffsetOptions& o = c.options.offset;
  if (window.empty()) return InvalidArgumentError("no scans", "scans");
  RFS_RETURN_IF_ERROR(ValidateScans(window, "scans"));
  // The query's mean RSSI per AP the map knows, and its weakest reading.
  SiteAccumulator acc(map.histogram);
  std::vector<int> aps;
  for (const WifiScan& scan : window) {
    aps.resize(scan.readings.size());
    for (size_t i = 0; i < scan.readings.size(); ++i)
      aps[i] = map.FindAccessPoint(scan.readings[i].bssid);
    acc.AddScan(scan, aps);
  }
  const std::vector<ApFingerprint> heard = acc.Finish();
  std::vector<double> q(map.access_points.size(), kInf);
  // Whether an AP was heard in every scan of the window (one a phone's
  // threshold hides at times is censored: only its high draws were heard).
  std::vector<char> steady(map.access_points.size(), 0);
  double weakest = kInf;
  for (const ApFingerprint& fp : heard) {
    q[fp.ap] = fp.mean_rssi_dbm;
    steady[fp.ap] = fp.heard >= acc.scans();
    weakest = std::min(weakest, fp.mean_rssi_dbm - fp.std_rssi_db);
  }
  const double p2 = o.miss_penalty_db * o.miss_penalty_db;
  OffsetEstimate best;
  best.cost_db2 = kInf;
  const int grid = static_cast<int>(std::floor(o.max_offset_db));
  best.cost_by_offset_db.assign(static_cast<size_t>(2 * grid + 1), kInf);
  std::vector<float> site_only;
  // Readings near the query's weakest are censored (a phone's threshold
  // keeps only the high draws there): they count as heard, but their
  // levels are left out of the offset.
  const double censored_below = weakest + o.threshold_margin_db;
  for (size_t s = 0; s < map.sites.size(); ++s) {
    double sum = 0, sum2 = 0;
    int common = 0, levelled = 0;
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const double v = q[c.entry_ap[e]];
      if (!std::isfinite(v)) continue;
      ++common;
      if (v < censored_below || !steady[c.entry_ap[e]]) continue;
      const double d = v - c.entry_rssi_dbm[e];
      sum += d;
      sum2 += d * d;
      ++levelled;
    }
    if (levelled < o.min_common_aps) continue;
    const double delta =
        std::clamp(sum / levelled, -o.max_offset_db, o.max_offset_db);
    // Misses: the query's APs the site never heard, and the site's strong
    // ones the query did not.
    const int query_only = static_cast<int>(heard.size()) - common;
    site_only.clear();
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      if (std::isfinite(q[c.entry_ap[e]])) continue;
      if (c.entry_heard_fraction[e] >= o.min_heard_fraction)
        site_only.push_back(c.entry_rssi_dbm[e]);
    }
    std::sort(site_only.begin(), site_only.end());
    // The site's APs at or above `level` the query did not hear.
    auto missed_above = [&](double level) {
      return static_cast<int>(
          site_only.end() -
          std::lower_bound(site_only.begin(), site_only.end(), level));
    };
    for (int g = -grid; g <= grid; ++g) {
      const int m =
          query_only + missed_above(weakest + o.threshold_margin_db - g);
      const double spread_g = sum2 - 2 * g * sum + levelled * g * g;
      double& curve = best.cost_by_offset_db[static_cast<size_t>(g + grid)];
      curve =
          std::min(curve, (std::max(0.0, spread_g) + p2 * m) / (levelled + m));
    }
    const int misses =
        query_only + missed_above(weakest + o.threshold_margin_db - delta);
    const double spread =
        sum2 - 2 * delta * sum + levelled * delta * delta;  // sum (d - delta)^2
    const double cost =
        (std::max(0.0, spread) + p2 * misses) / (levelled + misses);
    if (cost < best.cost_db2) {
      best.cost_db2 = cost;
      best.offset_db = delta;
      best.site = static_cast<int>(s);
      best.common_aps = common;
    }
  }
  if (best.site < 0) {
    return FailedPreconditionError("no site shares " +
                                       std::to_string(o.min_common_aps) +
                                       " access points with the query",
                                   "scans");
  }
  for (uint32_t e = c.site_begin[best.site]; e < c.site_begin[best.site + 1];
       ++e) {
    const double v = q[c.entry_ap[e]];
    if (std::isfinite(v) && v >= censored_below && steady[c.entry_ap[e]])
      best.pairs.push_back({c.entry_rssi_dbm[e], v});
  }
  return best;
}

}  // namespace rfs::fingerprint
