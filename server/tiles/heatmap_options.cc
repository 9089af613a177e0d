// The one description of the AP heatmaps' options (core/options.h): the
// ranges Validate() checks, and the names, units and docs. The header says
// why each default is what it is.

#include "server/tiles/heatmap_tiles.h"

namespace rfs::server::tiles {

const OptionSchema<HeatmapOptions>& HeatmapOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<HeatmapOptions>();
    s->Add("radius_m",
           RFS_OPTION_FIELD(radius_m),
           {.unit = "m",
            .min = 0.1,
            .max = 100,
            .doc = "Sites farther than this from a pixel do not colour it "
                   "(transparent with none); raising it paints farther from "
                   "the surveyed path."})
        .Add("power",
             RFS_OPTION_FIELD(power),
             {.min = 0.1,
              .max = 16,
              .doc = "Inverse-distance weight exponent (Shepard); raising it "
                     "holds each site's value further before it blends into "
                     "the next."})
        .Add("min_dbm",
             RFS_OPTION_FIELD(min_dbm),
             {.unit = "dBm",
              .min = -150,
              .max = 0,
              .doc = "Weaker signals take the colour scale's first colour."})
        .Add("max_dbm",
             RFS_OPTION_FIELD(max_dbm),
             {.unit = "dBm",
              .min = -150,
              .max = 0,
              .doc = "Stronger signals take its last colour."})
        .Add("alpha",
             RFS_OPTION_FIELD(alpha),
             {.min = 0,
              .max = 255,
              .doc = "Opacity of painted pixels, so the floor plan shows "
                     "through."});
    return s;
  }();
  return *schema;
}

Status HeatmapOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this));
  if (!(min_dbm < max_dbm)) {
    return InvalidArgumentError("must be below max_dbm", "min_dbm");
  }
  return Status::Ok();
}

}  // namespace rfs::server::tiles
