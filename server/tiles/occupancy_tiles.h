#ifndef RFS_SERVER_TILES_OCCUPANCY_TILES_H_
#define RFS_SERVER_TILES_OCCUPANCY_TILES_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "server/tiles/png.h"
#include "server/tiles/tile_grid.h"

namespace rfs::server::tiles {

// The artifacts a SLAM variant stores for its occupancy grid, in the
// convention of ROS nav2's map_server: an 8- or 16-bit PGM image (row 0 at the
// top, +y) and a YAML file with `resolution` (m a cell), `origin` [x, y, yaw]
// (the pose of the image's lower-left corner in the grid's frame), `negate`,
// `occupied_thresh`, `free_thresh` and `mode` (trinary, scale or raw). One
// extension: `frame: map|building` says which frame the grid is in (map,
// the run's own SLAM frame, when absent; nav2 ignores the key).
inline constexpr const char* kGridImageArtifact = "map.pgm";
inline constexpr const char* kGridYamlArtifact = "map.yaml";

// A decoded grid: cells row by row from the bottom (cells[j * width + i] is
// column i, row j counted upwards from the origin), each -1 (unknown) or an
// occupancy from 0 (free) to 100 (occupied), as nav2's OccupancyGrid.
struct OccupancyGrid {
  int width = 0;
  int height = 0;
  double resolution_m = 0.05;
  Rigid2d frame_T_origin;  // The lower-left corner in `frame`.
  std::string frame = "map";
  std::vector<int8_t> cells;

  int8_t At(int i, int j) const {
    return cells[static_cast<size_t>(j) * width + i];
  }
};

// Parses map.yaml and map.pgm as nav2's map_server loads them: a pixel's
// occupancy is 1 - value / maxval (value / maxval with `negate: 1`); in
// trinary mode above occupied_thresh is 100, below free_thresh 0, unknown
// otherwise; in scale mode values in between are scaled to 1..99; in raw mode
// the pixel value is the occupancy (255 or above 100: unknown). Unknown YAML
// keys are ignored, as nav2 does. kInvalidArgument naming the file and field
// for anything malformed (a missing resolution or origin, thresholds outside
// [0, 1] or free above occupied, a truncated image, more than 64 Mi cells).
StatusOr<OccupancyGrid> ParseNav2Map(std::string_view yaml,
                                     std::string_view pgm);

// Writes a grid back as nav2's trinary map.yaml + map.pgm (for tests and
// for variants that make a grid: 0 occupied, 254 free, 205 unknown).
struct Nav2MapFiles {
  std::string yaml;
  std::string pgm;
};
Nav2MapFiles FormatNav2Map(const OccupancyGrid& grid);

// Renders tiles of one grid placed in the building frame by
// `building_T_frame` (the grid's frame to building). Pixels show the grid
// cell under their centre: occupied near black (20, 20, 20), free white,
// occupancies in between in grey, all opaque; unknown cells and everything
// outside the grid are transparent. When a pixel spans several cells the
// most occupied one shows (a max-pooled pyramid), so that thin walls stay
// visible at low zoom. Immutable after construction; thread-safe.
class OccupancyTileRenderer {
 public:
  OccupancyTileRenderer(OccupancyGrid grid, const Rigid2d& building_T_frame);

  // Whether any pixel of the tile can fall on the grid.
  bool Intersects(const TileKey& key) const;
  RgbaImage Render(const TileKey& key) const;

  const OccupancyGrid& grid() const { return grid_; }
  // The grid's corners' bounding box in the building frame.
  const TileBounds& bounds() const { return bounds_; }

 private:
  struct Level {
    int width = 0;
    int height = 0;
    std::vector<int8_t> cells;
  };
  OccupancyGrid grid_;
  Rigid2d building_T_frame_;
  std::vector<Level> levels_;  // levels_[0] is the grid; each halves it.
  TileBounds bounds_;
};

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_OCCUPANCY_TILES_H_
