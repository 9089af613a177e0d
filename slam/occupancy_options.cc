// The one description of the occupancy options (core/options.h): a grid's
// map_server export and the crispness statistics of scans at poses. The
// ranges are what Validate() checks; the headers say why each default is
// what it is.

#include <string>

#include "slam/occupancy.h"
#include "slam/occupancy_grid.h"

namespace rfs::slam {

const OptionSchema<Nav2MapOptions>& Nav2MapOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<Nav2MapOptions>();
    s->Add("image_file_name",
           RFS_OPTION_FIELD(image_file_name),
           {.doc = "The image file the YAML names (map_server resolves it "
                   "beside the YAML)."})
        .AddEnum("mode",
                 RFS_OPTION_FIELD(mode),
                 EnumNames({Nav2MapMode::kTrinary, Nav2MapMode::kScale},
                           Nav2MapModeName),
                 "trinary: every pixel occupied, free or unknown; scale: the "
                 "grey levels between the thresholds kept as intermediate "
                 "occupancy.")
        .Add("occupied_thresh",
             RFS_OPTION_FIELD(occupied_thresh),
             {.min = 0,
              .max = 1,
              .doc = "A probability at or above this is a wall (pixel 0)."})
        .Add("free_thresh",
             RFS_OPTION_FIELD(free_thresh),
             {.min = 0,
              .max = 1,
              .doc = "A probability at or below this is free (pixel 254); "
                     "0.196 so that map_server's unknown grey 205 stays "
                     "unknown."});
    return s;
  }();
  return *schema;
}

Status Nav2MapOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "Nav2MapOptions"));
  if (image_file_name.empty() ||
      image_file_name.find_first_of("\n\r\"'#:") != std::string::npos) {
    return InvalidArgumentError(
        "must be a non-empty file name without quotes, '#', ':' or line "
        "breaks (it is written unquoted into the YAML)",
        "Nav2MapOptions.image_file_name");
  }
  if (!(free_thresh < occupied_thresh)) {
    return InvalidArgumentError("needs 0 <= free_thresh < occupied_thresh <= 1",
                                "Nav2MapOptions.free_thresh");
  }
  return Status::Ok();
}

const OptionSchema<OccupancyStatsOptions>& OccupancyStatsOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<OccupancyStatsOptions>();
    s->Add("cell_size_m",
           RFS_OPTION_FIELD(cell_size_m),
           {.unit = "m",
            .min = 0.005,
            .max = 10,
            .doc = "Grid cell size; raising it hides small pose errors "
                   "(they stay within one cell)."})
        .Add("min_observations",
             RFS_OPTION_FIELD(min_observations),
             {.min = 1,
              .max = 1000000,
              .doc = "Cells crossed or hit fewer times are not counted "
                     "(unobserved)."})
        .Add("wall_min_hit_fraction",
             RFS_OPTION_FIELD(wall_min_hit_fraction),
             {.min = 0,
              .max = 1,
              .doc = "hits / (hits + misses) at or above this: clearly "
                     "wall."})
        .Add("free_max_hit_fraction",
             RFS_OPTION_FIELD(free_max_hit_fraction),
             {.min = 0,
              .max = 1,
              .doc = "At or below this: clearly free (in between: "
                     "ambiguous)."})
        .Add("min_range_m",
             RFS_OPTION_FIELD(min_range_m),
             {.unit = "m",
              .min = 0,
              .max = 100,
              .doc = "Nearer returns are ignored (the robot's own body)."})
        .Add("max_cells",
             RFS_OPTION_FIELD(max_cells),
             {.min = 1,
              .max = 1e9,
              .doc = "Bound on the grid's cells, against runaway "
                     "trajectories."});
    return s;
  }();
  return *schema;
}

Status OccupancyStatsOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "OccupancyStatsOptions"));
  if (!(free_max_hit_fraction < wall_min_hit_fraction)) {
    return InvalidArgumentError("must be below wall_min_hit_fraction (" +
                                    std::to_string(wall_min_hit_fraction) + ")",
                                "OccupancyStatsOptions.free_max_hit_fraction");
  }
  return Status::Ok();
}

}  // namespace rfs::slam
