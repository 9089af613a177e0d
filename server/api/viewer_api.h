#ifndef RFS_SERVER_API_VIEWER_API_H_
#define RFS_SERVER_API_VIEWER_API_H_

#include <filesystem>
#include <memory>
#include <string>

#include "core/rigid.h"
#include "server/db_pool.h"
#include "server/http/http_server.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/occupancy_tiles.h"
#include "server/tiles/tile_cache.h"
#include "server/tiles/tile_http.h"

namespace rfs::server::api {

struct ViewerOptions {
  // The web viewer's folder (share/rfsurvey/web when installed, build/web
  // in a build tree): app/ holds its own files, vendor/ the third-party ones
  // (vendor/leaflet/: Leaflet's dist/). Empty: the viewer routes answer 404
  // with a message saying so.
  std::filesystem::path web_dir;
  // The AP heatmaps' legend /api/v1/tiles gives (FingerprintRoutes draws
  // them with the same options).
  tiles::HeatmapOptions heatmap;
};

// Where a run's results sit in the building frame, for drawing them over
// the building's landmarks and ground truth (docs/api.md, "Placement").
struct RunPlacement {
  // "registered": the run has a building-frame trajectory; "aligned": its
  // map frame fitted to the survey's building-frame ground truth (SE(2), as
  // ate_map); "map": neither, the map frame drawn as if it were building.
  std::string method = "map";
  Rigid2d building_T_map;
};

// What the web viewer needs besides the REST resources of Api: the viewer's
// own files at / (public), the tiling's description, occupancy tiles,
// GeoJSON overlays (trajectories, landmarks), frame images and a survey's
// WiFi scans. The fingerprint maps' routes (their tiles, sites and /locate)
// are server/fingerprints' FingerprintRoutes, answering tiles from the same
// TileResponder. Thread-safe; `pool` must outlive it.
class ViewerApi {
 public:
  ViewerApi(DbPool& pool,
            ViewerOptions options,
            std::shared_ptr<tiles::TileResponder> tiles);
  ~ViewerApi();

  void AddRoutes(http::HttpServer& server);
  // Of the shared tile cache.
  tiles::TileCacheStats tile_cache_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rfs::server::api

#endif  // RFS_SERVER_API_VIEWER_API_H_
