#ifndef RFS_SERVER_TILES_FINGERPRINT_SOURCE_H_
#define RFS_SERVER_TILES_FINGERPRINT_SOURCE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::server::tiles {

// What the viewer's fingerprint pages and the AP heatmap tiles read about
// the fingerprint maps a server holds. The fingerprint module's map store
// implements it (the lead plugs it in through ServerOptions, see
// server/server.h); without one the fingerprint routes answer 501.

// One access point of a map.
struct FingerprintApInfo {
  std::string bssid;  // "aa:bb:cc:dd:ee:ff"
  std::string ssid;
  int64_t site_count = 0;   // Sites where it was heard.
  double min_rssi_dbm = 0;  // Of its per-site means.
  double max_rssi_dbm = 0;
};

struct FingerprintMapInfo {
  std::string id;  // As it appears in URLs.
  std::string name;
  std::string survey_id;
  std::optional<int64_t> run_id;  // The run whose trajectory placed the sites.
  std::string building;
  std::string floor;
  int64_t site_count = 0;
  std::vector<FingerprintApInfo> aps;
  // Changes whenever the map's sites change (a build number, a content hash,
  // an update time): tile caches and ETags are keyed by it.
  std::string version;
  std::string created_at;  // RFC 3339, for people.
};

// The mean signal of one AP at one site.
struct ApReading {
  std::string bssid;
  double mean_rssi_dbm = 0;
  double std_db = 0;
  int64_t samples = 0;
};

// A fingerprint site: where the robot was (building frame, metres) while it
// heard the scans the site summarises.
struct FingerprintSite {
  double x_m = 0;
  double y_m = 0;
  int64_t scans = 0;
  std::vector<ApReading> readings;
};

// Implementations must be thread-safe (requests call them concurrently).
// kNotFound is never returned for a missing map: that is nullopt.
class FingerprintTileSource {
 public:
  virtual ~FingerprintTileSource() = default;
  virtual StatusOr<std::vector<FingerprintMapInfo>> ListMaps() = 0;
  virtual StatusOr<std::optional<FingerprintMapInfo>> FindMap(
      std::string_view id) = 0;
  // Every site of the map; nullopt for an unknown map.
  virtual StatusOr<std::optional<std::vector<FingerprintSite>>> Sites(
      std::string_view id) = 0;
};

// A localisation query: the WiFi readings of the last seconds, optionally
// against one map (otherwise the localiser picks).
struct LocateReading {
  std::string bssid;
  double rssi_dbm = 0;
  std::optional<double> noise_dbm;
};
struct LocateScan {
  std::optional<int64_t> t_ns;
  std::vector<LocateReading> readings;
};
struct LocateQuery {
  std::optional<std::string> map_id;
  std::vector<LocateScan> scans;
};
struct LocateResult {
  std::string map_id;
  double x_m = 0;  // Building frame.
  double y_m = 0;
  double uncertainty_m = 0;  // Radius of the circle the viewer draws.
  std::string method;        // "kl", "knn", "horus", ...
};

// POST /api/v1/locate's back end. Thread-safe. kNotFound for an unknown
// map_id, kInvalidArgument for a query it cannot use (no known AP),
// kFailedPrecondition when there is no map to locate in.
class Locator {
 public:
  virtual ~Locator() = default;
  virtual StatusOr<LocateResult> Locate(const LocateQuery& query) = 0;
};

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_FINGERPRINT_SOURCE_H_
