#ifndef RFS_SERVER_FINGERPRINTS_FINGERPRINT_ROUTES_H_
#define RFS_SERVER_FINGERPRINTS_FINGERPRINT_ROUTES_H_

#include <memory>
#include <optional>

#include "server/fingerprints/locator.h"
#include "server/http/http_server.h"
#include "server/tiles/fingerprint_source.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/tile_cache.h"
#include "server/tiles/tile_http.h"

namespace rfs::server::fingerprints {

// The fingerprint routes that read maps and answer queries, over the
// pluggable FingerprintTileSource and Locator (501 without them): GET
// /api/v1/fingerprint-maps (the list), GET /api/v1/fingerprint-maps/{id},
// its sites as GeoJSON (sites.geojson, optionally of one AP), its per-AP
// heatmap tiles (aps/{bssid}/tiles/{z}/{x}/{y}.png) and POST /api/v1/locate.
// FingerprintApi has the routes that build and change maps. Thread-safe.
class FingerprintRoutes {
 public:
  // `tiles` is the cache the viewer's tiles share; `heatmap` draws the AP
  // layers and gives the legend a map's description carries.
  FingerprintRoutes(std::shared_ptr<tiles::FingerprintTileSource> maps,
                    std::shared_ptr<Locator> locator,
                    tiles::HeatmapOptions heatmap,
                    std::shared_ptr<tiles::TileResponder> tiles);

  void AddRoutes(http::HttpServer& server);

 private:
  void ListMaps(http::Exchange& ex);
  void GetMap(http::Exchange& ex);
  void ApTile(http::Exchange& ex);
  void Sites(http::Exchange& ex);
  void Locate(http::Exchange& ex);

  // The map of path parameter 1; nullopt after answering 404 or an error.
  std::optional<tiles::FingerprintMapInfo> FindMap(http::Exchange& ex);

  const std::shared_ptr<tiles::FingerprintTileSource> maps_;
  const std::shared_ptr<Locator> locator_;
  const tiles::HeatmapOptions heatmap_;
  const std::shared_ptr<tiles::TileResponder> tiles_;
  // One AP's heatmap renderer per map version, so that a burst of tiles
  // reads the sites once.
  tiles::ObjectLru<tiles::HeatmapTileRenderer> heatmaps_{32};
};

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_FINGERPRINT_ROUTES_H_
