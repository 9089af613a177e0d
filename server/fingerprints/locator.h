#ifndef RFS_SERVER_FINGERPRINTS_LOCATOR_H_
#define RFS_SERVER_FINGERPRINTS_LOCATOR_H_

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace rfs::server::fingerprints {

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
  std::string method = "kl";  // "kl", "knn", "wknn", "horus", "sorensen".
  // The device that sent it: the server learns its levels from its queries
  // and corrects the next ones (per-device online calibration).
  std::optional<std::string> device;
  // Remove the query's own offset first (a level-independent alignment for
  // a device nobody calibrated).
  bool align_offset = false;
};

// A candidate place of an answer.
struct LocateMatch {
  double x_m = 0;
  double y_m = 0;
  std::optional<std::string> building;
  std::optional<int> floor;
  double score = 0;   // The method's dissimilarity; lower is better.
  double weight = 0;  // Share of the estimate.
};
struct LocateResult {
  std::string map_id;
  double x_m = 0;  // Building frame.
  double y_m = 0;
  double uncertainty_m = 0;  // Radius of the circle the viewer draws.
  std::string method;        // "kl", "knn", "horus", ...
  std::string frame = "building";
  // The building (as the map names it) and floor, each with the share of the
  // evidence for it (1 when the map has one).
  std::optional<std::string> building;
  std::optional<int> floor;
  double building_confidence = 1;
  double floor_confidence = 1;
  std::vector<LocateMatch> top_matches;  // Best first.
  int scans = 0;
  int aps_heard = 0;    // Query APs the map knows.
  int aps_unknown = 0;  // Query APs the map lacks (ignored).
  // When the map's survey is georeferenced.
  std::optional<double> latitude_deg;
  std::optional<double> longitude_deg;
  // With a device: its calibration after this query (the correction this
  // query got was the one before it).
  struct Calibration {
    std::string device;
    double offset_db = 0;
    double gain = 1;
    bool calibrated = false;
    int queries = 0;
  };
  std::optional<Calibration> calibration;
};

// POST /api/v1/locate's back end. Thread-safe. kNotFound for an unknown
// map_id, kInvalidArgument for a query it cannot use (no known AP),
// kFailedPrecondition when there is no map to locate in.
class Locator {
 public:
  virtual ~Locator() = default;
  virtual StatusOr<LocateResult> Locate(const LocateQuery& query) = 0;
};

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_LOCATOR_H_
