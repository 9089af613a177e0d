#include "slam/occupancy_grid.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

namespace rfs::slam {
namespace {

// A 3 x 2 grid: south row (j = 0) free, wall, unknown; north row
// intermediate, free, wall.
OccupancyGrid SmallGrid() {
  OccupancyGrid grid;
  grid.width_cells = 3;
  grid.height_cells = 2;
  grid.resolution_m = 0.05;
  grid.origin_x_m = -1.25;
  grid.origin_y_m = 2.5;
  grid.occupancy = {0.0f, 0.9f, OccupancyGrid::kUnknown, 0.4f, 0.1f, 1.0f};
  return grid;
}

// The PGM is what map_saver writes (P5, 255, rows from the north edge, 0
// occupied / 254 free / 205 unknown) and the YAML carries map_server's
// fields; reading the pixels back with map_server's rule (occupancy (255 -
// pixel) / 255 against the thresholds) gives back the trinary map.
TEST(Nav2MapTest, WritesTrinaryPgmAndYaml) {
  Nav2MapOptions options;
  options.image_file_name = "floor.pgm";
  auto files = EncodeNav2Map(SmallGrid(), options);
  ASSERT_TRUE(files.ok()) << files.status();
  const std::string header = "P5\n# rfsurvey 0.05 m/pixel\n3 2\n255\n";
  ASSERT_EQ(files->pgm.substr(0, header.size()), header);
  const std::string pixels = files->pgm.substr(header.size());
  ASSERT_EQ(pixels.size(), 6u);
  // North row first: 0.4 (between thresholds: unknown), 0.1 free, 1.0 wall.
  EXPECT_EQ(static_cast<unsigned char>(pixels[0]), 205);
  EXPECT_EQ(static_cast<unsigned char>(pixels[1]), 254);
  EXPECT_EQ(static_cast<unsigned char>(pixels[2]), 0);
  // South row: free, wall, unknown.
  EXPECT_EQ(static_cast<unsigned char>(pixels[3]), 254);
  EXPECT_EQ(static_cast<unsigned char>(pixels[4]), 0);
  EXPECT_EQ(static_cast<unsigned char>(pixels[5]), 205);
  for (unsigned char pixel : pixels) {
    const double occupancy = (255.0 - pixel) / 255.0;
    const bool occupied = occupancy > options.occupied_thresh;
    const bool free = occupancy < options.free_thresh;
    const int value = pixel;
    EXPECT_EQ(occupied, value == 0) << value;
    EXPECT_EQ(free, value == 254) << value;  // 205 reads back 0.19608.
  }
  EXPECT_EQ(files->yaml,
            "image: floor.pgm\nmode: trinary\nresolution: 0.05\norigin: "
            "[-1.25, 2.5, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: "
            "0.196\n");
}

TEST(Nav2MapTest, ScaleModeKeepsGreyLevels) {
  Nav2MapOptions options;
  options.mode = Nav2MapMode::kScale;
  auto files = EncodeNav2Map(SmallGrid(), options);
  ASSERT_TRUE(files.ok());
  const std::string pixels = files->pgm.substr(files->pgm.size() - 6);
  EXPECT_EQ(static_cast<unsigned char>(pixels[0]), 153);  // 255 * 0.6.
  EXPECT_EQ(static_cast<unsigned char>(pixels[3]), 255);
  EXPECT_EQ(static_cast<unsigned char>(pixels[4]), 26);  // 255 * 0.1 = 25.5.
  EXPECT_EQ(static_cast<unsigned char>(pixels[5]), 205);
  EXPECT_NE(files->yaml.find("mode: scale\n"), std::string::npos);
}

TEST(Nav2MapTest, RefusesBadGridsAndOptions) {
  OccupancyGrid grid = SmallGrid();
  grid.occupancy.pop_back();
  EXPECT_EQ(EncodeNav2Map(grid).status().code(), StatusCode::kInvalidArgument);
  grid = SmallGrid();
  grid.occupancy[2] = 1.5f;
  EXPECT_EQ(EncodeNav2Map(grid).status().context(),
            "OccupancyGrid.occupancy[2]");
  grid = SmallGrid();
  grid.resolution_m = 0;
  EXPECT_FALSE(EncodeNav2Map(grid).ok());
  EXPECT_FALSE(EncodeNav2Map(OccupancyGrid()).ok());
  Nav2MapOptions options;
  options.free_thresh = 0.7;
  EXPECT_EQ(EncodeNav2Map(SmallGrid(), options).status().context(),
            "Nav2MapOptions.free_thresh");
  options = Nav2MapOptions();
  options.image_file_name = "a: b.pgm";
  EXPECT_EQ(EncodeNav2Map(SmallGrid(), options).status().context(),
            "Nav2MapOptions.image_file_name");
  EXPECT_EQ(SmallGrid().KnownCells(), 5);
}

TEST(Nav2MapOptionsTest, TheModeIsOfferedByNameAndTheThresholdsOrdered) {
  auto o = Nav2MapOptions::Schema().Read(nlohmann::json::parse(
      R"({"mode": "scale", "image_file_name": "floor.pgm"})"));
  ASSERT_TRUE(o.ok()) << o.status();
  EXPECT_EQ(o->mode, Nav2MapMode::kScale);
  EXPECT_EQ(o->image_file_name, "floor.pgm");
  EXPECT_TRUE(o->Validate().ok());
  o->occupied_thresh = 1.5;
  EXPECT_EQ(o->Validate().context(), "Nav2MapOptions.occupied_thresh");
  o->occupied_thresh = 0.1;  // Within [0, 1], but below free_thresh.
  EXPECT_EQ(o->Validate().context(), "Nav2MapOptions.free_thresh");
}

}  // namespace
}  // namespace rfs::slam
