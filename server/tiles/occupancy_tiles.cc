#include "server/tiles/occupancy_tiles.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>

namespace rfs::server::tiles {
namespace {

constexpr int64_t kMaxCells = 64ll << 20;

std::string_view Trim(std::string_view s) {
  while (!s.empty() &&
         (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() &&
         (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::optional<double> ParseNumber(std::string_view s) {
  s = Trim(s);
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) {
    return std::nullopt;
  }
  return v;
}

using FlatYaml = std::map<std::string, std::string, std::less<>>;

// The top-level `key: value` pairs of a nav2 map.yaml (flat, with flow
// lists such as `origin: [-1.0, -2.5, 0.0]`).
StatusOr<FlatYaml> ParseFlatYaml(std::string_view text) {
  FlatYaml out;
  int line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    // A '#' outside quotes starts a comment.
    char quote = 0;
    for (size_t i = 0; i < line.size(); ++i) {
      const char c = line[i];
      if (quote != 0) {
        if (c == quote) quote = 0;
      } else if (c == '"' || c == '\'') {
        quote = c;
      } else if (c == '#') {
        line = line.substr(0, i);
        break;
      }
    }
    if (Trim(line).empty() || Trim(line) == "---") continue;
    const size_t colon = line.find(':');
    if (colon == std::string_view::npos) {
      return InvalidArgumentError(
          "line is not 'key: value'",
          std::string(kGridYamlArtifact) + ":" + std::to_string(line_no));
    }
    std::string_view key = Trim(line.substr(0, colon));
    std::string_view value = Trim(line.substr(colon + 1));
    if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') &&
        value.back() == value.front()) {
      value = value.substr(1, value.size() - 2);
    }
    out[std::string(key)] = std::string(value);
  }
  return out;
}

Status YamlError(std::string_view field, std::string message) {
  return InvalidArgumentError(
      std::move(message),
      std::string(kGridYamlArtifact) + ": " + std::string(field));
}

// Reads the next header token of a PGM (skipping blanks and # comments).
std::optional<int64_t> PgmToken(std::string_view pgm, size_t& pos) {
  while (pos < pgm.size()) {
    const char c = pgm[pos];
    if (c == '#') {
      while (pos < pgm.size() && pgm[pos] != '\n') ++pos;
    } else if (c == ' ' || c == '\t' || c == '\r' || c == '\n') {
      ++pos;
    } else {
      break;
    }
  }
  int64_t v = 0;
  size_t digits = 0;
  while (pos < pgm.size() && pgm[pos] >= '0' && pgm[pos] <= '9' &&
         digits < 12) {
    v = v * 10 + (pgm[pos] - '0');
    ++pos;
    ++digits;
  }
  if (digits == 0) return std::nullopt;
  return v;
}

StatusOr<double> YamlNumber(const FlatYaml& kv,
                            std::string_view key,
                            std::optional<double> fallback) {
  auto it = kv.find(key);
  if (it == kv.end()) {
    if (fallback) return *fallback;
    return YamlError(key, "missing");
  }
  const auto v = ParseNumber(it->second);
  if (!v) return YamlError(key, "'" + it->second + "' is not a number");
  return *v;
}

// The flow list `[x, y, yaw]` of map.yaml's origin.
StatusOr<Rigid2d> ParseOrigin(std::string_view text) {
  std::string_view o = Trim(text);
  if (o.size() < 2 || o.front() != '[' || o.back() != ']') {
    return YamlError("origin", "must be a list [x, y, yaw]");
  }
  o = o.substr(1, o.size() - 2);
  double v[3];
  for (int i = 0; i < 3; ++i) {
    const size_t comma = o.find(',');
    if ((i < 2) != (comma != std::string_view::npos)) {
      return YamlError("origin", "must hold three numbers [x, y, yaw]");
    }
    const auto n = ParseNumber(o.substr(0, comma));
    if (!n) return YamlError("origin", "must hold three numbers [x, y, yaw]");
    v[i] = *n;
    o = comma == std::string_view::npos ? std::string_view()
                                        : o.substr(comma + 1);
  }
  return Rigid2d(v[0], v[1], v[2]);
}

// How map.yaml turns a pixel into a cell (nav2's map_server rules).
struct ShadeRule {
  std::string mode = "trinary";
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;

  int8_t Cell(int64_t value, double maxval) const {
    if (mode == "raw")
      return value > 100 ? int8_t{-1} : static_cast<int8_t>(value);
    const double shade = static_cast<double>(value) / maxval;
    const double occ = negate ? shade : 1.0 - shade;
    if (occ > occupied_thresh) return 100;
    if (occ < free_thresh) return 0;
    if (mode == "scale") {
      return static_cast<int8_t>(1 +
                                 std::lround(98 * (occ - free_thresh) /
                                             (occupied_thresh - free_thresh)));
    }
    return -1;
  }
};

// map.yaml: the grid without its cells, and the rule for them.
struct Nav2Yaml {
  OccupancyGrid grid;
  ShadeRule rule;
};

StatusOr<Nav2Yaml> ParseMapYaml(std::string_view yaml) {
  RFS_ASSIGN_OR_RETURN(const FlatYaml kv, ParseFlatYaml(yaml));
  Nav2Yaml out;
  OccupancyGrid& grid = out.grid;
  RFS_ASSIGN_OR_RETURN(grid.resolution_m,
                       YamlNumber(kv, "resolution", std::nullopt));
  if (!(grid.resolution_m > 0)) {
    return YamlError("resolution", "must be above 0 (metres a cell)");
  }
  auto origin_it = kv.find("origin");
  if (origin_it == kv.end()) return YamlError("origin", "missing");
  RFS_ASSIGN_OR_RETURN(grid.frame_T_origin, ParseOrigin(origin_it->second));
  RFS_ASSIGN_OR_RETURN(const double negate, YamlNumber(kv, "negate", 0.0));
  if (negate != 0 && negate != 1) return YamlError("negate", "must be 0 or 1");
  ShadeRule& rule = out.rule;
  rule.negate = negate != 0;
  RFS_ASSIGN_OR_RETURN(rule.occupied_thresh,
                       YamlNumber(kv, "occupied_thresh", 0.65));
  RFS_ASSIGN_OR_RETURN(rule.free_thresh, YamlNumber(kv, "free_thresh", 0.196));
  if (rule.occupied_thresh < 0 || rule.occupied_thresh > 1) {
    return YamlError("occupied_thresh", "must be in [0, 1]");
  }
  if (rule.free_thresh < 0 || rule.free_thresh > 1 ||
      rule.free_thresh >= rule.occupied_thresh) {
    return YamlError("free_thresh",
                     "must be in [0, 1] and below occupied_thresh");
  }
  if (auto it = kv.find("mode"); it != kv.end()) rule.mode = it->second;
  if (rule.mode != "trinary" && rule.mode != "scale" && rule.mode != "raw") {
    return YamlError("mode",
                     "'" + rule.mode + "' is not trinary, scale or raw");
  }
  if (auto it = kv.find("frame"); it != kv.end()) grid.frame = it->second;
  if (grid.frame != "map" && grid.frame != "building") {
    return YamlError("frame", "'" + grid.frame + "' is not map or building");
  }
  return out;
}

struct PgmHeader {
  bool ascii = false;  // P2 (else P5).
  int64_t width = 0;
  int64_t height = 0;
  int64_t maxval = 0;
  size_t data_pos = 0;  // Where the pixels start.
};

// A PGM's header, checked against kMaxCells and, for binary ones, against
// the bytes that follow it.
StatusOr<PgmHeader> ReadPgmHeader(std::string_view pgm) {
  const std::string where = kGridImageArtifact;
  if (pgm.size() < 2 || pgm[0] != 'P' || (pgm[1] != '5' && pgm[1] != '2')) {
    return InvalidArgumentError("not a PGM image (P5 or P2)", where);
  }
  PgmHeader h;
  h.ascii = pgm[1] == '2';
  size_t pos = 2;
  const auto w = PgmToken(pgm, pos);
  const auto ht = PgmToken(pgm, pos);
  const auto maxval = PgmToken(pgm, pos);
  if (!w || !ht || !maxval || *w <= 0 || *ht <= 0 || *maxval <= 0 ||
      *maxval > 65535) {
    return InvalidArgumentError("malformed PGM header", where);
  }
  if (*w * *ht > kMaxCells) {
    return InvalidArgumentError("image of " + std::to_string(*w) + "x" +
                                    std::to_string(*ht) +
                                    " cells is larger than the " +
                                    std::to_string(kMaxCells) + " accepted",
                                where);
  }
  h.width = *w;
  h.height = *ht;
  h.maxval = *maxval;
  const int64_t n = h.width * h.height;
  const int bytes_per = h.maxval > 255 ? 2 : 1;
  if (!h.ascii) {
    ++pos;  // The single blank after maxval.
    if (pos > pgm.size() ||
        static_cast<int64_t>(pgm.size() - pos) < n * bytes_per) {
      return InvalidArgumentError(
          "image data ends early: " + std::to_string(n) + " pixels expected",
          where);
    }
  }
  h.data_pos = pos;
  return h;
}

// The cells of the PGM's pixels, bottom row first (image row 0 is the top
// of the map).
StatusOr<std::vector<int8_t>> PgmCells(std::string_view pgm,
                                       const PgmHeader& h,
                                       const ShadeRule& rule) {
  const int64_t n = h.width * h.height;
  const int bytes_per = h.maxval > 255 ? 2 : 1;
  const double max = static_cast<double>(h.maxval);
  std::vector<int8_t> cells(static_cast<size_t>(n));
  size_t pos = h.data_pos;
  for (int64_t k = 0; k < n; ++k) {
    int64_t value = 0;
    if (h.ascii) {
      const auto t = PgmToken(pgm, pos);
      if (!t || *t > h.maxval) {
        return InvalidArgumentError(
            "pixel " + std::to_string(k) + " is missing or above maxval",
            kGridImageArtifact);
      }
      value = *t;
    } else if (bytes_per == 1) {
      value = static_cast<uint8_t>(pgm[pos + k]);
    } else {
      value = (int64_t{static_cast<uint8_t>(pgm[pos + 2 * k])} << 8) |
              static_cast<uint8_t>(pgm[pos + 2 * k + 1]);
    }
    const int64_t row = k / h.width;
    const int64_t col = k % h.width;
    cells[static_cast<size_t>((h.height - 1 - row) * h.width + col)] =
        rule.Cell(value, max);
  }
  return cells;
}

}  // namespace

StatusOr<OccupancyGrid> ParseNav2Map(std::string_view yaml,
                                     std::string_view pgm) {
  RFS_ASSIGN_OR_RETURN(Nav2Yaml parsed, ParseMapYaml(yaml));
  RFS_ASSIGN_OR_RETURN(const PgmHeader header, ReadPgmHeader(pgm));
  OccupancyGrid& grid = parsed.grid;
  grid.width = static_cast<int>(header.width);
  grid.height = static_cast<int>(header.height);
  RFS_ASSIGN_OR_RETURN(grid.cells, PgmCells(pgm, header, parsed.rule));
  return std::move(grid);
}

Nav2MapFiles FormatNav2Map(const OccupancyGrid& grid) {
  Nav2MapFiles out;
  char buf[256];
  std::snprintf(buf,
                sizeof(buf),
                "image: map.pgm\nmode: trinary\nresolution: %.9g\norigin: "
                "[%.9g, %.9g, %.9g]\nnegate: 0\noccupied_thresh: 0.65\n"
                "free_thresh: 0.196\nframe: %s\n",
                grid.resolution_m,
                grid.frame_T_origin.translation().x(),
                grid.frame_T_origin.translation().y(),
                grid.frame_T_origin.theta(),
                grid.frame.c_str());
  out.yaml = buf;
  out.pgm = "P5\n" + std::to_string(grid.width) + " " +
            std::to_string(grid.height) + "\n255\n";
  const size_t header = out.pgm.size();
  out.pgm.resize(header + static_cast<size_t>(grid.width) * grid.height);
  for (int j = 0; j < grid.height; ++j) {
    for (int i = 0; i < grid.width; ++i) {
      const int8_t c = grid.At(i, j);
      const uint8_t v = c < 0 ? 205 : c >= 65 ? 0 : c <= 19 ? 254 : 205;
      out.pgm[header + static_cast<size_t>(grid.height - 1 - j) * grid.width +
              i] = static_cast<char>(v);
    }
  }
  return out;
}

OccupancyTileRenderer::OccupancyTileRenderer(OccupancyGrid grid,
                                             const Rigid2d& building_T_frame)
    : grid_(std::move(grid)), building_T_frame_(building_T_frame) {
  levels_.push_back({grid_.width, grid_.height, grid_.cells});
  while (levels_.back().width > 1 || levels_.back().height > 1) {
    const Level& prev = levels_.back();
    Level next;
    next.width = (prev.width + 1) / 2;
    next.height = (prev.height + 1) / 2;
    next.cells.assign(static_cast<size_t>(next.width) * next.height, -1);
    for (int j = 0; j < prev.height; ++j) {
      for (int i = 0; i < prev.width; ++i) {
        int8_t& dst =
            next.cells[static_cast<size_t>(j / 2) * next.width + i / 2];
        dst =
            std::max(dst, prev.cells[static_cast<size_t>(j) * prev.width + i]);
      }
    }
    levels_.push_back(std::move(next));
  }
  const Rigid2d building_T_origin = building_T_frame_ * grid_.frame_T_origin;
  const double w = grid_.width * grid_.resolution_m;
  const double h = grid_.height * grid_.resolution_m;
  bounds_ = {1e300, -1e300, 1e300, -1e300};
  for (const Eigen::Vector2d& corner : {Eigen::Vector2d(0, 0),
                                        Eigen::Vector2d(w, 0),
                                        Eigen::Vector2d(0, h),
                                        Eigen::Vector2d(w, h)}) {
    const Eigen::Vector2d p = building_T_origin * corner;
    bounds_.min_x_m = std::min(bounds_.min_x_m, p.x());
    bounds_.max_x_m = std::max(bounds_.max_x_m, p.x());
    bounds_.min_y_m = std::min(bounds_.min_y_m, p.y());
    bounds_.max_y_m = std::max(bounds_.max_y_m, p.y());
  }
}

bool OccupancyTileRenderer::Intersects(const TileKey& key) const {
  const TileBounds t = BoundsOf(key);
  return t.max_x_m > bounds_.min_x_m && t.min_x_m < bounds_.max_x_m &&
         t.max_y_m > bounds_.min_y_m && t.min_y_m < bounds_.max_y_m;
}

RgbaImage OccupancyTileRenderer::Render(const TileKey& key) const {
  RgbaImage img(kTileSizePx, kTileSizePx);
  if (!Intersects(key)) return img;
  const double mpp = MetresPerPixel(key.z);
  // The pyramid level whose cells are no larger than a pixel.
  int level = 0;
  while (level + 1 < static_cast<int>(levels_.size()) &&
         grid_.resolution_m * std::ldexp(1.0, level + 1) <= mpp) {
    ++level;
  }
  const Level& lv = levels_[level];
  const double cell_m = grid_.resolution_m * std::ldexp(1.0, level);
  // Pixel centre -> grid cell coordinates is affine: start at pixel (0, 0)
  // and step along a row and down a column.
  const Rigid2d origin_T_building =
      (building_T_frame_ * grid_.frame_T_origin).inverse();
  const BuildingPoint p0 = PixelCentre(key, 0, 0);
  const Eigen::Vector2d g0 =
      origin_T_building * Eigen::Vector2d(p0.x_m, p0.y_m) / cell_m;
  const Eigen::Matrix2d r = origin_T_building.rotation_matrix();
  const Eigen::Vector2d step_x = r * Eigen::Vector2d(mpp, 0) / cell_m;
  const Eigen::Vector2d step_y = r * Eigen::Vector2d(0, -mpp) / cell_m;
  for (int py = 0; py < kTileSizePx; ++py) {
    Eigen::Vector2d g = g0 + step_y * py;
    for (int px = 0; px < kTileSizePx; ++px, g += step_x) {
      const double fi = std::floor(g.x());
      const double fj = std::floor(g.y());
      if (fi < 0 || fj < 0 || fi >= lv.width || fj >= lv.height) continue;
      const int8_t c = lv.cells[static_cast<size_t>(fj) * lv.width +
                                static_cast<size_t>(fi)];
      if (c < 0) continue;
      uint8_t* d = img.at(px, py);
      const uint8_t grey =
          static_cast<uint8_t>(255 - std::lround((255 - 20) * c / 100.0));
      d[0] = d[1] = d[2] = grey;
      d[3] = 255;
    }
  }
  return img;
}

}  // namespace rfs::server::tiles
