#ifndef RFS_SERVER_TILES_TILE_GRID_H_
#define RFS_SERVER_TILES_TILE_GRID_H_

#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs::server::tiles {

// The tile pyramid of the viewer (docs/api.md, "Tiles"): XYZ tiles of 256 px,
// y down, in the building frame, as Leaflet's CRS.Simple lays them out with
// latitude = building y and longitude = building x (metres). At zoom z one
// pixel is 2^-z metres, so tile (z, x, y) covers building x in
// [x, x + 1) * 256 * 2^-z and building y in (-(y + 1), -y] * 256 * 2^-z:
// tile rows grow southwards (towards -y) and the building's origin is the
// corner of tiles (z, 0, 0), (z, -1, 0), (z, 0, -1) and (z, -1, -1).
inline constexpr int kTileSizePx = 256;
inline constexpr int kMinZoom = 0;   // 1 m a pixel, 256 m a tile.
inline constexpr int kMaxZoom = 12;  // 0.24 mm a pixel.
// Tiles exist for building coordinates within +-kHalfExtentM of the origin
// (x and y from -2^(z+4) to 2^(z+4) - 1 at zoom z); beyond that a request is
// malformed, not merely empty.
inline constexpr double kHalfExtentM = 4096;

struct TileKey {
  int z = 0;
  int64_t x = 0;
  int64_t y = 0;
  friend bool operator==(const TileKey&, const TileKey&) = default;
  std::string ToString() const;  // "z/x/y"
};

// Metres a pixel at zoom z.
double MetresPerPixel(int z);

// The building-frame rectangle a tile covers, metres.
struct TileBounds {
  double min_x_m = 0;
  double max_x_m = 0;
  double min_y_m = 0;
  double max_y_m = 0;
};
TileBounds BoundsOf(const TileKey& key);

// The building point at the centre of pixel (px, py) of the tile (px right,
// py down, from 0).
struct BuildingPoint {
  double x_m = 0;
  double y_m = 0;
};
BuildingPoint PixelCentre(const TileKey& key, int px, int py);

// Parses the path parameters of ".../tiles/{z}/{x}/{y}.png": decimal
// integers (x and y may be negative), z in [kMinZoom, kMaxZoom], x and y
// inside the pyramid. kInvalidArgument naming the bad part otherwise.
StatusOr<TileKey> ParseTileKey(std::string_view z,
                               std::string_view x,
                               std::string_view y);

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_TILE_GRID_H_
