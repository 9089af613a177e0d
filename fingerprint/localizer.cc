#include "fingerprint/localizer.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <tuple>
#include <utility>

#include "fingerprint/internal/localizer_compiled.h"

// The Localizer's front: its options' validation, the map's compilation
// (Create) and Locate. The methods' scores are in localizer_kl.cc and
// localizer_baselines.cc, the query's preparation in localizer_query.cc,
// the level vote in localizer_levels.cc, the estimate in
// localizer_estimate.cc and the device offset in localizer_offset.cc.
namespace rfs::fingerprint {

using internal::kInf;
using internal::kLanes;
using internal::MakeUnheard;
using internal::MeanPowed;
using internal::Summarise;

std::string_view MethodName(Method method) {
  switch (method) {
    case Method::kKl:
      return "kl";
    case Method::kKnn:
      return "knn";
    case Method::kWeightedKnn:
      return "wknn";
    case Method::kHorus:
      return "horus";
    case Method::kSorensen:
      return "sorensen";
  }
  return "?";
}

StatusOr<Method> ParseMethod(std::string_view text) {
  for (Method m : AllMethods()) {
    if (text == MethodName(m)) return m;
  }
  return InvalidArgumentError("unknown method '" + std::string(text) +
                              "' (kl, knn, wknn, horus, sorensen)");
}

std::vector<Method> AllMethods() {
  return {Method::kKl,
          Method::kKnn,
          Method::kWeightedKnn,
          Method::kHorus,
          Method::kSorensen};
}

StatusOr<Localizer> Localizer::Create(FingerprintMap map,
                                      const LocalizerOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  Status valid = map.Validate();
  if (!valid.ok()) return valid.WithContext("fingerprint map");
  auto c = std::make_shared<Compiled>();
  c->options = options;
  c->bins = map.histogram.bins();
  c->CompileFloors(map);
  c->CompileScans(map);
  c->CompileSites(map);
  c->CompilePlaces(map);
  c->map = std::move(map);
  return Localizer(std::move(c));
}

void Localizer::Compiled::CompileFloors(const FingerprintMap& map) {
  // The powed representation's zero: the lowest reading the map holds
  // (its means less the Gauss-Hermite spread) minus 1 dB.
  if (options.sorensen.min_rssi_dbm) {
    powed_min_dbm = *options.sorensen.min_rssi_dbm;
  } else {
    double lowest = kInf;
    for (const Site& s : map.sites) {
      for (const ApFingerprint& fp : s.aps) {
        lowest = std::min(lowest,
                          fp.mean_rssi_dbm - std::sqrt(3.0) * fp.std_rssi_db);
      }
    }
    for (const ScanFingerprint& f : map.scans) {
      for (const ScanFingerprint::Reading& r : f.readings)
        lowest = std::min(lowest, static_cast<double>(r.rssi_dbm));
    }
    powed_min_dbm = std::isfinite(lowest) ? lowest - 1 : -100;
  }
  double lowest = kInf;
  for (const Site& s : map.sites) {
    for (const ApFingerprint& fp : s.aps)
      lowest = std::min(lowest, fp.mean_rssi_dbm);
  }
  for (const ScanFingerprint& f : map.scans) {
    for (const ScanFingerprint::Reading& r : f.readings)
      lowest = std::min(lowest, static_cast<double>(r.rssi_dbm));
  }
  if (std::isfinite(lowest)) weakest_dbm = lowest;
}

void Localizer::Compiled::CompileScans(const FingerprintMap& map) {
  for (const ScanFingerprint& f : map.scans) {
    scan_begin.push_back(static_cast<uint32_t>(scan_entry_ap.size()));
    double sum = 0;
    for (const ScanFingerprint::Reading& r : f.readings) {
      const double powed = MeanPowed(
          1, 1, r.rssi_dbm, 0, powed_min_dbm, options.sorensen.exponent);
      scan_entry_ap.push_back(r.ap);
      scan_entry_powed.push_back(static_cast<float>(powed));
      sum += powed;
    }
    scan_powed_sum.push_back(sum);
  }
  scan_begin.push_back(static_cast<uint32_t>(scan_entry_ap.size()));
}

void Localizer::Compiled::CompileSites(const FingerprintMap& map) {
  size_t entries = 0;
  for (const Site& s : map.sites) entries += s.aps.size();
  site_begin.reserve(map.sites.size() + 1);
  entry_ap.reserve(entries);
  entry_sums.reserve(entries);
  entry_support.reserve(entries);
  entry_offset.reserve(entries);
  entry_mean_dbm.reserve(entries);
  entry_mu_dbm.reserve(entries);
  entry_inv_2var.reserve(entries);
  entry_ln_sigma.reserve(entries);
  entry_powed.reserve(entries);
  std::vector<float> p(static_cast<size_t>(bins) + 1);
  std::vector<float> lnp(p.size());
  size_t e = 0;
  for (const Site& s : map.sites) {
    site_begin.push_back(static_cast<uint32_t>(e));
    site_unheard.push_back(MakeUnheard(s.scans, options.kl.smoothing, bins));
    double powed_sum = 0;
    for (const ApFingerprint& fp : s.aps) {
      powed_sum += CompileEntry(s, fp, map.histogram.bin_width_db, p, lnp);
      ++e;
    }
    site_powed_sum.push_back(powed_sum);
  }
  site_begin.push_back(static_cast<uint32_t>(e));
}

double Localizer::Compiled::CompileEntry(const Site& s,
                                         const ApFingerprint& fp,
                                         double bin_width_db,
                                         std::vector<float>& p,
                                         std::vector<float>& lnp) {
  const HorusOptions& horus = options.horus;
  entry_ap.push_back(fp.ap);
  const SmoothedSupport support = SmoothedDistribution(
      fp.snr_counts, fp.heard, s.scans, options.kl.smoothing, bin_width_db, p);
  for (size_t o = 0; o < p.size(); ++o) lnp[o] = std::log(p[o]);
  entry_sums.push_back(Summarise(p.data(), lnp.data(), bins));
  entry_support.push_back(support);
  entry_offset.push_back(static_cast<uint32_t>(support_dp.size()));
  for (int b = support.first_bin; b >= 0 && b <= support.last_bin; ++b) {
    support_dp.push_back(p[b + 1] - support.floor_p);
    support_dlnp.push_back(lnp[b + 1] - support.floor_ln_p);
  }
  // Zeros up to a multiple of kLanes, so that the dot products in ScoreKl
  // run whole SIMD lanes (a zero times the query's finite value adds 0).
  while (support_dp.size() % kLanes != 0) {
    support_dp.push_back(0.0f);
    support_dlnp.push_back(0.0f);
  }
  entry_mean_dbm.push_back(
      RssiWithNotHeard(&fp, s.scans, options.knn.not_heard_rssi_dbm).mean_dbm);
  double mu = fp.mean_rssi_dbm, sigma = fp.std_rssi_db;
  if (horus.model == HorusModel::kNotHeardAsValue) {
    const RssiMoments m =
        RssiWithNotHeard(&fp, s.scans, horus.not_heard_rssi_dbm);
    mu = m.mean_dbm;
    sigma = std::sqrt(m.variance_db2);
  }
  sigma = std::max(horus.min_std_db, sigma);
  entry_mu_dbm.push_back(mu);
  entry_rssi_dbm.push_back(static_cast<float>(fp.mean_rssi_dbm));
  entry_heard_fraction.push_back(static_cast<float>(fp.heard / s.scans));
  entry_std_db.push_back(static_cast<float>(fp.std_rssi_db));
  entry_inv_2var.push_back(0.5 / (sigma * sigma));
  entry_ln_sigma.push_back(std::log(sigma));
  const double powed = MeanPowed(fp.heard,
                                 s.scans,
                                 fp.mean_rssi_dbm,
                                 fp.std_rssi_db,
                                 powed_min_dbm,
                                 options.sorensen.exponent);
  entry_powed.push_back(static_cast<float>(powed));
  return powed;
}

void Localizer::Compiled::CompilePlaces(const FingerprintMap& map) {
  using PlaceKey =
      std::tuple<std::optional<int>, std::optional<int>, double, double>;
  std::map<PlaceKey, int> place_index;
  std::set<std::pair<std::optional<int>, std::optional<int>>> levels;
  for (const Site& s : map.sites) {
    const PlaceKey key{s.building, s.floor, s.position_m.x(), s.position_m.y()};
    auto [it, inserted] =
        place_index.insert({key, static_cast<int>(place_position.size())});
    if (inserted) {
      place_position.push_back(s.position_m);
      place_building.push_back(s.building);
      place_floor.push_back(s.floor);
    }
    place_of_site.push_back(it->second);
    levels.insert({s.building, s.floor});
  }
  several_levels = levels.size() > 1;
}

const FingerprintMap& Localizer::map() const { return c_->map; }
const LocalizerOptions& Localizer::options() const { return c_->options; }

StatusOr<Location> Localizer::Locate(const std::vector<WifiScan>& window,
                                     Method method,
                                     const LocateOptions& locate) const {
  RFS_ASSIGN_OR_RETURN(SiteScores scores, Score(window, method, locate));
  Location loc = Estimate(scores, method);
  loc.scans = scores.scans;
  loc.aps_heard = scores.aps_heard;
  loc.aps_unknown = scores.aps_unknown;
  return loc;
}

}  // namespace rfs::fingerprint
