#ifndef RFS_SERVER_FINGERPRINTS_FINGERPRINT_API_H_
#define RFS_SERVER_FINGERPRINTS_FINGERPRINT_API_H_

#include <memory>
#include <nlohmann/json.hpp>
#include <string_view>

#include "core/status.h"
#include "server/db_pool.h"
#include "server/fingerprints/fingerprint_service.h"
#include "server/fingerprints/locator.h"
#include "server/http/http_server.h"
#include "server/jobs/job_runner.h"
#include "server/tiles/fingerprint_source.h"

namespace rfs::server::fingerprints {

// Parses a localisation query body: {"map": id, "method": "kl", "readings":
// [{"bssid", "rssi_dbm", "t", "noise_dbm"}]} (readings grouped into scans by
// t, seconds) or {"map_id", "scans": [{"t_ns", "readings": [...]}]}, the
// viewer's form. InvalidArgument whose context names the field
// ("readings[3].rssi_dbm"), prefixed with `prefix` ("windows[2].").
StatusOr<fingerprints::LocateQuery> ParseLocateQuery(
    const nlohmann::json& body, std::string_view prefix = "");

// The same from the body's text: a body that fails to parse as JSON is an
// InvalidArgument on "body". The common form (map, method, readings) is read
// in one pass without building a JSON document (a /locate request spent a
// third of its time there); anything else, and every error, goes through the
// document and ParseLocateQuery, so answers and errors are the same.
StatusOr<fingerprints::LocateQuery> ParseLocateQueryText(std::string_view body);

// The JSON answer of /locate (and of each /track window).
nlohmann::json LocateResultJson(const fingerprints::LocateResult& result);
nlohmann::json CalibrationJson(
    const fingerprints::LocateResult::Calibration& c);

// The fingerprint routes that build and change maps and track devices
// (FingerprintRoutes serves listing, sites, tiles and /locate over the same
// service): POST /api/v1/fingerprint-maps (a build job from a run), POST
// /api/v1/fingerprint-maps/combine, GET
// /api/v1/fingerprint-maps/{id}/changes?before=ID, POST /api/v1/track, and a
// device's calibration (GET, DELETE /api/v1/devices/{device}/calibration).
// Thread-safe.
class FingerprintApi {
 public:
  FingerprintApi(DbPool& pool,
                 jobs::JobRunner& runner,
                 std::shared_ptr<FingerprintService> service);
  void AddRoutes(http::HttpServer& server);

 private:
  void CreateMap(http::Exchange& ex);
  void Combine(http::Exchange& ex);
  void Changes(http::Exchange& ex);
  void Track(http::Exchange& ex);
  // GET or DELETE /api/v1/devices/{device}/calibration.
  void DeviceCalibration(http::Exchange& ex);

  DbPool& pool_;
  jobs::JobRunner& runner_;
  std::shared_ptr<FingerprintService> service_;
};

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_FINGERPRINT_API_H_
