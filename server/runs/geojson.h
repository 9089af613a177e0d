#ifndef RFS_SERVER_RUNS_GEOJSON_H_
#define RFS_SERVER_RUNS_GEOJSON_H_

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/status.h"
#include "fingerprint/fingerprint_map.h"
#include "ingest/manifest.h"
#include "storage/run_store.h"
#include "storage/survey_store.h"

namespace rfs::server::runs {

// A building-frame trajectory to export (a run's, or the ground truth).
struct GeoJsonTrack {
  std::string name;           // "run 3 (odometry+bearing+qr)".
  nlohmann::json properties;  // Added to the feature's (run id, variant).
  std::vector<storage::RunPose> building_T_base;
};

// What `rfsurvey export geojson` writes, all in the building frame.
struct GeoJsonContent {
  std::vector<GeoJsonTrack> tracks;
  std::vector<storage::StoredLandmark> landmarks;
  std::vector<fingerprint::Site> sites;  // Positions in the building frame.
  std::string sites_from;                // Which trajectory placed them.
};

// An RFC 7946 FeatureCollection in WGS84 (GeographicLib LocalCartesian at
// the manifest's georeference, slam/georeference.h): one LineString per
// track, one Point per landmark (its text, id and facing as a bearing) and
// per fingerprint site (its time, scans and APs heard). Coordinates are
// [longitude, latitude] with 9 decimals (0.1 mm). Properties carry "kind"
// ("trajectory", "landmark", "fingerprint_site") and the building-frame
// coordinates. Errors: InvalidArgument for a georeference out of range.
StatusOr<std::string> FormatGeoJson(const ingest::Georeference& georeference,
                                    const GeoJsonContent& content);

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_GEOJSON_H_
