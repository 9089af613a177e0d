// A query made ready for the methods: its window corrected for the device,
// the sites the caller excludes, and its per-AP statistics accumulated as a
// site's are (the smoothed distributions, mean RSSI, Gaussian sums, powed
// values).
#include <algorithm>
#include <cmath>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "fingerprint/internal/localizer_compiled.h"

namespace rfs::fingerprint {

using internal::kInf;
using internal::kLanes;
using internal::MeanPowed;
using internal::QueryAp;
using internal::QueryData;
using internal::Summarise;

std::optional<std::vector<WifiScan>> Localizer::Compiled::Corrected(
    const std::vector<WifiScan>& given, const LocateOptions& locate) const {
  // Readings weaker than the map's weakest (with a dB for rounding) say
  // nothing the map can place; copied only when there is one to drop.
  const double weakest = weakest_dbm - 1;
  bool too_weak = false;
  for (const WifiScan& s : given) {
    for (const WifiReading& r : s.readings) too_weak |= r.rssi_dbm < weakest;
  }
  if (!locate.correction && !locate.align_offset && !too_weak) {
    return std::nullopt;
  }
  std::vector<WifiScan> corrected =
      locate.correction ? locate.correction->Apply(given) : given;
  if (locate.align_offset) {
    const StatusOr<OffsetEstimate> own = EstimateOffsetOf(corrected);
    if (own.ok()) {
      corrected = LevelCorrection{own->offset_db, 1.0}.Apply(corrected);
    }
  }
  for (WifiScan& s : corrected) {
    std::erase_if(s.readings,
                  [&](const WifiReading& r) { return r.rssi_dbm < weakest; });
  }
  return corrected;
}

QueryAp Localizer::Compiled::QueryApOf(const ApFingerprint& fp,
                                       double n_q,
                                       const SmoothingOptions& smoothing,
                                       Method method) const {
  const LocalizerOptions& o = options;
  QueryAp a;
  a.ap = fp.ap;
  if (method == Method::kKl) {
    // kLanes - 1 zeros past the last bin: a padded support ending there
    // reads them (see CompileEntry).
    a.p.assign(static_cast<size_t>(bins) + kLanes, 0.0f);
    a.lnp.assign(a.p.size(), 0.0f);
    a.support = SmoothedDistribution(fp.snr_counts,
                                     fp.heard,
                                     n_q,
                                     smoothing,
                                     map.histogram.bin_width_db,
                                     std::span<float>(a.p.data(), bins + 1));
    // Outside its support a distribution is its floor: one log for all
    // of those bins (the same float std::log gives for each).
    a.lnp[0] = std::log(a.p[0]);
    for (int b = 1; b <= bins; ++b) {
      const int bin = b - 1;
      a.lnp[b] = bin >= a.support.first_bin && bin <= a.support.last_bin
                     ? std::log(a.p[b])
                     : a.support.floor_ln_p;
    }
    a.sums = Summarise(a.p.data(), a.lnp.data(), bins);
  }
  a.knn_mean_dbm =
      RssiWithNotHeard(&fp, n_q, o.knn.not_heard_rssi_dbm).mean_dbm;
  a.heard = fp.heard;
  a.heard_s1 = fp.heard * fp.mean_rssi_dbm;
  a.heard_s2 = fp.heard * (fp.std_rssi_db * fp.std_rssi_db +
                           fp.mean_rssi_dbm * fp.mean_rssi_dbm);
  const double v0 = o.horus.not_heard_rssi_dbm;
  a.all_s1 = a.heard_s1 + (n_q - fp.heard) * v0;
  a.all_s2 = a.heard_s2 + (n_q - fp.heard) * v0 * v0;
  a.powed = MeanPowed(fp.heard,
                      n_q,
                      fp.mean_rssi_dbm,
                      fp.std_rssi_db,
                      powed_min_dbm,
                      o.sorensen.exponent);
  return a;
}

StatusOr<Localizer::Compiled::Prepared> Localizer::Compiled::Prepare(
    const std::vector<WifiScan>& given,
    Method method,
    const LocateOptions& locate) const {
  const LocalizerOptions& o = options;
  RFS_RETURN_IF_ERROR(ValidateScans(given, "scans"));
  if (given.empty()) return InvalidArgumentError("no scans", "scans");
  size_t readings = 0;
  for (const WifiScan& s : given) readings += s.readings.size();
  if (readings == 0)
    return InvalidArgumentError("the window has no readings", "scans");
  const std::optional<std::vector<WifiScan>> corrected =
      Corrected(given, locate);
  const std::vector<WifiScan>& window = corrected ? *corrected : given;
  const size_t sites = map.sites.size();
  Prepared p;
  p.skip.assign(sites, 0);
  for (size_t i = 0; i < locate.excluded_sites.size(); ++i) {
    const int s = locate.excluded_sites[i];
    if (s < 0 || s >= static_cast<int>(sites))
      return InvalidArgumentError("site index out of range",
                                  "excluded_sites[" + std::to_string(i) + "]");
    p.skip[static_cast<size_t>(s)] = 1;
  }

  // The query's per-AP statistics, accumulated as a site's are.
  SiteScores& out = p.out;
  out.scans = static_cast<int>(window.size());
  SiteAccumulator acc(map.histogram);
  std::vector<Bssid> unknown;
  std::vector<int> aps;
  for (const WifiScan& scan : window) {
    aps.resize(scan.readings.size());
    for (size_t i = 0; i < scan.readings.size(); ++i) {
      aps[i] = map.FindAccessPoint(scan.readings[i].bssid);
      if (aps[i] < 0) unknown.push_back(scan.readings[i].bssid);
    }
    acc.AddScan(scan, aps);
  }
  std::sort(unknown.begin(), unknown.end());
  out.aps_unknown = static_cast<int>(
      std::unique(unknown.begin(), unknown.end()) - unknown.begin());
  const std::vector<ApFingerprint> heard = acc.Finish();
  out.aps_heard = static_cast<int>(heard.size());
  if (heard.empty()) {
    return FailedPreconditionError(
        "none of the " + std::to_string(out.aps_unknown) +
            " access points heard is in the fingerprint map",
        "scans");
  }
  int live = 0;
  for (size_t s = 0; s < sites; ++s) live += p.skip[s] ? 0 : 1;
  if (live == 0)
    return FailedPreconditionError("every site is excluded", "excluded_sites");

  QueryData& qd = p.qd;
  qd.n_q = acc.scans();
  if (locate.correction && locate.correction->floor_dbm)
    qd.site_floor_dbm = *locate.correction->floor_dbm;
  qd.smoothing = qd.n_q == 1 && o.kl.single_scan_smoothing
                     ? *o.kl.single_scan_smoothing
                     : o.kl.smoothing;
  qd.q.reserve(heard.size());
  qd.slot_of_ap.assign(map.access_points.size(), -1);
  for (size_t i = 0; i < heard.size(); ++i) {
    qd.q.push_back(QueryApOf(heard[i], qd.n_q, qd.smoothing, method));
    qd.slot_of_ap[heard[i].ap] = static_cast<int>(i);
    qd.powed_sum += qd.q.back().powed;
  }
  out.score.assign(sites, kInf);
  out.log_weight.assign(sites, -kInf);
  return p;
}

}  // namespace rfs::fingerprint
