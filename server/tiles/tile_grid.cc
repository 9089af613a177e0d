#include "server/tiles/tile_grid.h"

#include <cmath>
#include <optional>

namespace rfs::server::tiles {
namespace {

std::optional<int64_t> ParseInt(std::string_view s) {
  bool negative = false;
  if (!s.empty() && s[0] == '-') {
    negative = true;
    s.remove_prefix(1);
  }
  if (s.empty() || s.size() > 12) return std::nullopt;
  int64_t v = 0;
  for (char c : s) {
    if (c < '0' || c > '9') return std::nullopt;
    v = v * 10 + (c - '0');
  }
  return negative ? -v : v;
}

}  // namespace

std::string TileKey::ToString() const {
  return std::to_string(z) + "/" + std::to_string(x) + "/" + std::to_string(y);
}

double MetresPerPixel(int z) { return std::ldexp(1.0, -z); }

TileBounds BoundsOf(const TileKey& key) {
  const double span = kTileSizePx * MetresPerPixel(key.z);
  TileBounds b;
  b.min_x_m = static_cast<double>(key.x) * span;
  b.max_x_m = b.min_x_m + span;
  b.max_y_m = -static_cast<double>(key.y) * span;
  b.min_y_m = b.max_y_m - span;
  return b;
}

BuildingPoint PixelCentre(const TileKey& key, int px, int py) {
  const double mpp = MetresPerPixel(key.z);
  const double span = kTileSizePx * mpp;
  return {(static_cast<double>(key.x) * span) + (px + 0.5) * mpp,
          -((static_cast<double>(key.y) * span) + (py + 0.5) * mpp)};
}

StatusOr<TileKey> ParseTileKey(std::string_view z,
                               std::string_view x,
                               std::string_view y) {
  const auto zv = ParseInt(z);
  if (!zv || *zv < kMinZoom || *zv > kMaxZoom) {
    return InvalidArgumentError(
        "zoom '" + std::string(z) + "' is not an integer from " +
            std::to_string(kMinZoom) + " to " + std::to_string(kMaxZoom),
        "z");
  }
  const int64_t limit = static_cast<int64_t>(
      kHalfExtentM / (kTileSizePx * MetresPerPixel(static_cast<int>(*zv))));
  const std::string range = " at zoom " + std::to_string(*zv) + " (from " +
                            std::to_string(-limit) + " to " +
                            std::to_string(limit - 1) + ")";
  const auto xv = ParseInt(x);
  if (!xv || *xv < -limit || *xv >= limit) {
    return InvalidArgumentError(
        "tile column '" + std::string(x) + "' is not an integer" + range, "x");
  }
  const auto yv = ParseInt(y);
  if (!yv || *yv < -limit || *yv >= limit) {
    return InvalidArgumentError(
        "tile row '" + std::string(y) + "' is not an integer" + range, "y");
  }
  return TileKey{static_cast<int>(*zv), *xv, *yv};
}

}  // namespace rfs::server::tiles
