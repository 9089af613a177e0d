// A device's level offset against the map: the nearest site's mean RSSI
// differences (with misses and the device's threshold), the censoring-aware
// likelihood of the query over offset and gain at its best sites, and the
// level correction they give; per-device calibration builds on them.
#include <algorithm>
#include <cmath>
#include <numbers>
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
      r.rssi_dbm = std::clamp(
          std::round((r.rssi_dbm + 60 - offset_db) / gain - 60), -150.0, 0.0);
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
  double weakest_reading = kInf;
  for (const WifiScan& scan : window) {
    aps.resize(scan.readings.size());
    for (size_t i = 0; i < scan.readings.size(); ++i) {
      aps[i] = map.FindAccessPoint(scan.readings[i].bssid);
      weakest_reading = std::min(weakest_reading, scan.readings[i].rssi_dbm);
    }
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
  std::vector<float> site_only;
  std::vector<std::pair<double, int>> ranked;  // (cost, site)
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
    // ones the query did not (above the query's threshold after delta).
    const int query_only = static_cast<int>(heard.size()) - common;
    site_only.clear();
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      if (std::isfinite(q[c.entry_ap[e]])) continue;
      if (c.entry_heard_fraction[e] >= o.min_heard_fraction)
        site_only.push_back(c.entry_rssi_dbm[e]);
    }
    const double level = weakest + o.threshold_margin_db - delta;
    const int misses =
        query_only + static_cast<int>(std::count_if(
                         site_only.begin(), site_only.end(), [&](float r) {
                           return r >= level;
                         }));
    const double spread =
        sum2 - 2 * delta * sum + levelled * delta * delta;  // sum (d - delta)^2
    const double cost =
        (std::max(0.0, spread) + p2 * misses) / (levelled + misses);
    ranked.push_back({cost, static_cast<int>(s)});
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
  const size_t m =
      std::min(ranked.size(), static_cast<size_t>(o.likelihood_sites));
  std::partial_sort(ranked.begin(), ranked.begin() + m, ranked.end());
  std::vector<int> sites;
  for (size_t i = 0; i < m; ++i) sites.push_back(ranked[i].second);
  best.likelihood = LikelihoodOf(heard, acc.scans(), weakest_reading, sites);
  return best;
}

namespace {

// The standard normal CDF, tabulated (the likelihood grid evaluates it for
// every site AP and cell).
double NormalCdf(double z) {
  constexpr double kRange = 8, kPerUnit = 32;
  constexpr int kSize = static_cast<int>(2 * kRange * kPerUnit) + 1;
  static const std::vector<double> table = [] {
    std::vector<double> t(kSize);
    for (int i = 0; i < kSize; ++i)
      t[i] = 0.5 * std::erfc(-(i / kPerUnit - kRange) / std::numbers::sqrt2);
    return t;
  }();
  const double x = (std::clamp(z, -kRange, kRange) + kRange) * kPerUnit;
  const int i = std::min(static_cast<int>(x), kSize - 2);
  const double w = x - i;
  return table[i] + w * (table[i + 1] - table[i]);
}

}  // namespace

bool OffsetLikelihood::SameGrid(const OffsetLikelihood& other) const {
  return first_offset_db == other.first_offset_db &&
         offset_step_db == other.offset_step_db && offsets == other.offsets &&
         first_gain == other.first_gain && gain_step == other.gain_step &&
         gains == other.gains;
}

OffsetLikelihood Localizer::Compiled::LikelihoodOf(
    const std::vector<ApFingerprint>& heard,
    double scans,
    double weakest_dbm,
    const std::vector<int>& sites) const {
  const Compiled& c = *this;
  const OffsetOptions& o = c.options.offset;
  OffsetLikelihood out;
  const int grid = static_cast<int>(std::floor(o.max_offset_db));
  out.first_offset_db = -grid;
  out.offset_step_db = 1;
  out.offsets = 2 * grid + 1;
  out.first_gain = o.min_gain;
  out.gain_step = o.gain_step;
  out.gains = static_cast<int>(
                  std::floor((o.max_gain - o.min_gain) / o.gain_step + 1e-9)) +
              1;
  const size_t cells = static_cast<size_t>(out.offsets) * out.gains;
  // In levels + 60 dB (the gain's pivot): the query's per-AP sums.
  struct Ap {
    double h = 0, s1 = 0, s2 = 0, mean = 0;
  };
  std::vector<int> slot(c.map.access_points.size(), -1);
  std::vector<Ap> qa(heard.size());
  double heard_readings = 0;
  for (size_t i = 0; i < heard.size(); ++i) {
    const ApFingerprint& fp = heard[i];
    slot[fp.ap] = static_cast<int>(i);
    const double u = fp.mean_rssi_dbm + 60;
    qa[i] = {fp.heard,
             fp.heard * u,
             fp.heard * (fp.std_rssi_db * fp.std_rssi_db + u * u),
             u};
    heard_readings += fp.heard;
  }
  // Per cell: 1 / gain, and the censoring level in the scanner's levels
  // (+60): the device's threshold or the map's weakest level, the higher.
  std::vector<double> inv_g(cells), censor(cells), offset(cells);
  for (int j = 0; j < out.gains; ++j) {
    const double g = out.first_gain + j * out.gain_step;
    for (int i = 0; i < out.offsets; ++i) {
      const size_t k = static_cast<size_t>(j) * out.offsets + i;
      offset[k] = out.first_offset_db + i * out.offset_step_db;
      inv_g[k] = 1 / g;
      censor[k] = std::max((weakest_dbm - 0.5 + 60 - offset[k]) / g,
                           c.weakest_dbm - 0.5 + 60);
    }
  }
  const double half_ln_2pi = 0.5 * std::log(2 * std::numbers::pi);
  std::vector<double> mix(cells, -kInf), ll(cells);
  for (const int s : sites) {
    // The query's APs the site never heard: the unheard density.
    double query_only = heard_readings;
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const int q = slot[c.entry_ap[e]];
      if (q >= 0) query_only -= qa[q].h;
    }
    for (size_t k = 0; k < cells; ++k)
      ll[k] = query_only *
              (std::log(o.unheard_density_per_db) + std::log(inv_g[k]));
    for (uint32_t e = c.site_begin[s]; e < c.site_begin[s + 1]; ++e) {
      const double f = std::clamp<double>(c.entry_heard_fraction[e], 0, 1);
      const double mu = c.entry_rssi_dbm[e] + 60;
      const double sd = c.entry_std_db[e];
      const double var = sd * sd + o.extra_std_db * o.extra_std_db;
      const double inv_sigma = 1 / std::sqrt(var);
      const int qi = slot[c.entry_ap[e]];
      // The probability that a scan of the device did not hear the AP.
      auto ln_missed = [&](size_t k) {
        return std::log(std::max(
            1e-9, (1 - f) + f * NormalCdf((censor[k] - mu) * inv_sigma)));
      };
      if (qi < 0) {
        for (size_t k = 0; k < cells; ++k) ll[k] += scans * ln_missed(k);
        continue;
      }
      const Ap& a = qa[qi];
      const double ln_heard =
          std::log(std::max(f, 1e-9)) + std::log(inv_sigma) - half_ln_2pi;
      for (size_t k = 0; k < cells; ++k) {
        // sum over the heard scans of ((u - offset) / g - mu)^2.
        const double d1 = a.s1 - a.h * offset[k];
        const double d2 =
            a.s2 - 2 * offset[k] * a.s1 + a.h * offset[k] * offset[k];
        const double sq =
            d2 * inv_g[k] * inv_g[k] - 2 * mu * d1 * inv_g[k] + a.h * mu * mu;
        ll[k] += a.h * (ln_heard + std::log(inv_g[k])) -
                 0.5 * std::max(0.0, sq) * inv_sigma * inv_sigma;
        if (scans > a.h) ll[k] += (scans - a.h) * ln_missed(k);
      }
    }
    for (size_t k = 0; k < cells; ++k) {
      const double hi = std::max(mix[k], ll[k]);
      mix[k] = hi + std::log(std::exp(mix[k] - hi) + std::exp(ll[k] - hi));
    }
  }
  out.per_scan.resize(cells);
  const double ln_m = std::log(static_cast<double>(sites.size()));
  for (size_t k = 0; k < cells; ++k)
    out.per_scan[k] = (mix[k] - ln_m) / std::max(1.0, scans);
  return out;
}

}  // namespace rfs::fingerprint
