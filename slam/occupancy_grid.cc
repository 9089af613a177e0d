#include "slam/occupancy_grid.h"

#include <cmath>
#include <cstdio>

namespace rfs::slam {

int64_t OccupancyGrid::KnownCells() const {
  int64_t known = 0;
  for (float p : occupancy) known += p >= 0 ? 1 : 0;
  return known;
}

Status OccupancyGrid::Validate() const {
  if (width_cells <= 0 || height_cells <= 0) {
    return InvalidArgumentError("the grid is empty (" +
                                std::to_string(width_cells) + " x " +
                                std::to_string(height_cells) + " cells)");
  }
  if (!(resolution_m > 0) || !std::isfinite(resolution_m)) {
    return InvalidArgumentError("must be positive and finite",
                                "OccupancyGrid.resolution_m");
  }
  if (!std::isfinite(origin_x_m) || !std::isfinite(origin_y_m)) {
    return InvalidArgumentError("must be finite", "OccupancyGrid.origin");
  }
  const size_t cells =
      static_cast<size_t>(width_cells) * static_cast<size_t>(height_cells);
  if (occupancy.size() != cells) {
    return InvalidArgumentError(std::to_string(occupancy.size()) +
                                    " values for " +
                                    std::to_string(width_cells) + " x " +
                                    std::to_string(height_cells) + " cells",
                                "OccupancyGrid.occupancy");
  }
  for (size_t k = 0; k < cells; ++k) {
    const float p = occupancy[k];
    if (!(p == kUnknown || (p >= 0 && p <= 1))) {
      return InvalidArgumentError(
          "value " + std::to_string(p) + " is neither in [0, 1] nor unknown",
          "OccupancyGrid.occupancy[" + std::to_string(k) + "]");
    }
  }
  return Status::Ok();
}

std::string_view Nav2MapModeName(Nav2MapMode mode) {
  return mode == Nav2MapMode::kScale ? "scale" : "trinary";
}

StatusOr<Nav2MapFiles> EncodeNav2Map(const OccupancyGrid& grid,
                                     const Nav2MapOptions& options) {
  RFS_RETURN_IF_ERROR(grid.Validate());
  RFS_RETURN_IF_ERROR(options.Validate());
  constexpr unsigned char kOccupied = 0, kFree = 254, kUnknownGrey = 205;
  Nav2MapFiles files;
  char header[96];
  std::snprintf(header,
                sizeof(header),
                "P5\n# rfsurvey %.6g m/pixel\n%d %d\n255\n",
                grid.resolution_m,
                grid.width_cells,
                grid.height_cells);
  files.pgm = header;
  const size_t header_bytes = files.pgm.size();
  files.pgm.resize(header_bytes + static_cast<size_t>(grid.width_cells) *
                                      static_cast<size_t>(grid.height_cells));
  size_t out = header_bytes;
  for (int j = grid.height_cells - 1; j >= 0; --j) {  // North edge first.
    for (int i = 0; i < grid.width_cells; ++i) {
      const float p = grid.at(i, j);
      unsigned char pixel = kUnknownGrey;
      if (p >= 0) {
        if (options.mode == Nav2MapMode::kScale) {
          pixel = static_cast<unsigned char>(std::lround(255.0 * (1.0 - p)));
        } else if (p >= options.occupied_thresh) {
          pixel = kOccupied;
        } else if (p <= options.free_thresh) {
          pixel = kFree;
        }
      }
      files.pgm[out++] = static_cast<char>(pixel);
    }
  }
  auto number = [](double v) {
    char text[32];
    std::snprintf(text, sizeof(text), "%.9g", v);
    return std::string(text);
  };
  files.yaml =
      "image: " + options.image_file_name +
      "\nmode: " + std::string(Nav2MapModeName(options.mode)) +
      "\nresolution: " + number(grid.resolution_m) + "\norigin: [" +
      number(grid.origin_x_m) + ", " + number(grid.origin_y_m) +
      ", 0]\nnegate: 0\noccupied_thresh: " + number(options.occupied_thresh) +
      "\nfree_thresh: " + number(options.free_thresh) + "\n";
  return files;
}

}  // namespace rfs::slam
