#include "server/tiles/tile_http.h"

#include <cmath>
#include <cstdio>

namespace rfs::server::tiles {
namespace {

// Whether the request's If-None-Match names `etag` (or is "*").
bool NoneMatch(const http::Exchange& ex, const std::string& etag) {
  const std::string given = ex.req.get_header_value("If-None-Match");
  if (given.empty()) return false;
  if (given == "*") return true;
  return given.find(etag) != std::string::npos;
}

double Round6(double v) { return std::round(v * 1e6) / 1e6; }

std::string HexColour(const std::array<uint8_t, 3>& rgb) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "#%02x%02x%02x", rgb[0], rgb[1], rgb[2]);
  return buf;
}

}  // namespace

void NotFound(http::Exchange& ex, std::string message, nlohmann::json details) {
  ex.Error(404, http::code::kNotFound, std::move(message), std::move(details));
}

bool AnswerNotModified(http::Exchange& ex,
                       const std::string& etag,
                       const char* cache_control) {
  ex.res.set_header("ETag", etag);
  ex.res.set_header("Cache-Control", cache_control);
  if (!NoneMatch(ex, etag)) return false;
  ex.res.status = 304;
  return true;
}

std::optional<TileKey> ParseKey(http::Exchange& ex, size_t first_param) {
  auto key = ParseTileKey(ex.PathParam(first_param),
                          ex.PathParam(first_param + 1),
                          ex.PathParam(first_param + 2));
  if (!key.ok()) {
    ex.Error(400,
             http::code::kInvalidArgument,
             key.status().message(),
             {{"parameter", key.status().context()}});
    return std::nullopt;
  }
  return *key;
}

nlohmann::json Point(double x, double y) {
  return nlohmann::json::array({Round6(x), Round6(y)});
}

nlohmann::json LegendJson(const HeatmapOptions& o) {
  nlohmann::json stops = nlohmann::json::array();
  for (const auto& s : HeatmapRamp()) {
    stops.push_back({{"dbm", o.min_dbm + s.fraction * (o.max_dbm - o.min_dbm)},
                     {"color", HexColour(s.rgb)}});
  }
  return {{"unit", "dBm"},
          {"min_dbm", o.min_dbm},
          {"max_dbm", o.max_dbm},
          {"stops", stops},
          {"radius_m", o.radius_m},
          {"interpolation",
           "inverse-distance weighted mean of the sites' mean RSSI within "
           "radius_m; transparent beyond"}};
}

TileResponder::TileResponder(TileCacheOptions options)
    : cache_(std::move(options)) {
  auto png = EncodePng(RgbaImage(kTileSizePx, kTileSizePx), kTilePngLevel);
  if (png.ok()) empty_tile_ = std::move(*png);
}

void TileResponder::Answer(http::Exchange& ex,
                           const std::string& layer,
                           const TileKey& key,
                           bool inside,
                           const std::function<RgbaImage()>& render) {
  // Every tile off its layer is the same transparent image.
  const std::string cache_key =
      inside ? layer + "/" + key.ToString() : std::string("empty");
  const std::string etag = TileCache::ETagOf(cache_key);
  if (AnswerNotModified(ex, etag, kTileCacheControl)) return;
  auto tile = cache_.Get(cache_key, [&]() -> StatusOr<std::string> {
    if (!inside) return empty_tile_;
    return EncodePng(render(), kTilePngLevel);
  });
  if (!tile.ok()) return ex.StatusError(tile.status());
  ex.res.status = 200;
  ex.res.set_header("ETag", tile->etag);
  ex.res.set_header("Cache-Control", kTileCacheControl);
  ex.res.set_content(*tile->png, "image/png");
}

}  // namespace rfs::server::tiles
