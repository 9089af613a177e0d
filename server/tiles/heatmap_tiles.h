#ifndef RFS_SERVER_TILES_HEATMAP_TILES_H_
#define RFS_SERVER_TILES_HEATMAP_TILES_H_

#include <array>
#include <cstdint>
#include <vector>

#include "core/options.h"
#include "core/status.h"
#include "server/tiles/png.h"
#include "server/tiles/tile_grid.h"

namespace rfs::server::tiles {

// A site's mean signal of one AP, building frame.
struct ApSite {
  double x_m = 0;
  double y_m = 0;
  double mean_rssi_dbm = 0;
};

struct HeatmapOptions {
  // Sites farther than this from a pixel do not contribute to it, and a
  // pixel with none within it is transparent ("no data"). The fingerprint
  // sites are 2 m apart along the path, so 2.5 m fills the corridor the
  // robot drove without painting rooms it never entered; raising it paints
  // farther from the path.
  double radius_m = 2.5;
  // Inverse-distance weight exponent (Shepard): raising it makes each site's
  // value hold further before blending into the next.
  double power = 2.0;
  // The colour scale's ends (dBm): weaker signals take the first colour,
  // stronger the last. -95..-35 dBm spans what a 2.4/5 GHz scanner reports
  // from the noise floor to next to the AP.
  double min_dbm = -95;
  double max_dbm = -35;
  uint8_t alpha = 190;  // Of painted pixels, so the floor plan shows through.

  // The options' one description (heatmap_options.cc).
  static const OptionSchema<HeatmapOptions>& Schema();
  // InvalidArgument naming the field ("radius_m"): the schema's ranges,
  // then min_dbm < max_dbm.
  Status Validate() const;
};

// The colour ramp of heatmaps and their legend: (fraction 0..1, RGB).
struct ColourStop {
  double fraction = 0;
  std::array<uint8_t, 3> rgb{};
};
const std::vector<ColourStop>& HeatmapRamp();
std::array<uint8_t, 3> HeatmapColour(double dbm, const HeatmapOptions& o);

// Renders one AP's signal over a fingerprint map's sites: at each pixel the
// inverse-distance-weighted mean (power `power`) of the per-site means within
// `radius_m`, coloured by HeatmapRamp between min_dbm and max_dbm;
// transparent where no site is within the radius. Immutable; thread-safe.
class HeatmapTileRenderer {
 public:
  HeatmapTileRenderer(std::vector<ApSite> sites, HeatmapOptions options);

  bool Intersects(const TileKey& key) const;
  RgbaImage Render(const TileKey& key) const;
  // The interpolated value at a building point, or nullopt with no site in
  // range (what Render colours).
  std::optional<double> ValueAt(double x_m, double y_m) const;

 private:
  std::vector<ApSite> sites_;
  HeatmapOptions options_;
  // Sites bucketed on a square grid of radius_m cells from (min_x, min_y).
  double min_x_ = 0, min_y_ = 0, max_x_ = 0, max_y_ = 0;
  int cols_ = 0, rows_ = 0;
  std::vector<std::vector<int>> buckets_;
};

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_HEATMAP_TILES_H_
