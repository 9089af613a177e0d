#ifndef RFS_FINGERPRINT_FINGERPRINT_MAP_H_
#define RFS_FINGERPRINT_FINGERPRINT_MAP_H_

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "core/time.h"
#include "fingerprint/histogram.h"

namespace rfs::fingerprint {

// Reports the fraction of a long computation done, in [0, 1], and its stage,
// from the calling thread (for the job runner's progress).
using ProgressFn = std::function<void(double fraction, std::string_view stage)>;

// An access point of a map.
struct AccessPointInfo {
  Bssid bssid;
  std::string ssid;  // As last heard; may be empty.
  int freq_mhz = 0;
};

// What one site recorded of one access point: the raw SNR histogram (per-bin
// counts of the scans that heard it), how many of the site's scans heard it,
// and the mean and spread of its readings. Counts are weights: a plain map
// has whole numbers, a combined map (CombineMaps) scaled ones. The smoothed
// distribution (histogram.h) is derived from these when a Localizer is made.
struct ApFingerprint {
  uint32_t ap = 0;  // Index into FingerprintMap::access_points.
  double heard = 0;
  std::vector<float> snr_counts;  // HistogramOptions::bins() entries.
  // Over the scans that heard it.
  double mean_rssi_dbm = 0;
  double std_rssi_db = 0;
  double mean_snr_db = 0;
  double std_snr_db = 0;
};

// A fingerprint: a place (in the frame of the trajectory the map was built
// from: a run's `map`, or `building` once registered), the scans of a window
// around the robot's passage there, and their per-AP statistics.
struct Site {
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  // Index into FingerprintMap::buildings; unset in a map of one unnamed
  // building.
  std::optional<int> building;
  std::optional<int> floor;
  Time t;  // The middle of the window (the passage time; a survey time for
           // reference points).
  double scans = 0;  // Scans in the window (weights in combined maps).
  // Sorted by `ap`, one entry per AP heard at least once.
  std::vector<ApFingerprint> aps;
  // Which input map a site of a combined map mostly came from (0 otherwise).
  int source = 0;
};

// One training scan kept as its own fingerprint: where it was taken and what
// it read. The nearest-neighbour baselines of the literature compare a query
// with these rather than with sites (Sorensen kNN), and their votes decide
// building and floor.
struct ScanFingerprint {
  struct Reading {
    uint32_t ap = 0;  // Index into FingerprintMap::access_points.
    float rssi_dbm = 0;
  };
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<int> building;  // As Site's.
  std::optional<int> floor;
  Time t;
  // The site the scan fed (the nearest in time of those whose window holds
  // it; -1 unknown): leaving a site out leaves its scans out too.
  int site = -1;
  std::vector<Reading> readings;  // Sorted by ap, one per AP.
};

// A fingerprint map: its access points, its sites and the binning both share.
// A plain value, copyable; the Localizer compiles it for queries.
struct FingerprintMap {
  HistogramOptions histogram;
  std::vector<AccessPointInfo> access_points;  // Sorted by BSSID, unique.
  // The buildings the sites name (Site::building), as their surveys name
  // them ("B0", or a dataset's building number "2"); unique. A campus map
  // holds several, each site keeping its building and floor.
  std::vector<std::string> buildings;
  std::vector<Site> sites;
  // The scans the sites were made from, each its own fingerprint (empty in
  // maps stored before they were kept).
  std::vector<ScanFingerprint> scans;

  // Index of a BSSID in access_points, or -1.
  int FindAccessPoint(const Bssid& bssid) const;
  // Index of a building name in buildings, or -1.
  int FindBuilding(std::string_view name) const;
  // Checks the invariants above (sorted unique BSSIDs, AP indices in range and
  // sorted per site and scan, unique building names, buildings and sites in
  // range, readings within [-150, 0] dBm,
  // histogram sizes, finite non-negative counts, heard <= scans);
  // InvalidArgument naming the element ("sites[3].aps[2]").
  Status Validate() const;
};

// Mean and variance of an AP's RSSI over all of a site's scans, counting a
// scan that did not hear it as `not_heard_rssi_dbm` (what RADAR- and
// Horus-style baselines need). `fp` may be null: the AP was never heard.
struct RssiMoments {
  double mean_dbm = 0;
  double variance_db2 = 0;
};
RssiMoments RssiWithNotHeard(const ApFingerprint* fp,
                             double scans,
                             double not_heard_rssi_dbm);

// A scan as a ScanFingerprint (readings of APs the map knows, by index;
// `ap_of_reading` gives each reading's index, -1: skip); the caller sets
// position, building, floor and site.
ScanFingerprint FingerprintOfScan(const WifiScan& scan,
                                  const std::vector<int>& ap_of_reading);

// Checks every reading of `scans`: RSSI (and noise, when given) finite and
// within [-150, 0] dBm. InvalidArgument naming the reading
// ("<what>[3].readings[1].rssi_dbm").
Status ValidateScans(const std::vector<WifiScan>& scans, std::string_view what);

// The mean and the standard deviation, in that order, of `n` (possibly
// weighted) values from their sum and sum of squares; the variance is
// clamped at 0 against rounding.
std::pair<double, double> MeanAndStdFromSums(double sum,
                                             double sum_squares,
                                             double n);

// Accumulates readings into ApFingerprints: the map builder, the reference
// point builder and the localiser's queries share it.
class SiteAccumulator {
 public:
  explicit SiteAccumulator(const HistogramOptions& histogram)
      : histogram_(histogram) {}

  // Adds one scan with weight 1; `aps` gives each reading's AP index (-1:
  // skip). A BSSID twice in one scan counts once, with the stronger reading.
  void AddScan(const WifiScan& scan, const std::vector<int>& ap_of_reading);
  double scans() const { return scans_; }
  // The fingerprints, sorted by AP index.
  std::vector<ApFingerprint> Finish() const;

 private:
  struct Sums {
    double heard = 0;
    double rssi = 0, rssi2 = 0, snr = 0, snr2 = 0;
    std::vector<float> counts;
  };
  HistogramOptions histogram_;
  double scans_ = 0;
  std::vector<std::pair<uint32_t, Sums>> sums_;  // Unsorted.
  std::vector<int> slot_of_ap_;                  // AP index -> sums_ slot.
};

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_FINGERPRINT_MAP_H_
