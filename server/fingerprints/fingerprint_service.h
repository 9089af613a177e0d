#ifndef RFS_SERVER_FINGERPRINTS_FINGERPRINT_SERVICE_H_
#define RFS_SERVER_FINGERPRINTS_FINGERPRINT_SERVICE_H_

#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "fingerprint/device_calibration.h"
#include "fingerprint/localizer.h"
#include "fingerprint/tracker.h"
#include "server/db_pool.h"
#include "server/fingerprints/locator.h"
#include "server/tiles/fingerprint_source.h"
#include "slam/georeference.h"
#include "storage/fingerprint_store.h"

namespace rfs::server::fingerprints {

// A published (built) fingerprint map as the server holds it in memory.
struct LoadedMap {
  storage::FingerprintMapRecord record;
  fingerprint::Localizer localizer;
  std::optional<slam::Georeferencer> georeferencer;  // When the survey has one.
  tiles::FingerprintMapInfo info;
  std::vector<tiles::FingerprintSite> sites;
};

// One window of a localisation or tracking request.
struct LocateRequest {
  std::optional<std::string> map_id;  // Otherwise the newest map.
  fingerprint::Method method = fingerprint::Method::kKl;
  std::vector<std::vector<WifiScan>> windows;  // One for /locate.
  // The device that sent the windows: its calibration corrects them, and
  // learns from them.
  std::optional<std::string> device;
  // Remove each window's own offset (LocateOptions::align_offset).
  bool align_offset = false;
};

// A device's calibration as the server holds it.
struct DeviceCalibrationInfo {
  std::string device;
  fingerprint::CalibrationState state;
};

struct LocateAnswer {
  std::string map_id;
  std::string frame;  // The map's: "building" once registered.
  fingerprint::Location location;
  std::optional<std::string> building;  // The location's, by name.
  std::vector<std::optional<std::string>> match_buildings;  // Per match.
  std::optional<slam::Wgs84Point> wgs84;
  // With a device: its calibration after this window.
  std::optional<DeviceCalibrationInfo> calibration;
};

// The fingerprint maps of a data directory, loaded once into memory with a
// compiled Localizer each and swapped atomically when Refresh sees that they
// changed: requests (ListMaps, Locate, Track) never touch SQLite. Implements
// the viewer's map source and locator. Thread-safe.
class FingerprintService : public tiles::FingerprintTileSource,
                           public fingerprints::Locator {
 public:
  FingerprintService(DbPool& pool, fingerprint::LocalizerOptions options = {});

  // Loads the maps that are new or changed since the last call and forgets
  // deleted ones; a cheap query when nothing changed. A map that no longer
  // decodes is skipped and logged, not fatal: the others still serve.
  Status Refresh();

  std::shared_ptr<const LoadedMap> Find(std::string_view id) const;
  // The newest map (highest id); nullptr when there is none.
  std::shared_ptr<const LoadedMap> Newest() const;

  // Errors: kNotFound for an unknown map (field "map"), kFailedPrecondition
  // without any map, the localiser's errors for the windows. With a device,
  // the window gets the device's correction (or, until it is calibrated,
  // is aligned on its own), and then teaches its calibration.
  StatusOr<LocateAnswer> Locate(const LocateRequest& request);
  // Smooths the windows in order with the tracker (tracking mode); one answer
  // per window. A device's calibration applies and learns as in Locate.
  StatusOr<std::vector<LocateAnswer>> Track(
      const LocateRequest& request,
      const fingerprint::TrackerOptions& options = {});

  // A device's calibration (identity for a device never seen), and its
  // reset (forgets what it learned; false when there was none). At most
  // kMaxDevices are kept, the least recently used forgotten first.
  DeviceCalibrationInfo Calibration(const std::string& device) const;
  bool ResetCalibration(const std::string& device);
  static constexpr size_t kMaxDevices = 10000;

  // tiles::FingerprintTileSource
  StatusOr<std::vector<tiles::FingerprintMapInfo>> ListMaps() override;
  StatusOr<std::optional<tiles::FingerprintMapInfo>> FindMap(
      std::string_view id) override;
  StatusOr<std::optional<std::vector<tiles::FingerprintSite>>> Sites(
      std::string_view id) override;
  // fingerprints::Locator
  StatusOr<fingerprints::LocateResult> Locate(
      const fingerprints::LocateQuery& query) override;

 private:
  using Snapshot = std::map<std::string, std::shared_ptr<const LoadedMap>>;
  std::shared_ptr<const Snapshot> snapshot() const;

  // The correction a device's next window gets.
  fingerprint::LocateOptions LocateOptionsFor(const LocateRequest& request);
  // Learns from a window the device sent (its EstimateOffset computed
  // outside the lock) and returns the calibration after it.
  std::optional<DeviceCalibrationInfo> Learn(
      const LocateRequest& request,
      const fingerprint::Localizer& localizer,
      const std::vector<WifiScan>& window);

  DbPool& pool_;
  const fingerprint::LocalizerOptions options_;
  struct Device {
    fingerprint::DeviceCalibrator calibrator;
    uint64_t last_used = 0;
  };
  mutable std::mutex devices_mu_;
  std::map<std::string, Device> devices_;
  uint64_t device_clock_ = 0;
  mutable std::shared_mutex mu_;
  std::shared_ptr<const Snapshot> maps_;
  std::mutex refresh_mu_;
  std::pair<int64_t, int64_t> token_{-1, -1};
};

// The answer as the viewer's locator interface and the JSON bodies give it.
fingerprints::LocateResult ToLocateResult(const LocateAnswer& answer);

// The scans of a request body's readings: [{"bssid", "rssi_dbm", "t"}] (t in
// seconds, optional) grouped into one scan per distinct t. Fields are named
// in errors as `what[i].field`.
StatusOr<std::vector<WifiScan>> ScansFromReadings(
    const std::vector<fingerprints::LocateScan>& scans);

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_FINGERPRINT_SERVICE_H_
