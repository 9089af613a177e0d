#ifndef RFS_SERVER_TILES_TILE_HTTP_H_
#define RFS_SERVER_TILES_TILE_HTTP_H_

#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "server/http/http_server.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/png.h"
#include "server/tiles/tile_cache.h"
#include "server/tiles/tile_grid.h"

// What the viewer's routes (server/api/viewer_api) and the fingerprint maps'
// routes (server/fingerprints/fingerprint_routes) share when they answer
// tiles and overlays: the validators, the path's tile key, the heatmap
// legend, GeoJSON positions and one tile cache with its empty tile.
namespace rfs::server::tiles {

// Every tile answer's Cache-Control: the browser revalidates each use (the
// ETag names the bytes, so a 304 is cheap).
inline constexpr const char* kTileCacheControl = "private, no-cache";

// The EncodePng level of served tiles: zlib's default, half the bytes of
// level 1 on an occupancy tile for about 0.3 ms more (docs/api.md's table).
inline constexpr int kTilePngLevel = 6;

// A 404 not_found with `message` and `details`.
void NotFound(http::Exchange& ex,
              std::string message,
              nlohmann::json details = nlohmann::json::object());

// Validators first: sets ETag and Cache-Control, and answers 304 (returning
// true) when the request's If-None-Match names `etag` (or is "*").
bool AnswerNotModified(http::Exchange& ex,
                       const std::string& etag,
                       const char* cache_control);

// The tile key of the path parameters first_param .. first_param + 2 (z, x,
// y); nullopt after a 400 invalid_argument naming the bad parameter.
std::optional<TileKey> ParseKey(http::Exchange& ex, size_t first_param);

// A GeoJSON position [x, y], metres rounded to the micrometre.
nlohmann::json Point(double x, double y);

// The AP heatmaps' colour legend: the ramp's stops in dBm, the range and
// the interpolation, as /api/v1/tiles and a map's description give it.
nlohmann::json LegendJson(const HeatmapOptions& o);

// Answers tile requests from one cache (one memory budget and disk folder
// for every layer): 304 for a client that has the tile, else the cached or
// newly rendered PNG. Thread-safe.
class TileResponder {
 public:
  explicit TileResponder(TileCacheOptions options);

  // Answers tile `key` of `layer` (a string naming the layer and the
  // version of what it is drawn from, e.g. "occ1/run/7/..."). `inside`
  // false: the key is off the layer and gets the one shared transparent
  // tile; otherwise `render` draws it on a cache miss.
  void Answer(http::Exchange& ex,
              const std::string& layer,
              const TileKey& key,
              bool inside,
              const std::function<RgbaImage()>& render);

  TileCacheStats stats() const { return cache_.stats(); }

 private:
  TileCache cache_;
  std::string empty_tile_;  // PNG of a transparent tile.
};

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_TILE_HTTP_H_
