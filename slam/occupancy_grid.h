#ifndef RFS_SLAM_OCCUPANCY_GRID_H_
#define RFS_SLAM_OCCUPANCY_GRID_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/status.h"

namespace rfs::slam {

// A probabilistic occupancy grid in a run's `map` frame, axis-aligned: cell
// (i, j) covers [origin_x + i * res, origin_x + (i + 1) * res) x [origin_y + j
// * res, ...) in metres, i to the east (x), j to the north (y), so row j = 0
// is the southernmost. Each cell holds the probability that it is occupied,
// in [0, 1], or kUnknown when nothing observed it. The type SLAM methods hand
// to exports and tiles.
struct OccupancyGrid {
  static constexpr float kUnknown = -1.0f;

  int width_cells = 0;
  int height_cells = 0;
  double resolution_m = 0.05;
  // The map-frame position of the south-west corner of cell (0, 0).
  double origin_x_m = 0;
  double origin_y_m = 0;
  std::vector<float> occupancy;  // width * height, row-major from j = 0.

  float at(int i, int j) const {
    return occupancy[static_cast<size_t>(j) * static_cast<size_t>(width_cells) +
                     static_cast<size_t>(i)];
  }
  // Cells with a probability (not unknown).
  int64_t KnownCells() const;
  // InvalidArgument when the size, resolution or a value is inconsistent.
  Status Validate() const;
};

// How map_server (ROS 1 and Nav2) reads the image: `trinary` thresholds every
// pixel into occupied, free or unknown; `scale` keeps the grey levels between
// the thresholds as intermediate occupancy.
enum class Nav2MapMode { kTrinary, kScale };
std::string_view Nav2MapModeName(Nav2MapMode mode);

struct Nav2MapOptions {
  // The image file name written into the YAML `image:` field (map_server
  // resolves it relative to the YAML file).
  std::string image_file_name = "map.pgm";
  Nav2MapMode mode = Nav2MapMode::kTrinary;
  // map_saver's thresholds, also written into the YAML: a probability at or
  // above occupied_thresh is a wall (pixel 0), at or below free_thresh free
  // (pixel 254); in between, and unknown cells, pixel 205 (map_saver's
  // unknown grey). 0.196 rather than Nav2's 0.25 because map_server reads
  // the unknown grey 205 back as occupancy 1 - 205/255 = 0.196, which a
  // free_thresh of 0.25 would turn into free space.
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;

  // The options' one description (occupancy_options.cc).
  static const OptionSchema<Nav2MapOptions>& Schema();
  // InvalidArgument naming the field ("Nav2MapOptions.free_thresh"): the
  // schema's ranges, then the image file name's characters and
  // free_thresh < occupied_thresh.
  Status Validate() const;
};

// The two files of a map_server map: a binary 8-bit PGM ("P5", rows from the
// north edge down, as image viewers and map_server expect) and its YAML
// (image, mode, resolution, origin [x, y, yaw] of the south-west corner,
// negate 0, occupied_thresh, free_thresh).
struct Nav2MapFiles {
  std::string pgm;
  std::string yaml;
};

// In scale mode each known cell's pixel is round(255 * (1 - p)) (map_server
// reads occupancy (255 - pixel) / 255 back); unknown cells are 205. Errors:
// InvalidArgument for a bad grid, an empty grid, or bad options (naming the
// field).
StatusOr<Nav2MapFiles> EncodeNav2Map(const OccupancyGrid& grid,
                                     const Nav2MapOptions& options = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_OCCUPANCY_GRID_H_
