#include "fingerprint/map_change.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <tuple>

namespace rfs::fingerprint {
namespace {

constexpr double kSecondsPerDay = 86400.0;

// Accumulates weighted ApFingerprints of one output site.
struct PooledAp {
  AccessPointInfo info;
  double heard = 0;
  std::vector<double> counts;
  double rssi = 0, rssi2 = 0, snr = 0, snr2 = 0;  // Weighted sums.
};

std::optional<std::string> BuildingName(const FingerprintMap& map,
                                        const Site& site) {
  if (!site.building) return std::nullopt;
  return map.buildings[static_cast<size_t>(*site.building)];
}

struct PooledSite {
  Eigen::Vector2d position_sum = Eigen::Vector2d::Zero();
  double position_weight = 0;
  std::optional<std::string> building;  // By name: maps number theirs.
  std::optional<int> floor;
  double t_sum_s = 0;  // Weighted, relative to t_origin.
  double scans = 0;
  std::map<Bssid, PooledAp> aps;
  std::vector<double> weight_per_map;
  Eigen::Vector2d position() const { return position_sum / position_weight; }
};

void AddSite(PooledSite& out,
             const Site& site,
             const FingerprintMap& map,
             double w,
             Time t_origin,
             size_t map_index,
             int bins) {
  out.position_sum += w * site.position_m;
  out.position_weight += w;
  out.building = BuildingName(map, site);
  out.floor = site.floor;
  out.t_sum_s += w * (site.t - t_origin).seconds();
  out.scans += w * site.scans;
  out.weight_per_map[map_index] += w;
  for (const ApFingerprint& fp : site.aps) {
    const AccessPointInfo& info = map.access_points[fp.ap];
    PooledAp& p = out.aps[info.bssid];
    if (p.counts.empty()) p.counts.assign(static_cast<size_t>(bins), 0.0);
    if (p.info.ssid.empty()) p.info = info;
    const double h = w * fp.heard;
    p.heard += h;
    for (int b = 0; b < bins; ++b) p.counts[b] += w * fp.snr_counts[b];
    p.rssi += h * fp.mean_rssi_dbm;
    p.rssi2 += h * (fp.std_rssi_db * fp.std_rssi_db +
                    fp.mean_rssi_dbm * fp.mean_rssi_dbm);
    p.snr += h * fp.mean_snr_db;
    p.snr2 +=
        h * (fp.std_snr_db * fp.std_snr_db + fp.mean_snr_db * fp.mean_snr_db);
  }
}

// Checks that `maps` can be combined under `options`: the time ages are
// counted back from.
StatusOr<Time> CheckCombinable(const std::vector<FingerprintMap>& maps,
                               const CombineOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (maps.empty()) return InvalidArgumentError("no maps", "maps");
  if (options.weighting == CombineWeighting::kChosen &&
      options.weights.size() != maps.size()) {
    return InvalidArgumentError("needs one weight per map (" +
                                    std::to_string(maps.size()) + "), got " +
                                    std::to_string(options.weights.size()),
                                "weights");
  }
  const HistogramOptions& h = maps.front().histogram;
  std::optional<Time> newest;
  for (size_t m = 0; m < maps.size(); ++m) {
    Status s = maps[m].Validate();
    if (!s.ok()) return s.WithContext("maps[" + std::to_string(m) + "]");
    const HistogramOptions& o = maps[m].histogram;
    if (o.bin_width_db != h.bin_width_db || o.max_snr_db != h.max_snr_db ||
        o.default_noise_floor_dbm != h.default_noise_floor_dbm) {
      return InvalidArgumentError("histogram options differ from maps[0]'s",
                                  "maps[" + std::to_string(m) + "].histogram");
    }
    for (const Site& s2 : maps[m].sites) {
      if (!newest || s2.t > *newest) newest = s2.t;
    }
  }
  return options.reference_time.value_or(newest.value_or(Time()));
}

double SiteWeight(const CombineOptions& options,
                  size_t map_index,
                  const Site& site,
                  Time reference) {
  if (options.weighting == CombineWeighting::kChosen)
    return options.weights[map_index];
  const double age_days =
      std::max(0.0, (reference - site.t).seconds() / kSecondsPerDay);
  return std::pow(0.5, age_days / options.half_life_days);
}

struct Pooling {
  std::vector<PooledSite> sites;
  // Which input maps already feed each pooled site (one site per map each).
  std::vector<std::vector<char>> fed;
  // Per input map and site, the pooled site it went to (-1: dropped).
  std::vector<std::vector<int>> site_of;
};

// The pooled site `site` of maps[map_index] joins: the nearest within
// `merge_radius_m` on its building and floor that no other site of its map
// feeds, or pooled.sites.size() for a new one.
size_t JoinedSite(const Pooling& pooled,
                  const FingerprintMap& map,
                  size_t map_index,
                  const Site& site,
                  double merge_radius_m) {
  size_t target = pooled.sites.size();
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < pooled.sites.size(); ++k) {
    const PooledSite& p = pooled.sites[k];
    if (p.floor != site.floor || pooled.fed[k][map_index] ||
        p.building != BuildingName(map, site))
      continue;
    const double d = (p.position() - site.position_m).norm();
    if (d <= merge_radius_m && d < best) {
      best = d;
      target = k;
    }
  }
  return target;
}

// Every input site weighed and pooled, greedily in input order: the maps'
// order decides which site a contested one joins.
Pooling PoolSites(const std::vector<FingerprintMap>& maps,
                  const CombineOptions& options,
                  Time reference,
                  int bins,
                  CombineSummary& summary) {
  summary.mean_site_weight.assign(maps.size(), 0.0);
  Pooling pooled;
  pooled.site_of.resize(maps.size());
  for (size_t m = 0; m < maps.size(); ++m) {
    const FingerprintMap& map = maps[m];
    double weight_sum = 0;
    pooled.site_of[m].assign(map.sites.size(), -1);
    for (size_t si = 0; si < map.sites.size(); ++si) {
      const Site& site = map.sites[si];
      ++summary.input_sites;
      const double w = SiteWeight(options, m, site, reference);
      weight_sum += w;
      if (!(w > 0)) {
        ++summary.dropped_sites;
        continue;
      }
      const size_t target =
          JoinedSite(pooled, map, m, site, options.merge_radius_m);
      if (target == pooled.sites.size()) {
        pooled.sites.emplace_back();
        pooled.sites.back().weight_per_map.assign(maps.size(), 0.0);
        pooled.fed.emplace_back(maps.size(), 0);
      }
      AddSite(pooled.sites[target], site, map, w, reference, m, bins);
      pooled.fed[target][m] = 1;
      pooled.site_of[m][si] = static_cast<int>(target);
    }
    if (!map.sites.empty())
      summary.mean_site_weight[m] = weight_sum / map.sites.size();
  }
  return pooled;
}

// The combined access points: those of the pooled sites, and those only
// scan fingerprints heard (a scan outside every kept site's window).
std::map<Bssid, AccessPointInfo> CombinedAccessPoints(
    const std::vector<PooledSite>& pooled,
    const std::vector<FingerprintMap>& maps) {
  std::map<Bssid, AccessPointInfo> aps;
  for (const PooledSite& p : pooled) {
    for (const auto& [bssid, ap] : p.aps) {
      AccessPointInfo& info = aps[bssid];
      info.bssid = bssid;
      if (info.ssid.empty()) info.ssid = ap.info.ssid;
      if (info.freq_mhz == 0) info.freq_mhz = ap.info.freq_mhz;
    }
  }
  for (const FingerprintMap& in : maps) {
    for (const ScanFingerprint& f : in.scans) {
      for (const ScanFingerprint::Reading& r : f.readings) {
        const AccessPointInfo& ap = in.access_points[r.ap];
        if (!aps.contains(ap.bssid)) aps[ap.bssid] = ap;
      }
    }
  }
  return aps;
}

int Contributors(const PooledSite& p) {
  int contributors = 0;
  for (double w : p.weight_per_map) {
    if (w > 0) ++contributors;
  }
  return contributors;
}

ApFingerprint OutputFingerprint(const PooledAp& ap,
                                uint32_t index,
                                double site_scans,
                                int bins) {
  ApFingerprint fp;
  fp.ap = index;
  fp.heard = std::min(ap.heard, site_scans);
  fp.snr_counts.resize(static_cast<size_t>(bins));
  double total = 0;
  for (int b = 0; b < bins; ++b) total += ap.counts[b];
  // Keep the counts summing to `heard` exactly despite rounding.
  for (int b = 0; b < bins; ++b)
    fp.snr_counts[b] = static_cast<float>(ap.counts[b] * fp.heard / total);
  std::tie(fp.mean_rssi_dbm, fp.std_rssi_db) =
      MeanAndStdFromSums(ap.rssi, ap.rssi2, ap.heard);
  std::tie(fp.mean_snr_db, fp.std_snr_db) =
      MeanAndStdFromSums(ap.snr, ap.snr2, ap.heard);
  return fp;
}

// A pooled site as a site of `map` (whose access points and buildings are
// the combined ones); its source is the input map that weighed most.
Site OutputSite(const PooledSite& p,
                const FingerprintMap& map,
                Time reference,
                int bins) {
  Site site;
  site.position_m = p.position();
  if (p.building) site.building = map.FindBuilding(*p.building);
  site.floor = p.floor;
  site.t = reference + Duration::FromSeconds(p.t_sum_s / p.position_weight);
  site.scans = p.scans;
  double top = -1;
  for (size_t m = 0; m < p.weight_per_map.size(); ++m) {
    if (p.weight_per_map[m] > top) {
      top = p.weight_per_map[m];
      site.source = static_cast<int>(m);
    }
  }
  for (const auto& [bssid, ap] : p.aps) {
    if (!(ap.heard > 0)) continue;
    site.aps.push_back(
        OutputFingerprint(ap,
                          static_cast<uint32_t>(map.FindAccessPoint(bssid)),
                          site.scans,
                          bins));
  }
  std::sort(site.aps.begin(),
            site.aps.end(),
            [](const ApFingerprint& a, const ApFingerprint& b) {
              return a.ap < b.ap;
            });
  return site;
}

// The scan fingerprints of every site kept (and those tied to none, of maps
// that keep any weight), with their sites, APs and buildings renumbered
// into `map`.
std::vector<ScanFingerprint> RenumberedScans(
    const std::vector<FingerprintMap>& maps,
    const CombineOptions& options,
    const std::vector<std::vector<int>>& site_of,
    const FingerprintMap& map) {
  std::vector<ScanFingerprint> out;
  for (size_t m = 0; m < maps.size(); ++m) {
    const FingerprintMap& in = maps[m];
    const bool map_kept = options.weighting != CombineWeighting::kChosen ||
                          options.weights[m] > 0;
    for (const ScanFingerprint& f : in.scans) {
      ScanFingerprint g = f;
      g.site = f.site >= 0 ? site_of[m][static_cast<size_t>(f.site)] : -1;
      if (f.site >= 0 ? g.site < 0 : !map_kept) continue;
      if (f.building) {
        g.building =
            map.FindBuilding(in.buildings[static_cast<size_t>(*f.building)]);
      }
      for (ScanFingerprint::Reading& r : g.readings) {
        r.ap = static_cast<uint32_t>(
            map.FindAccessPoint(in.access_points[r.ap].bssid));
      }
      std::sort(g.readings.begin(),
                g.readings.end(),
                [](const ScanFingerprint::Reading& a,
                   const ScanFingerprint::Reading& b) { return a.ap < b.ap; });
      out.push_back(std::move(g));
    }
  }
  return out;
}

double HeardFraction(const Site& site,
                     const FingerprintMap& map,
                     const Bssid& bssid,
                     double* mean_rssi) {
  const int ap = map.FindAccessPoint(bssid);
  if (ap < 0) return 0;
  auto it = std::lower_bound(
      site.aps.begin(),
      site.aps.end(),
      static_cast<uint32_t>(ap),
      [](const ApFingerprint& f, uint32_t a) { return f.ap < a; });
  if (it == site.aps.end() || it->ap != static_cast<uint32_t>(ap)) return 0;
  if (mean_rssi != nullptr) *mean_rssi = it->mean_rssi_dbm;
  return it->heard / site.scans;
}

}  // namespace

StatusOr<CombinedMap> CombineMaps(const std::vector<FingerprintMap>& maps,
                                  const CombineOptions& options) {
  RFS_ASSIGN_OR_RETURN(const Time reference, CheckCombinable(maps, options));
  const HistogramOptions& h = maps.front().histogram;
  const int bins = h.bins();
  CombinedMap out;
  CombineSummary& summary = out.summary;
  const Pooling pooling = PoolSites(maps, options, reference, bins, summary);
  if (pooling.sites.empty()) {
    return FailedPreconditionError("every site has weight 0", "weights");
  }
  FingerprintMap& map = out.map;
  map.histogram = h;
  for (auto& [bssid, info] : CombinedAccessPoints(pooling.sites, maps))
    map.access_points.push_back(info);
  // Every input's buildings, in order of first appearance.
  for (const FingerprintMap& in : maps) {
    for (const std::string& name : in.buildings) {
      if (map.FindBuilding(name) < 0) map.buildings.push_back(name);
    }
  }
  for (const PooledSite& p : pooling.sites) {
    if (Contributors(p) > 1) ++summary.pooled_sites;
    map.sites.push_back(OutputSite(p, map, reference, bins));
  }
  summary.output_sites = static_cast<int>(map.sites.size());
  map.scans = RenumberedScans(maps, options, pooling.site_of, map);
  RFS_RETURN_IF_ERROR(map.Validate());
  return out;
}

std::string_view ApChangeKindName(ApChangeKind kind) {
  switch (kind) {
    case ApChangeKind::kAppeared:
      return "appeared";
    case ApChangeKind::kVanished:
      return "vanished";
    case ApChangeKind::kShifted:
      return "shifted";
  }
  return "?";
}

std::string MapChangeReport::ToString() const {
  std::string out = std::to_string(matched_pairs) + " site pairs compared, " +
                    std::to_string(aps_compared) + " access points: ";
  if (changes.empty()) return out + "no change.";
  for (size_t i = 0; i < changes.size(); ++i) {
    const ApChangeEntry& c = changes[i];
    char text[256];
    if (c.kind == ApChangeKind::kShifted) {
      std::snprintf(text,
                    sizeof(text),
                    "%s (%s) shifted, rms %.1f dB, median %+.1f dB over %d "
                    "pairs",
                    c.bssid.ToString().c_str(),
                    c.ssid.c_str(),
                    c.rms_shift_db,
                    c.median_shift_db,
                    c.pairs_both);
    } else {
      std::snprintf(text,
                    sizeof(text),
                    "%s (%s) %s (heard at %d pairs before, "
                    "%d after)",
                    c.bssid.ToString().c_str(),
                    c.ssid.c_str(),
                    std::string(ApChangeKindName(c.kind)).c_str(),
                    c.pairs_before,
                    c.pairs_after);
    }
    out += (i == 0 ? "" : "; ") + std::string(text);
  }
  return out + ".";
}

StatusOr<MapChangeReport> CompareMaps(const FingerprintMap& before,
                                      const FingerprintMap& after,
                                      const ChangeOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  Status s = before.Validate();
  if (!s.ok()) return s.WithContext("before");
  s = after.Validate();
  if (!s.ok()) return s.WithContext("after");
  // Pair every after-site with the nearest before-site on its floor.
  std::vector<std::pair<size_t, size_t>> pairs;  // (before, after)
  for (size_t a = 0; a < after.sites.size(); ++a) {
    double best = options.match_radius_m;
    size_t match = before.sites.size();
    for (size_t b = 0; b < before.sites.size(); ++b) {
      if (before.sites[b].floor != after.sites[a].floor ||
          BuildingName(before, before.sites[b]) !=
              BuildingName(after, after.sites[a]))
        continue;
      const double d =
          (before.sites[b].position_m - after.sites[a].position_m).norm();
      if (d <= best) {
        best = d;
        match = b;
      }
    }
    if (match < before.sites.size()) pairs.push_back({match, a});
  }
  if (pairs.empty()) {
    return FailedPreconditionError("no site of the two maps within " +
                                       std::to_string(options.match_radius_m) +
                                       " m of each other",
                                   "compare maps");
  }
  MapChangeReport report;
  report.matched_pairs = static_cast<int>(pairs.size());
  std::map<Bssid, std::string> bssids;
  for (const auto& ap : before.access_points) bssids[ap.bssid] = ap.ssid;
  for (const auto& ap : after.access_points) {
    if (bssids[ap.bssid].empty()) bssids[ap.bssid] = ap.ssid;
  }
  const double min_f = options.min_heard_fraction;
  for (const auto& [bssid, ssid] : bssids) {
    ApChangeEntry e;
    e.bssid = bssid;
    e.ssid = ssid;
    std::vector<double> shifts;
    for (const auto& [b, a] : pairs) {
      double mb = 0, ma = 0;
      const bool hb =
          HeardFraction(before.sites[b], before, bssid, &mb) >= min_f;
      const bool ha = HeardFraction(after.sites[a], after, bssid, &ma) >= min_f;
      e.pairs_before += hb;
      e.pairs_after += ha;
      if (hb && ha) shifts.push_back(ma - mb);
    }
    e.pairs_both = static_cast<int>(shifts.size());
    if (e.pairs_before == 0 && e.pairs_after == 0) continue;
    ++report.aps_compared;
    if (e.pairs_before == 0 && e.pairs_after >= options.min_site_pairs) {
      e.kind = ApChangeKind::kAppeared;
    } else if (e.pairs_after == 0 && e.pairs_before >= options.min_site_pairs) {
      e.kind = ApChangeKind::kVanished;
    } else if (e.pairs_both >= options.min_site_pairs) {
      double sq = 0;
      for (double d : shifts) sq += d * d;
      e.rms_shift_db = std::sqrt(sq / shifts.size());
      std::sort(shifts.begin(), shifts.end());
      const size_t n = shifts.size();
      e.median_shift_db =
          n % 2 ? shifts[n / 2] : 0.5 * (shifts[n / 2 - 1] + shifts[n / 2]);
      if (e.rms_shift_db <= options.shift_threshold_db) continue;
      e.kind = ApChangeKind::kShifted;
    } else {
      continue;
    }
    report.changes.push_back(std::move(e));
  }
  std::stable_sort(report.changes.begin(),
                   report.changes.end(),
                   [](const ApChangeEntry& x, const ApChangeEntry& y) {
                     return static_cast<int>(x.kind) < static_cast<int>(y.kind);
                   });
  return report;
}

}  // namespace rfs::fingerprint
