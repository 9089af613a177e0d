#include "server/tiles/heatmap_tiles.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace rfs::server::tiles {

const std::vector<ColourStop>& HeatmapRamp() {
  // Viridis at five stops: perceptually even and readable by colour-blind
  // people; dark is weak, yellow strong.
  static const std::vector<ColourStop> kRamp = {
      {0.00, {68, 1, 84}},
      {0.25, {59, 82, 139}},
      {0.50, {33, 145, 140}},
      {0.75, {94, 201, 98}},
      {1.00, {253, 231, 37}},
  };
  return kRamp;
}

std::array<uint8_t, 3> HeatmapColour(double dbm, const HeatmapOptions& o) {
  const auto& ramp = HeatmapRamp();
  const double f =
      std::clamp((dbm - o.min_dbm) / (o.max_dbm - o.min_dbm), 0.0, 1.0);
  size_t i = 1;
  while (i + 1 < ramp.size() && ramp[i].fraction < f) ++i;
  const ColourStop& a = ramp[i - 1];
  const ColourStop& b = ramp[i];
  const double t = (f - a.fraction) / (b.fraction - a.fraction);
  std::array<uint8_t, 3> out{};
  for (int c = 0; c < 3; ++c) {
    out[c] = static_cast<uint8_t>(
        std::lround(a.rgb[c] + t * (static_cast<double>(b.rgb[c]) - a.rgb[c])));
  }
  return out;
}

HeatmapTileRenderer::HeatmapTileRenderer(std::vector<ApSite> sites,
                                         HeatmapOptions options)
    : sites_(std::move(sites)), options_(options) {
  if (sites_.empty()) return;
  min_x_ = max_x_ = sites_[0].x_m;
  min_y_ = max_y_ = sites_[0].y_m;
  for (const ApSite& s : sites_) {
    min_x_ = std::min(min_x_, s.x_m);
    max_x_ = std::max(max_x_, s.x_m);
    min_y_ = std::min(min_y_, s.y_m);
    max_y_ = std::max(max_y_, s.y_m);
  }
  const double r = options_.radius_m;
  cols_ = static_cast<int>(std::floor((max_x_ - min_x_) / r)) + 1;
  rows_ = static_cast<int>(std::floor((max_y_ - min_y_) / r)) + 1;
  buckets_.resize(static_cast<size_t>(cols_) * rows_);
  for (size_t k = 0; k < sites_.size(); ++k) {
    const int c = static_cast<int>((sites_[k].x_m - min_x_) / r);
    const int w = static_cast<int>((sites_[k].y_m - min_y_) / r);
    buckets_[static_cast<size_t>(w) * cols_ + c].push_back(static_cast<int>(k));
  }
}

bool HeatmapTileRenderer::Intersects(const TileKey& key) const {
  if (sites_.empty()) return false;
  const TileBounds t = BoundsOf(key);
  const double r = options_.radius_m;
  return t.max_x_m > min_x_ - r && t.min_x_m < max_x_ + r &&
         t.max_y_m > min_y_ - r && t.min_y_m < max_y_ + r;
}

std::optional<double> HeatmapTileRenderer::ValueAt(double x_m,
                                                   double y_m) const {
  if (sites_.empty()) return std::nullopt;
  const double r = options_.radius_m;
  const int c0 = static_cast<int>(std::floor((x_m - min_x_) / r));
  const int w0 = static_cast<int>(std::floor((y_m - min_y_) / r));
  double sum_w = 0, sum_v = 0;
  const double r2 = r * r;
  for (int w = std::max(0, w0 - 1); w <= std::min(rows_ - 1, w0 + 1); ++w) {
    for (int c = std::max(0, c0 - 1); c <= std::min(cols_ - 1, c0 + 1); ++c) {
      for (int k : buckets_[static_cast<size_t>(w) * cols_ + c]) {
        const ApSite& s = sites_[k];
        const double dx = s.x_m - x_m;
        const double dy = s.y_m - y_m;
        const double d2 = dx * dx + dy * dy;
        if (d2 > r2) continue;
        if (d2 < 1e-12) return s.mean_rssi_dbm;
        const double weight = options_.power == 2.0
                                  ? 1.0 / d2
                                  : std::pow(d2, -options_.power / 2);
        sum_w += weight;
        sum_v += weight * s.mean_rssi_dbm;
      }
    }
  }
  if (sum_w == 0) return std::nullopt;
  return sum_v / sum_w;
}

RgbaImage HeatmapTileRenderer::Render(const TileKey& key) const {
  RgbaImage img(kTileSizePx, kTileSizePx);
  if (!Intersects(key)) return img;
  for (int py = 0; py < kTileSizePx; ++py) {
    for (int px = 0; px < kTileSizePx; ++px) {
      const BuildingPoint p = PixelCentre(key, px, py);
      const std::optional<double> v = ValueAt(p.x_m, p.y_m);
      if (!v) continue;
      const auto rgb = HeatmapColour(*v, options_);
      uint8_t* d = img.at(px, py);
      d[0] = rgb[0];
      d[1] = rgb[1];
      d[2] = rgb[2];
      d[3] = options_.alpha;
    }
  }
  return img;
}

}  // namespace rfs::server::tiles
