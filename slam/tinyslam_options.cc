// The one description of tinySLAM's options (core/options.h): the ranges
// Validate() checks, and the names, units and docs a run spec and the API's
// option tables use. The header says why each default is what it is.

#include "slam/tinyslam.h"

namespace rfs::slam {
namespace {

// The Monte-Carlo search proper (ts_monte_carlo_search).
void AddMonteCarlo(OptionSchema<MonteCarloSearchOptions>& s) {
  s.Add("sigma_xy_m",
        RFS_OPTION_FIELD(sigma_xy_m),
        {.unit = "m",
         .min = 0.001,
         .max = 2,
         .doc = "Monte-Carlo search spread in position (tinySLAM: 0.1 m); "
                "larger finds larger odometry errors and settles slower."})
      .Add("sigma_theta_rad",
           RFS_OPTION_FIELD(sigma_theta_rad),
           {.unit = "rad",
            .min = 0.001,
            .max = 1.5,
            .doc = "Monte-Carlo search spread in heading (tinySLAM: 20 "
                   "deg)."})
      .Add("stop_count",
           RFS_OPTION_FIELD(stop_count),
           {.min = 10,
            .max = 100000,
            .doc = "Draws without improvement before the search stops "
                   "(tinySLAM: 1000); the cost is linear in it."})
      .Add("interpolate_map",
           RFS_OPTION_FIELD(interpolate_map),
           {.doc = "Score against the map interpolated between cell centres "
                   "(off: the cell each point falls in, as the original)."});
}

// The refinement and the quadratic fit after it (not in the original).
void AddRefinement(OptionSchema<MonteCarloSearchOptions>& s) {
  s.Add("refine_levels",
        RFS_OPTION_FIELD(refine_levels),
        {.min = 0,
         .max = 16,
         .doc = "Halvings of the pattern search after the Monte-Carlo one "
                "(0: off)."})
      .Add("refine_xy_m",
           RFS_OPTION_FIELD(refine_xy_m),
           {.unit = "m",
            .min = 0.0001,
            .max = 1,
            .doc = "The pattern search's first step in x and y."})
      .Add("refine_theta_rad",
           RFS_OPTION_FIELD(refine_theta_rad),
           {.unit = "rad",
            .min = 0.00001,
            .max = 0.5,
            .doc = "Its first step in heading."})
      .Add("fit_iterations",
           RFS_OPTION_FIELD(fit_iterations),
           {.min = 0,
            .max = 16,
            .doc = "Moves to the minimum of a quadratic fitted to the score "
                   "around the pose (0: off)."})
      .Add("fit_xy_m",
           RFS_OPTION_FIELD(fit_xy_m),
           {.unit = "m",
            .min = 0.0001,
            .max = 1,
            .doc = "Spacing in x and y of the fit's 3 x 3 x 3 poses."})
      .Add("fit_theta_rad",
           RFS_OPTION_FIELD(fit_theta_rad),
           {.unit = "rad",
            .min = 0.00001,
            .max = 0.5,
            .doc = "Their spacing in heading."});
}

// The hole map and how scans are drawn into it.
void AddMap(OptionSchema<TinySlamOptions>& s) {
  s.Add("map_size_cells",
        RFS_OPTION_FIELD(map_size_cells),
        {.min = 16,
         .max = 16384,
         .doc = "Cells per side of the square map (2 bytes a cell)."})
      .Add("cell_size_m",
           RFS_OPTION_FIELD(cell_size_m),
           {.unit = "m",
            .min = 0.005,
            .max = 0.5,
            .doc = "Hole-map resolution (the map spans map_size_cells "
                   "cells); coarser covers more and matches worse."})
      .Add("origin_fraction_x",
           RFS_OPTION_FIELD(origin_fraction_x),
           {.min = 0,
            .max = 1,
            .doc = "Where the first pose sits along the map's x side."})
      .Add("origin_fraction_y",
           RFS_OPTION_FIELD(origin_fraction_y),
           {.min = 0, .max = 1, .doc = "Likewise along its y side."})
      .Add("hole_width_m",
           RFS_OPTION_FIELD(hole_width_m),
           {.unit = "m",
            .min = 0.05,
            .max = 2,
            .doc = "Width of the hole drawn behind each obstacle point; "
                   "wider tolerates larger odometry errors and blurs "
                   "nearby walls."})
      .Add("map_quality",
           RFS_OPTION_FIELD(map_quality),
           {.min = 1,
            .max = 255,
            .doc = "How fast the map follows new scans (tinySLAM's "
                   "quality)."})
      .Add("map_update_span",
           RFS_OPTION_FIELD(map_update_span),
           {.min = 1,
            .max = 16,
            .doc = "Times each beam is drawn over interpolated bearings, so "
                   "that far walls have no gaps."});
}

// Which returns the scans give.
void AddScan(OptionSchema<TinySlamOptions>& s) {
  s.Add("no_return_range_m",
        RFS_OPTION_FIELD(no_return_range_m),
        {.unit = "m",
         .min = 0,
         .max = 100,
         .doc = "A beam without a return clears a free ray this long (0: "
                "no free rays)."})
      .Add("max_range_m",
           RFS_OPTION_FIELD(max_range_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "Returns at or beyond this count as no return (0: only "
                   "the scan's own maximum)."})
      .Add("margin_beams",
           RFS_OPTION_FIELD(margin_beams),
           {.min = 0,
            .max = 10000,
            .doc = "Beams this many from either end of a scan are ignored "
                   "(the robot's own body)."})
      .Add("sweep_time_s_per_rad",
           RFS_OPTION_FIELD(sweep_time_s_per_rad),
           {.unit = "s/rad",
            .min = 0,
            .max = 0.5,
            .doc = "A sweeping scanner's time per radian, to move each return "
                   "to the scan's time stamp (0: the scan is "
                   "instantaneous)."})
      .Add("search_enabled",
           RFS_OPTION_FIELD(search_enabled),
           {.doc = "Off: scans are drawn at the odometry's prediction "
                   "without a search (the odometry-only map)."});
}

}  // namespace

const OptionSchema<MonteCarloSearchOptions>& MonteCarloSearchOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<MonteCarloSearchOptions>();
    AddMonteCarlo(*s);
    AddRefinement(*s);
    return s;
  }();
  return *schema;
}

Status MonteCarloSearchOptions::Validate() const {
  return Schema().Validate(*this, "MonteCarloSearchOptions");
}

const OptionSchema<TinySlamOptions>& TinySlamOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<TinySlamOptions>();
    AddMap(*s);
    AddScan(*s);
    s->Include(
        "search", RFS_OPTION_FIELD(search), MonteCarloSearchOptions::Schema());
    return s;
  }();
  return *schema;
}

Status TinySlamOptions::Validate() const {
  RFS_RETURN_IF_ERROR(search.Validate());
  return Schema().Validate(*this, "TinySlamOptions");
}

}  // namespace rfs::slam
