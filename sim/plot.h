#ifndef RFS_SIM_PLOT_H_
#define RFS_SIM_PLOT_H_

#include <array>
#include <filesystem>
#include <vector>

#include "core/status.h"
#include "sim/robot.h"
#include "sim/world.h"

namespace rfs::sim {

// An estimated trajectory drawn over the plan (a SLAM run, registered to the
// building frame), with its legend label.
struct PlotTrack {
  std::string label;
  std::array<uint8_t, 3> rgb = {0, 0, 0};
  std::vector<Eigen::Vector2d> points_m;  // Building frame.
};

struct PlotOptions {
  // Scale of the drawing; raising it gives a larger, more legible PNG.
  double pixels_per_m = 20;
  int margin_px = 60;
  bool labels = true;  // Poster ids and AP numbers.
  // Drawn over the route, listed top left.
  std::vector<PlotTrack> tracks;
};

// Draws the floor plan (walls, feature-poor walls lighter, open spaces
// shaded), the QR posters with their facing direction, the access points
// (`access_points`; those of the world that are missing or moved in it are
// drawn hollow at their original place), and the ground-truth route with its
// start, into a PNG at `output`. InvalidArgument when the drawing would exceed
// 16000 px a side; IoError when the file cannot be written.
Status WritePlanPng(const World& world,
                    const std::vector<AccessPoint>& access_points,
                    const std::vector<TruthSample>& route,
                    const PlotOptions& options,
                    const std::filesystem::path& output);

}  // namespace rfs::sim

#endif  // RFS_SIM_PLOT_H_
