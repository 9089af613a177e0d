// Tiles: the PNG codec, the tile pyramid's geometry, nav2 map parsing, the
// occupancy and heatmap renderers at known pixels, and the tile cache.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <string>

#include "core/testing/test_env.h"
#include "server/tiles/heatmap_tiles.h"
#include "server/tiles/occupancy_tiles.h"
#include "server/tiles/png.h"
#include "server/tiles/tile_cache.h"
#include "server/tiles/tile_grid.h"

namespace rfs::server::tiles {
namespace {

using ::testing::HasSubstr;

std::array<uint8_t, 4> Pixel(const RgbaImage& img, int x, int y) {
  const uint8_t* p = img.at(x, y);
  return {p[0], p[1], p[2], p[3]};
}

constexpr std::array<uint8_t, 4> kOccupied = {20, 20, 20, 255};
constexpr std::array<uint8_t, 4> kFree = {255, 255, 255, 255};
constexpr std::array<uint8_t, 4> kClear = {0, 0, 0, 0};

TEST(PngTest, RoundTripsRgbaExactly) {
  RgbaImage img(37, 5);
  for (size_t i = 0; i < img.pixels.size(); ++i) {
    img.pixels[i] = static_cast<uint8_t>((i * 131) ^ (i >> 3));
  }
  for (int level : {0, 1, 6, 9}) {
    auto png = EncodePng(img, level);
    ASSERT_TRUE(png.ok()) << png.status();
    EXPECT_EQ(png->substr(1, 3), "PNG");
    auto back = DecodePng(*png);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->width, 37);
    EXPECT_EQ(back->height, 5);
    EXPECT_EQ(back->pixels, img.pixels);
  }
}

TEST(PngTest, RefusesBadInput) {
  RgbaImage wrong;
  wrong.width = 2;
  wrong.height = 2;
  wrong.pixels.resize(3);
  EXPECT_EQ(EncodePng(wrong).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EncodePng(RgbaImage(2, 2), 10).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePng("not a png").status().code(),
            StatusCode::kInvalidArgument);
  auto png = EncodePng(RgbaImage(4, 4));
  ASSERT_TRUE(png.ok());
  std::string corrupt = *png;
  corrupt[corrupt.size() / 2] ^= 0x55;
  EXPECT_EQ(DecodePng(corrupt).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePng(png->substr(0, png->size() - 5)).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(TileGridTest, ParsesKeysAndRefusesBadOnes) {
  auto k = ParseTileKey("4", "-3", "12");
  ASSERT_TRUE(k.ok()) << k.status();
  EXPECT_EQ(*k, (TileKey{4, -3, 12}));
  // At zoom 0 a tile spans 256 m: +-4096 m is 16 tiles each way.
  EXPECT_TRUE(ParseTileKey("0", "15", "-16").ok());
  for (auto [z, x, y, field] : std::vector<
           std::tuple<const char*, const char*, const char*, const char*>>{
           {"13", "0", "0", "z"},
           {"-1", "0", "0", "z"},
           {"a", "0", "0", "z"},
           {"", "0", "0", "z"},
           {"0", "16", "0", "x"},
           {"0", "0", "-17", "y"},
           {"3", "1.5", "0", "x"},
           {"3", "0", "0x1", "y"},
           {"3", "0", "99999999999999", "y"}}) {
    auto bad = ParseTileKey(z, x, y);
    EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument)
        << z << "/" << x << "/" << y;
    EXPECT_EQ(bad.status().context(), field) << z << "/" << x << "/" << y;
  }
}

TEST(TileGridTest, TilesFollowLeafletCrsSimpleWithYDown) {
  EXPECT_DOUBLE_EQ(MetresPerPixel(0), 1.0);
  EXPECT_DOUBLE_EQ(MetresPerPixel(4), 1.0 / 16);
  const TileBounds b = BoundsOf({4, 1, -2});
  EXPECT_DOUBLE_EQ(b.min_x_m, 16);
  EXPECT_DOUBLE_EQ(b.max_x_m, 32);
  EXPECT_DOUBLE_EQ(b.min_y_m, 16);
  EXPECT_DOUBLE_EQ(b.max_y_m, 32);
  // Pixel rows go down, towards smaller building y.
  const BuildingPoint p = PixelCentre({4, 1, -2}, 0, 0);
  EXPECT_DOUBLE_EQ(p.x_m, 16 + 0.5 / 16);
  EXPECT_DOUBLE_EQ(p.y_m, 32 - 0.5 / 16);
  const BuildingPoint q = PixelCentre({4, 1, -2}, 255, 255);
  EXPECT_DOUBLE_EQ(q.x_m, 32 - 0.5 / 16);
  EXPECT_DOUBLE_EQ(q.y_m, 16 + 0.5 / 16);
}

constexpr char kYaml[] =
    "image: map.pgm\n"
    "mode: trinary\n"
    "resolution: 0.0625   # 1/16 m: one pixel at zoom 4\n"
    "origin: [1.0, 2.0, 0.0]\n"
    "negate: 0\n"
    "occupied_thresh: 0.65\n"
    "free_thresh: 0.196\n";

// 4 x 2 cells, image rows top first: top row occupied, free, unknown,
// occupied-ish grey (value 80: occupancy 0.69 > 0.65); bottom row free,
// unknown, occupied, free.
std::string Pgm4x2() {
  std::string pgm = "P5\n# a comment\n4 2\n255\n";
  for (int v : {0, 254, 205, 80, 254, 205, 0, 255}) {
    pgm += static_cast<char>(v);
  }
  return pgm;
}

TEST(Nav2MapTest, ParsesTrinaryThresholdsAndRowOrder) {
  auto g = ParseNav2Map(kYaml, Pgm4x2());
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_EQ(g->width, 4);
  EXPECT_EQ(g->height, 2);
  EXPECT_DOUBLE_EQ(g->resolution_m, 0.0625);
  EXPECT_DOUBLE_EQ(g->frame_T_origin.x(), 1.0);
  EXPECT_DOUBLE_EQ(g->frame_T_origin.y(), 2.0);
  EXPECT_EQ(g->frame, "map");
  // Row j = 1 is the image's top row.
  EXPECT_EQ(g->At(0, 1), 100);
  EXPECT_EQ(g->At(1, 1), 0);
  EXPECT_EQ(g->At(2, 1), -1);
  EXPECT_EQ(g->At(3, 1), 100);
  EXPECT_EQ(g->At(0, 0), 0);
  EXPECT_EQ(g->At(1, 0), -1);
  EXPECT_EQ(g->At(2, 0), 100);
  EXPECT_EQ(g->At(3, 0), 0);
}

TEST(Nav2MapTest, NegateAsciiSixteenBitScaleAndFrame) {
  const std::string yaml =
      "resolution: 0.5\norigin: [0, 0, 0]\nnegate: 1\nframe: building\n";
  // negate: white (max) is occupied.
  auto g = ParseNav2Map(yaml, "P2\n2 1\n255\n255 0\n");
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_EQ(g->frame, "building");
  EXPECT_EQ(g->At(0, 0), 100);
  EXPECT_EQ(g->At(1, 0), 0);
  std::string pgm16 = "P5 2 1 65535\n";
  for (uint16_t v : {uint16_t{0}, uint16_t{65535}}) {
    pgm16 += static_cast<char>(v >> 8);
    pgm16 += static_cast<char>(v & 0xff);
  }
  auto g16 = ParseNav2Map("resolution: 0.5\norigin: [0, 0, 0]\n", pgm16);
  ASSERT_TRUE(g16.ok()) << g16.status();
  EXPECT_EQ(g16->At(0, 0), 100);
  EXPECT_EQ(g16->At(1, 0), 0);
  // scale mode keeps the grey in between (occupancy 0.5 -> 1 + 98 * 0.672).
  auto s = ParseNav2Map("mode: scale\nresolution: 1\norigin: [0, 0, 0]\n",
                        "P2 1 1 100\n50\n");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->At(0, 0), 1 + std::lround(98 * (0.5 - 0.196) / (0.65 - 0.196)));
}

TEST(Nav2MapTest, RefusesMalformedFilesNamingTheField) {
  const std::string pgm = Pgm4x2();
  auto context = [&](const std::string& yaml, const std::string& image) {
    auto g = ParseNav2Map(yaml, image);
    EXPECT_EQ(g.status().code(), StatusCode::kInvalidArgument) << yaml;
    return g.status().context();
  };
  EXPECT_THAT(context("origin: [0, 0, 0]\n", pgm), HasSubstr("resolution"));
  EXPECT_THAT(context("resolution: 0\norigin: [0, 0, 0]\n", pgm),
              HasSubstr("resolution"));
  EXPECT_THAT(context("resolution: 1\n", pgm), HasSubstr("origin"));
  EXPECT_THAT(context("resolution: 1\norigin: [0, 0]\n", pgm),
              HasSubstr("origin"));
  EXPECT_THAT(context("resolution: x\norigin: [0, 0, 0]\n", pgm),
              HasSubstr("resolution"));
  EXPECT_THAT(
      context("resolution: 1\norigin: [0,0,0]\nfree_thresh: 0.9\n", pgm),
      HasSubstr("free_thresh"));
  EXPECT_THAT(context("resolution: 1\norigin: [0,0,0]\nmode: fancy\n", pgm),
              HasSubstr("mode"));
  EXPECT_THAT(context(kYaml, pgm.substr(0, pgm.size() - 1)),
              HasSubstr("map.pgm"));
  EXPECT_THAT(context(kYaml, "P6 1 1 255\nabc"), HasSubstr("map.pgm"));
  EXPECT_THAT(context(kYaml, "P5 100000 100000 255\n"), HasSubstr("map.pgm"));
}

TEST(Nav2MapTest, FormatRoundTrips) {
  auto g = ParseNav2Map(kYaml, Pgm4x2());
  ASSERT_TRUE(g.ok());
  const Nav2MapFiles files = FormatNav2Map(*g);
  auto back = ParseNav2Map(files.yaml, files.pgm);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->cells, g->cells);
  EXPECT_DOUBLE_EQ(back->resolution_m, g->resolution_m);
  EXPECT_DOUBLE_EQ(back->frame_T_origin.y(), 2.0);
}

// A 32 x 16 grid of 1/16 m cells with its corner at building (1, 2): free
// everywhere, with one occupied cell at (3, 5), one unknown cell at (10, 0)
// and an occupied wall along column 20.
OccupancyGrid KnownGrid() {
  OccupancyGrid g;
  g.width = 32;
  g.height = 16;
  g.resolution_m = 1.0 / 16;
  g.frame_T_origin = Rigid2d(1.0, 2.0, 0.0);
  g.frame = "building";
  g.cells.assign(32 * 16, 0);
  g.cells[5 * 32 + 3] = 100;
  g.cells[0 * 32 + 10] = -1;
  for (int j = 0; j < 16; ++j) g.cells[j * 32 + 20] = 100;
  return g;
}

TEST(OccupancyTilesTest, KnownGridAtZoomFourIsOnePixelPerCell) {
  const OccupancyTileRenderer r(KnownGrid(), Rigid2d());
  // Zoom 4, tile (0, -1): x in [0, 16), y in [0, 16]; cell (i, j) is pixel
  // (16 + i, 255 - 32 - j).
  const TileKey key{4, 0, -1};
  ASSERT_TRUE(r.Intersects(key));
  const RgbaImage img = r.Render(key);
  auto cell = [&](int i, int j) { return Pixel(img, 16 + i, 223 - j); };
  EXPECT_EQ(cell(3, 5), kOccupied);
  EXPECT_EQ(cell(4, 5), kFree);
  EXPECT_EQ(cell(0, 0), kFree);
  EXPECT_EQ(cell(31, 15), kFree);
  EXPECT_EQ(cell(10, 0), kClear);  // Unknown.
  for (int j = 0; j < 16; ++j) EXPECT_EQ(cell(20, j), kOccupied);
  // Just outside the grid on every side.
  EXPECT_EQ(cell(-1, 0), kClear);
  EXPECT_EQ(cell(32, 0), kClear);
  EXPECT_EQ(cell(0, -1), kClear);
  EXPECT_EQ(cell(0, 16), kClear);
  int painted = 0;
  for (int y = 0; y < 256; ++y) {
    for (int x = 0; x < 256; ++x) painted += img.at(x, y)[3] != 0;
  }
  EXPECT_EQ(painted, 32 * 16 - 1);
}

TEST(OccupancyTilesTest, KnownGridAtZoomFiveAndThree) {
  const OccupancyTileRenderer r(KnownGrid(), Rigid2d());
  // Zoom 5: 1/32 m a pixel, each cell 2 x 2 pixels; tile (0, -1) spans
  // x in [0, 8), y in [0, 8]. Cell (3, 5) covers x in [1 + 3/16, 1 + 4/16),
  // y in [2 + 5/16, 2 + 6/16): pixels x 38..39, rows 256 - 2*(32+6) .. +1.
  const RgbaImage z5 = r.Render({5, 0, -1});
  EXPECT_EQ(Pixel(z5, 38, 180), kOccupied);
  EXPECT_EQ(Pixel(z5, 39, 181), kOccupied);
  EXPECT_EQ(Pixel(z5, 40, 180), kFree);
  EXPECT_EQ(Pixel(z5, 37, 181), kFree);
  EXPECT_EQ(Pixel(z5, 38, 179), kFree);
  EXPECT_EQ(Pixel(z5, 38, 182), kFree);
  // Zoom 3: 1/8 m a pixel, two cells a pixel: the occupied cell (3, 5)
  // wins its 2 x 2 block (cells 2-3, 4-5), so pixel (8 + 1, 255 - 16 - 2)
  // is occupied although three of its four cells are free.
  const RgbaImage z3 = r.Render({3, 0, -1});
  EXPECT_EQ(Pixel(z3, 9, 237), kOccupied);
  EXPECT_EQ(Pixel(z3, 8, 237), kFree);
  EXPECT_EQ(Pixel(z3, 10, 237), kFree);
  EXPECT_EQ(Pixel(z3, 18, 237), kOccupied);  // The wall at column 20.
  // The unknown cell (10, 0) shares its block with a free one: free shows.
  EXPECT_EQ(Pixel(z3, 13, 239), kFree);
  EXPECT_EQ(Pixel(z3, 8 + 16, 239), kClear);  // Past the grid's 32 cells.
}

TEST(OccupancyTilesTest, PlacementRotatesTheGridIntoTheBuilding) {
  // The grid's frame turned by +90 deg: the grid's +x runs along building
  // +y. Its corner (1, 2) lands at building (-2, 1).
  const OccupancyTileRenderer r(KnownGrid(),
                                Rigid2d(0, 0, std::numbers::pi / 2));
  EXPECT_NEAR(r.bounds().min_x_m, -3, 1e-9);
  EXPECT_NEAR(r.bounds().max_x_m, -2, 1e-9);
  EXPECT_NEAR(r.bounds().min_y_m, 1, 1e-9);
  EXPECT_NEAR(r.bounds().max_y_m, 3, 1e-9);
  // Cell (3, 5)'s centre: grid-frame (1 + 3.5/16, 2 + 5.5/16) -> building
  // (-(2 + 5.5/16), 1 + 3.5/16). Tile (4, -1, -1) spans x in [-16, 0),
  // y in [0, 16].
  const RgbaImage img = r.Render({4, -1, -1});
  const int px = static_cast<int>(std::floor((-(2 + 5.5 / 16) + 16) * 16));
  const int py = static_cast<int>(std::floor((16 - (1 + 3.5 / 16)) * 16));
  EXPECT_EQ(Pixel(img, px, py), kOccupied);
  EXPECT_EQ(Pixel(img, px + 1, py), kFree);
}

TEST(OccupancyTilesTest, TilesOffTheGridAreTransparent) {
  const OccupancyTileRenderer r(KnownGrid(), Rigid2d());
  for (const TileKey k : {TileKey{4, 1, -1},
                          TileKey{4, 0, 0},
                          TileKey{4, -1, -1},
                          TileKey{12, 0, 0}}) {
    EXPECT_FALSE(r.Intersects(k)) << k.ToString();
    const RgbaImage img = r.Render(k);
    EXPECT_TRUE(std::all_of(
        img.pixels.begin(), img.pixels.end(), [](uint8_t v) { return v == 0; }))
        << k.ToString();
  }
  EXPECT_TRUE(r.Intersects({0, 0, -1}));
}

TEST(HeatmapTilesTest, InterpolatesWithinTheRadiusAndIsClearBeyond) {
  HeatmapOptions o;
  o.radius_m = 2.5;
  const HeatmapTileRenderer r({{0, 0, -40}, {2, 0, -80}}, o);
  EXPECT_DOUBLE_EQ(*r.ValueAt(0, 0), -40);
  EXPECT_DOUBLE_EQ(*r.ValueAt(2, 0), -80);
  EXPECT_NEAR(*r.ValueAt(1, 0), -60, 1e-12);  // Equal weights.
  // Closer to the first site: 1/0.25 vs 1/2.25.
  EXPECT_NEAR(
      *r.ValueAt(0.5, 0), (-40 * 4 + -80 / 2.25) / (4 + 1 / 2.25), 1e-9);
  EXPECT_FALSE(r.ValueAt(0, 3).has_value());
  EXPECT_FALSE(r.ValueAt(-2.6, 0).has_value());

  // Zoom 4, tile (0, -1): pixel (8, 255) is centred at (0.53, 0.03).
  const RgbaImage img = r.Render({4, 0, -1});
  const auto v = *r.ValueAt(8.5 / 16, 0.5 / 16);
  const auto rgb = HeatmapColour(v, o);
  EXPECT_EQ(Pixel(img, 8, 255),
            (std::array<uint8_t, 4>{rgb[0], rgb[1], rgb[2], o.alpha}));
  EXPECT_EQ(Pixel(img, 8, 0)[3], 0);  // y = 16 m: no site in range.
  EXPECT_FALSE(r.Intersects({4, 1, -1}));
  EXPECT_FALSE(HeatmapTileRenderer({}, o).Intersects({4, 0, -1}));
}

TEST(HeatmapTilesTest, RampEndsAndLegendOrder) {
  HeatmapOptions o;
  EXPECT_EQ(HeatmapColour(-200, o), HeatmapRamp().front().rgb);
  EXPECT_EQ(HeatmapColour(o.min_dbm, o), HeatmapRamp().front().rgb);
  EXPECT_EQ(HeatmapColour(o.max_dbm, o), HeatmapRamp().back().rgb);
  EXPECT_EQ(HeatmapColour(0, o), HeatmapRamp().back().rgb);
  EXPECT_EQ(HeatmapColour(-65, o), HeatmapRamp()[2].rgb);  // The middle.
  EXPECT_TRUE(o.Validate().ok());
  o.radius_m = 0;
  EXPECT_EQ(o.Validate().context(), "radius_m");
  o = HeatmapOptions();
  o.power = 20;
  EXPECT_NE(
      o.Validate().ToString().find("power: out of range [0.1, 16.0]: 20.0"),
      std::string::npos)
      << o.Validate();
  o = HeatmapOptions();
  o.min_dbm = o.max_dbm;  // Each in range; the scale would be empty.
  EXPECT_EQ(o.Validate().context(), "min_dbm");
  EXPECT_EQ(HeatmapOptions::Schema().Describe()[4]["name"], "alpha");
  EXPECT_EQ(HeatmapOptions::Schema().Describe()[4]["default"], 190);
}

TEST(TileCacheTest, HitsReturnTheSameBytesAndETagAndRenderOnce) {
  rfs::testing::TempDir dir;
  TileCacheOptions o;
  o.disk_dir = dir.path() / "tiles";
  std::atomic<int> renders{0};
  auto render = [&]() -> StatusOr<std::string> {
    ++renders;
    return std::string("png-bytes-") + std::to_string(renders.load());
  };
  {
    TileCache cache(o);
    auto a = cache.Get("occ1/run/1/5/abc/4/0/-1", render);
    auto b = cache.Get("occ1/run/1/5/abc/4/0/-1", render);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_EQ(*a->png, "png-bytes-1");
    EXPECT_EQ(*b->png, *a->png);
    EXPECT_EQ(b->etag, a->etag);
    EXPECT_EQ(a->etag, TileCache::ETagOf("occ1/run/1/5/abc/4/0/-1"));
    EXPECT_EQ(renders, 1);
    EXPECT_EQ(cache.stats().memory_hits, 1);
    EXPECT_EQ(cache.stats().renders, 1);
    auto other = cache.Get("occ1/run/1/5/abc/4/1/-1", render);
    ASSERT_TRUE(other.ok());
    EXPECT_NE(other->etag, a->etag);
    EXPECT_EQ(renders, 2);
  }
  // A new cache (a restarted server) finds the tile on disk.
  TileCache again(o);
  auto c = again.Get("occ1/run/1/5/abc/4/0/-1", render);
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(*c->png, "png-bytes-1");
  EXPECT_EQ(renders, 2);
  EXPECT_EQ(again.stats().disk_hits, 1);
  // Errors of the renderer come back and nothing is cached.
  auto failed = again.Get(
      "broken", [] { return StatusOr<std::string>(InternalError("boom")); });
  EXPECT_EQ(failed.status().code(), StatusCode::kInternal);
  EXPECT_EQ(again.stats().entries, 1);
}

TEST(TileCacheTest, MemoryIsBoundedLeastRecentlyUsedFirst) {
  TileCacheOptions o;
  o.memory_bytes = 3 * (1000 + 64 + 1);  // Three 1000-byte tiles, key "a".
  TileCache cache(o);
  int renders = 0;
  auto render = [&]() -> StatusOr<std::string> {
    ++renders;
    return std::string(1000, 'x');
  };
  for (const char* k : {"a", "b", "c"}) ASSERT_TRUE(cache.Get(k, render).ok());
  ASSERT_TRUE(cache.Get("a", render).ok());  // a is now the most recent.
  ASSERT_TRUE(cache.Get("d", render).ok());  // Evicts b.
  EXPECT_EQ(renders, 4);
  EXPECT_EQ(cache.stats().entries, 3);
  ASSERT_TRUE(cache.Get("a", render).ok());
  EXPECT_EQ(renders, 4);
  ASSERT_TRUE(cache.Get("b", render).ok());
  EXPECT_EQ(renders, 5);
  EXPECT_LE(cache.stats().memory_bytes, static_cast<int64_t>(o.memory_bytes));
}

}  // namespace
}  // namespace rfs::server::tiles
