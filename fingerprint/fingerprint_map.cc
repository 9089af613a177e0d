#include "fingerprint/fingerprint_map.h"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace rfs::fingerprint {
namespace {

std::string At(size_t site) { return "sites[" + std::to_string(site) + "]"; }
std::string At(size_t site, size_t ap) {
  return At(site) + ".aps[" + std::to_string(ap) + "]";
}

}  // namespace

int FingerprintMap::FindAccessPoint(const Bssid& bssid) const {
  auto it = std::lower_bound(
      access_points.begin(),
      access_points.end(),
      bssid,
      [](const AccessPointInfo& a, const Bssid& b) { return a.bssid < b; });
  if (it == access_points.end() || it->bssid != bssid) return -1;
  return static_cast<int>(it - access_points.begin());
}

int FingerprintMap::FindBuilding(std::string_view name) const {
  for (size_t i = 0; i < buildings.size(); ++i) {
    if (buildings[i] == name) return static_cast<int>(i);
  }
  return -1;
}

Status FingerprintMap::Validate() const {
  RFS_RETURN_IF_ERROR(histogram.Validate());
  for (size_t i = 0; i < buildings.size(); ++i) {
    if (buildings[i].empty() ||
        FindBuilding(buildings[i]) != static_cast<int>(i)) {
      return InvalidArgumentError("building names must be non-empty, unique",
                                  "buildings[" + std::to_string(i) + "]");
    }
  }
  for (size_t i = 1; i < access_points.size(); ++i) {
    if (!(access_points[i - 1].bssid < access_points[i].bssid)) {
      return InvalidArgumentError("BSSIDs must be sorted and unique",
                                  "access_points[" + std::to_string(i) + "]");
    }
  }
  const size_t bins = static_cast<size_t>(histogram.bins());
  for (size_t s = 0; s < sites.size(); ++s) {
    const Site& site = sites[s];
    if (!site.position_m.allFinite())
      return InvalidArgumentError("position is not finite", At(s));
    if (site.building && (*site.building < 0 ||
                          *site.building >= static_cast<int>(buildings.size())))
      return InvalidArgumentError("building index out of range",
                                  At(s) + ".building");
    if (!(site.scans > 0) || !std::isfinite(site.scans))
      return InvalidArgumentError("scans must be positive", At(s));
    for (size_t a = 0; a < site.aps.size(); ++a) {
      const ApFingerprint& fp = site.aps[a];
      if (fp.ap >= access_points.size())
        return InvalidArgumentError("AP index out of range", At(s, a));
      if (a > 0 && !(site.aps[a - 1].ap < fp.ap))
        return InvalidArgumentError("APs must be sorted and unique", At(s, a));
      if (fp.snr_counts.size() != bins) {
        return InvalidArgumentError(
            "histogram has " + std::to_string(fp.snr_counts.size()) +
                " bins, the map " + std::to_string(bins),
            At(s, a));
      }
      if (!(fp.heard > 0) || fp.heard > site.scans * (1 + 1e-6))
        return InvalidArgumentError("heard must be within (0, scans]",
                                    At(s, a));
      double total = 0;
      for (float c : fp.snr_counts) {
        if (!(c >= 0) || !std::isfinite(c))
          return InvalidArgumentError("negative or non-finite count", At(s, a));
        total += c;
      }
      if (std::abs(total - fp.heard) > 1e-3 * std::max(1.0, fp.heard))
        return InvalidArgumentError("counts do not sum to heard", At(s, a));
      if (!std::isfinite(fp.mean_rssi_dbm) || !std::isfinite(fp.std_rssi_db) ||
          !std::isfinite(fp.mean_snr_db) || !std::isfinite(fp.std_snr_db))
        return InvalidArgumentError("statistics are not finite", At(s, a));
    }
  }
  for (size_t i = 0; i < scans.size(); ++i) {
    const ScanFingerprint& f = scans[i];
    const std::string at = "scans[" + std::to_string(i) + "]";
    if (!f.position_m.allFinite())
      return InvalidArgumentError("position is not finite", at);
    if (f.building &&
        (*f.building < 0 || *f.building >= static_cast<int>(buildings.size())))
      return InvalidArgumentError("building index out of range",
                                  at + ".building");
    if (f.site < -1 || f.site >= static_cast<int>(sites.size()))
      return InvalidArgumentError("site index out of range", at + ".site");
    for (size_t r = 0; r < f.readings.size(); ++r) {
      const ScanFingerprint::Reading& x = f.readings[r];
      const std::string where = at + ".readings[" + std::to_string(r) + "]";
      if (x.ap >= access_points.size())
        return InvalidArgumentError("AP index out of range", where);
      if (r > 0 && !(f.readings[r - 1].ap < x.ap))
        return InvalidArgumentError("APs must be sorted and unique", where);
      if (!std::isfinite(x.rssi_dbm) || x.rssi_dbm < -150 || x.rssi_dbm > 0)
        return InvalidArgumentError("rssi_dbm must be within [-150, 0]", where);
    }
  }
  return Status::Ok();
}

ScanFingerprint FingerprintOfScan(const WifiScan& scan,
                                  const std::vector<int>& ap_of_reading) {
  ScanFingerprint f;
  f.t = scan.t;
  for (size_t i = 0; i < scan.readings.size(); ++i) {
    if (ap_of_reading[i] < 0) continue;
    f.readings.push_back({static_cast<uint32_t>(ap_of_reading[i]),
                          static_cast<float>(scan.readings[i].rssi_dbm)});
  }
  // Sorted by AP; a BSSID twice keeps its stronger reading (as
  // SiteAccumulator does).
  std::sort(
      f.readings.begin(),
      f.readings.end(),
      [](const ScanFingerprint::Reading& a, const ScanFingerprint::Reading& b) {
        return a.ap != b.ap ? a.ap < b.ap : a.rssi_dbm > b.rssi_dbm;
      });
  f.readings.erase(std::unique(f.readings.begin(),
                               f.readings.end(),
                               [](const ScanFingerprint::Reading& a,
                                  const ScanFingerprint::Reading& b) {
                                 return a.ap == b.ap;
                               }),
                   f.readings.end());
  return f;
}

Status ValidateScans(const std::vector<WifiScan>& scans,
                     std::string_view what) {
  for (size_t i = 0; i < scans.size(); ++i) {
    for (size_t j = 0; j < scans[i].readings.size(); ++j) {
      const WifiReading& r = scans[i].readings[j];
      auto where = [&](const char* field) {
        return std::string(what) + "[" + std::to_string(i) + "].readings[" +
               std::to_string(j) + "]." + field;
      };
      if (!std::isfinite(r.rssi_dbm) || r.rssi_dbm < -150 || r.rssi_dbm > 0)
        return InvalidArgumentError("must be within [-150, 0] dBm",
                                    where("rssi_dbm"));
      if (r.noise_dbm && (!std::isfinite(*r.noise_dbm) || *r.noise_dbm < -150 ||
                          *r.noise_dbm > 0))
        return InvalidArgumentError("must be within [-150, 0] dBm",
                                    where("noise_dbm"));
    }
  }
  return Status::Ok();
}

RssiMoments RssiWithNotHeard(const ApFingerprint* fp,
                             double scans,
                             double not_heard_rssi_dbm) {
  RssiMoments m;
  if (fp == nullptr || !(scans > 0)) {
    m.mean_dbm = not_heard_rssi_dbm;
    return m;
  }
  const double h = std::min(fp->heard, scans);
  const double u = scans - h;
  const double mean = (h * fp->mean_rssi_dbm + u * not_heard_rssi_dbm) / scans;
  const double second = (h * (fp->std_rssi_db * fp->std_rssi_db +
                              fp->mean_rssi_dbm * fp->mean_rssi_dbm) +
                         u * not_heard_rssi_dbm * not_heard_rssi_dbm) /
                        scans;
  m.mean_dbm = mean;
  m.variance_db2 = std::max(0.0, second - mean * mean);
  return m;
}

void SiteAccumulator::AddScan(const WifiScan& scan,
                              const std::vector<int>& ap_of_reading) {
  scans_ += 1;
  // Strongest reading per AP within this scan.
  std::vector<std::pair<int, size_t>> best;  // (ap, reading index)
  best.reserve(scan.readings.size());
  for (size_t i = 0; i < scan.readings.size(); ++i) {
    const int ap = ap_of_reading[i];
    if (ap < 0) continue;
    best.push_back({ap, i});
  }
  std::sort(best.begin(), best.end(), [&](const auto& a, const auto& b) {
    if (a.first != b.first) return a.first < b.first;
    return scan.readings[a.second].rssi_dbm > scan.readings[b.second].rssi_dbm;
  });
  const int bins = histogram_.bins();
  for (size_t k = 0; k < best.size(); ++k) {
    if (k > 0 && best[k].first == best[k - 1].first) continue;
    const uint32_t ap = static_cast<uint32_t>(best[k].first);
    const WifiReading& r = scan.readings[best[k].second];
    if (ap >= slot_of_ap_.size()) slot_of_ap_.resize(ap + 1, -1);
    if (slot_of_ap_[ap] < 0) {
      slot_of_ap_[ap] = static_cast<int>(sums_.size());
      Sums s;
      s.counts.assign(static_cast<size_t>(bins), 0.0f);
      sums_.push_back({ap, std::move(s)});
    }
    Sums& s = sums_[static_cast<size_t>(slot_of_ap_[ap])].second;
    const double snr = SnrDb(r, histogram_);
    s.heard += 1;
    s.rssi += r.rssi_dbm;
    s.rssi2 += r.rssi_dbm * r.rssi_dbm;
    s.snr += snr;
    s.snr2 += snr * snr;
    s.counts[static_cast<size_t>(histogram_.BinOf(snr))] += 1.0f;
  }
}

std::pair<double, double> MeanAndStdFromSums(double sum,
                                             double sum_squares,
                                             double n) {
  const double mean = sum / n;
  return {mean, std::sqrt(std::max(0.0, sum_squares / n - mean * mean))};
}

std::vector<ApFingerprint> SiteAccumulator::Finish() const {
  std::vector<ApFingerprint> out;
  out.reserve(sums_.size());
  for (const auto& [ap, s] : sums_) {
    ApFingerprint fp;
    fp.ap = ap;
    fp.heard = s.heard;
    fp.snr_counts = s.counts;
    std::tie(fp.mean_rssi_dbm, fp.std_rssi_db) =
        MeanAndStdFromSums(s.rssi, s.rssi2, s.heard);
    std::tie(fp.mean_snr_db, fp.std_snr_db) =
        MeanAndStdFromSums(s.snr, s.snr2, s.heard);
    out.push_back(std::move(fp));
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.ap < b.ap;
  });
  return out;
}

}  // namespace rfs::fingerprint
