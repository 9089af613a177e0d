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
  std::string created_at;           // RFC 3339, for people.
  std::string frame = "building";   // Of the sites: "map" when unregistered.
  std::string summary_json = "{}";  // The build's statistics.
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

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_FINGERPRINT_SOURCE_H_
