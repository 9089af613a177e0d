// The one description of the submap graph SLAM's options (core/options.h):
// the ranges Validate() checks, and the names, units and docs a run spec and
// the API's option tables use. graph_slam.h says why each default is what it
// is (Cartographer's, or measured).

#include <cmath>
#include <string>

#include "core/angle.h"
#include "slam/graph_slam.h"

namespace rfs::slam {
namespace {

// The submaps and which scans become nodes.
void AddSubmaps(OptionSchema<GraphSlamLocalOptions>& s) {
  s.Add("resolution_m",
        RFS_OPTION_FIELD(resolution_m),
        {.unit = "m",
         .min = 0.01,
         .max = 0.5,
         .doc = "Submap cell size; finer sharpens the match and slows every "
                "search."})
      .Add("scans_per_submap",
           RFS_OPTION_FIELD(scans_per_submap),
           {.min = 1,
            .max = 100000,
            .doc = "Nodes a submap takes while it is the newest (it gets as "
                   "many again as the older one); fewer keep its drift "
                   "small."})
      .Add("min_range_m",
           RFS_OPTION_FIELD(min_range_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "Nearer returns are ignored (the robot's own body)."})
      .Add("max_range_m",
           RFS_OPTION_FIELD(max_range_m),
           {.unit = "m",
            .min = 0.5,
            .max = 100,
            .doc = "Returns at or beyond this (or the scanner's maximum) free "
                   "space instead of marking a wall."})
      .Add("missing_ray_m",
           RFS_OPTION_FIELD(missing_ray_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "Free space a beam without a return clears (0: none)."})
      .Add("voxel_m",
           RFS_OPTION_FIELD(voxel_m),
           {.unit = "m",
            .min = 0,
            .max = 1,
            .doc = "Returns are thinned to one per square this wide before "
                   "insertion (0: all kept)."})
      .Add("min_returns",
           RFS_OPTION_FIELD(min_returns),
           {.min = 1,
            .max = 100000,
            .doc = "A scan with fewer returns is neither matched nor "
                   "inserted (open space before a depth camera)."})
      .Add("min_travel_m",
           RFS_OPTION_FIELD(min_travel_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "A scan becomes a node after this much travel..."})
      .Add("min_turn_deg",
           RFS_OPTION_FIELD(min_turn_rad),
           {.unit = "deg",
            .min = 0,
            .max = 180,
            .doc = "...or this much turning since the last node...",
            .to_option = kDegPerRad,
            .from_option = kRadPerDeg})
      .Add("max_interval_s",
           RFS_OPTION_FIELD(max_interval_s),
           {.unit = "s",
            .min = 0.01,
            .max = 3600,
            .doc = "...or this much time."})
      .Add("hit_probability",
           RFS_OPTION_FIELD(hit_probability),
           {.min = 0.51,
            .max = 0.99,
            .doc = "Odds update of a cell a return falls in; higher makes a "
                   "wall count after fewer hits."})
      .Add("miss_probability",
           RFS_OPTION_FIELD(miss_probability),
           {.min = 0.01,
            .max = 0.49,
            .doc = "Odds update of a cell a ray crosses."});
}

// The scan-to-submap match: the correlative search, then Ceres.
void AddMatch(OptionSchema<GraphSlamLocalOptions>& s) {
  s.Add("match_max_voxel_m",
        RFS_OPTION_FIELD(match_max_voxel_m),
        {.unit = "m",
         .min = 0.001,
         .max = 10,
         .doc = "The match's adaptive voxel filter grows its voxel up to "
                "this..."})
      .Add("match_min_points",
           RFS_OPTION_FIELD(match_min_points),
           {.min = 1,
            .max = 100000,
            .doc = "...while this many points remain; more cost time "
                   "linearly."})
      .Add("real_time_search",
           RFS_OPTION_FIELD(real_time_search),
           {.doc = "The correlative search before the Ceres refinement (off: "
                   "Ceres starts at the prediction)."})
      .Add("search_linear_window_m",
           RFS_OPTION_FIELD(search_linear_window_m),
           {.unit = "m",
            .min = 0,
            .max = 2,
            .doc = "Its window in position around the prediction."})
      .Add("search_angular_window_deg",
           RFS_OPTION_FIELD(search_angular_window_rad),
           {.unit = "deg",
            .min = 0,
            .max = 90,
            .doc = "Its window in heading.",
            .to_option = kDegPerRad,
            .from_option = kRadPerDeg})
      .Add("search_translation_weight",
           RFS_OPTION_FIELD(search_translation_weight),
           {.unit = "1/m",
            .min = 0,
            .max = 1000,
            .doc = "How fast its scores fall with the distance from the "
                   "prediction."})
      .Add("search_rotation_weight",
           RFS_OPTION_FIELD(search_rotation_weight),
           {.unit = "1/rad",
            .min = 0,
            .max = 1000,
            .doc = "Likewise with the turn from the prediction."})
      .Add("occupied_space_weight",
           RFS_OPTION_FIELD(occupied_space_weight),
           {.min = 0.001,
            .max = 1000,
            .doc = "Ceres's weight of the grid's fit."})
      .Add("translation_weight",
           RFS_OPTION_FIELD(translation_weight),
           {.unit = "1/m",
            .min = 0,
            .max = 1000,
            .doc = "Ceres's pull towards the predicted position (per metre); "
                   "raising it trusts the motion input over the map."})
      .Add("rotation_weight",
           RFS_OPTION_FIELD(rotation_weight),
           {.unit = "1/rad",
            .min = 0,
            .max = 1000,
            .doc = "Ceres's pull towards the predicted heading (per "
                   "radian)."})
      // GraphSlamOptions' own max_iterations is the pose graph's.
      .Add("match_max_iterations",
           RFS_OPTION_FIELD(max_iterations),
           {.min = 1,
            .max = 1000,
            .doc = "Ceres iterations of one scan's match at most."});
}

// The branch-and-bound search and what makes its match a constraint.
void AddLoopSearch(OptionSchema<GraphSlamLoopOptions>& s) {
  s.Add("sampling_ratio",
        RFS_OPTION_FIELD(sampling_ratio),
        {.min = 0,
         .max = 1,
         .doc = "Share of the (node, finished submap) pairs searched for "
                "loop closures; 0 turns loop closure off."})
      .Add("min_search_spacing_m",
           RFS_OPTION_FIELD(min_search_spacing_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "A submap is searched with a node only this much travel "
                   "after the last node searched against it (0: no "
                   "spacing); raising it searches fewer."})
      .Add("max_distance_m",
           RFS_OPTION_FIELD(max_distance_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "Only submaps this near the node's current estimate are "
                   "searched."})
      .Add("linear_window_m",
           RFS_OPTION_FIELD(linear_window_m),
           {.unit = "m",
            .min = 0,
            .max = 50,
            .doc = "The branch-and-bound window in position."})
      .Add("angular_window_deg",
           RFS_OPTION_FIELD(angular_window_rad),
           {.unit = "deg",
            .min = 0,
            .max = 180,
            .doc = "The branch-and-bound window in heading.",
            .to_option = kDegPerRad,
            .from_option = kRadPerDeg})
      .Add("branch_and_bound_depth",
           RFS_OPTION_FIELD(branch_and_bound_depth),
           {.min = 1,
            .max = 12,
            .doc = "Levels of the precomputed grids (Cartographer: 7)."})
      .Add("min_score",
           RFS_OPTION_FIELD(min_score),
           {.min = 0.1,
            .max = 0.9,
            .doc = "A match must score this (mean probability of its points) "
                   "to become a constraint."})
      .Add("max_voxel_m",
           RFS_OPTION_FIELD(max_voxel_m),
           {.unit = "m",
            .min = 0.001,
            .max = 10,
            .doc = "The loop search's adaptive voxel filter grows up to "
                   "this..."})
      .Add(
          "min_points",
          RFS_OPTION_FIELD(min_points),
          {.min = 1, .max = 100000, .doc = "...while this many points remain."})
      .Add("max_range_m",
           RFS_OPTION_FIELD(max_range_m),
           {.unit = "m",
            .min = 0.5,
            .max = 100,
            .doc = "Points farther from the robot are left out (nearer ones "
                   "make a faster search)."})
      .Add("ambiguity_shift_m",
           RFS_OPTION_FIELD(ambiguity_shift_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "A match is ambiguous when the scan shifted this far "
                   "along x or y..."})
      .Add("ambiguity_turn_rad",
           RFS_OPTION_FIELD(ambiguity_turn_rad),
           {.unit = "rad",
            .min = 0,
            .max = 1,
            .doc = "...or turned this much..."})
      .Add("ambiguity_ratio",
           RFS_OPTION_FIELD(ambiguity_ratio),
           {.min = 0.01,
            .max = 1,
            .doc = "...still scores this share of its score (1: no check; "
                   "lower rejects more)."});
}

// A loop match's refinement and its constraint in the pose graph.
void AddLoopConstraint(OptionSchema<GraphSlamLoopOptions>& s) {
  s.Add("occupied_space_weight",
        RFS_OPTION_FIELD(occupied_space_weight),
        {.min = 0.001,
         .max = 1000,
         .doc = "The match refinement's weight of the grid's fit."})
      .Add("translation_weight",
           RFS_OPTION_FIELD(translation_weight),
           {.unit = "1/m",
            .min = 0,
            .max = 1000,
            .doc = "Its pull towards the branch-and-bound position."})
      .Add("rotation_weight",
           RFS_OPTION_FIELD(rotation_weight),
           {.unit = "1/rad",
            .min = 0,
            .max = 1000,
            .doc = "Its pull towards the branch-and-bound heading."})
      .Add("constraint_translation_weight",
           RFS_OPTION_FIELD(constraint_translation_weight),
           {.unit = "1/m",
            .min = 0.001,
            .max = 1e6,
            .doc = "The constraint's weight in position (1 / std)."})
      .Add("constraint_rotation_weight",
           RFS_OPTION_FIELD(constraint_rotation_weight),
           {.unit = "1/rad",
            .min = 0.001,
            .max = 1e6,
            .doc = "Its weight in heading (1 / std)."})
      .Add("huber_scale",
           RFS_OPTION_FIELD(huber_scale),
           {.min = 0.01,
            .max = 100,
            .doc = "Where its Huber loss starts, in whitened units; lower "
                   "discounts good closures too."})
      .Add("max_residual_m",
           RFS_OPTION_FIELD(max_residual_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "A closure the optimum misses by more is removed and the "
                   "graph solved again (0: all kept)..."})
      .Add("max_residual_rad",
           RFS_OPTION_FIELD(max_residual_rad),
           {.unit = "rad",
            .min = 0,
            .max = 3.2,
            .doc = "...or by more than this in heading."});
}

// The pose graph's edges and solves, and the bounds against runaways.
void AddGraph(OptionSchema<GraphSlamOptions>& s) {
  s.Add("intra_translation_weight",
        RFS_OPTION_FIELD(intra_translation_weight),
        {.unit = "1/m",
         .min = 0.001,
         .max = 1e6,
         .doc = "Weight of a node's constraint to its submaps in position."})
      .Add("intra_rotation_weight",
           RFS_OPTION_FIELD(intra_rotation_weight),
           {.unit = "1/rad",
            .min = 0.001,
            .max = 1e6,
            .doc = "...and in heading."})
      .Add("local_translation_weight",
           RFS_OPTION_FIELD(local_translation_weight),
           {.unit = "1/m",
            .min = 0,
            .max = 1e6,
            .doc = "Weight of the local match's step between consecutive "
                   "nodes in position; higher keeps the path locally rigid."})
      .Add("local_rotation_weight",
           RFS_OPTION_FIELD(local_rotation_weight),
           {.unit = "1/rad", .min = 0, .max = 1e6, .doc = "...and in heading."})
      .Add("odometry_translation_weight",
           RFS_OPTION_FIELD(odometry_translation_weight),
           {.unit = "1/m",
            .min = 0,
            .max = 1e6,
            .doc = "Weight of the motion input's step between consecutive "
                   "nodes in position (0: no such edge)."})
      .Add("odometry_rotation_weight",
           RFS_OPTION_FIELD(odometry_rotation_weight),
           {.unit = "1/rad", .min = 0, .max = 1e6, .doc = "...and in heading."})
      .Add("optimize_every_nodes",
           RFS_OPTION_FIELD(optimize_every_nodes),
           {.min = 1,
            .max = 100000,
            .doc = "The pose graph is solved after this many new nodes (and "
                   "at the end)."})
      .Add("max_iterations",
           RFS_OPTION_FIELD(max_iterations),
           {.min = 1,
            .max = 10000,
            .doc = "Solver iterations of each of those solves at most..."})
      .Add("final_iterations",
           RFS_OPTION_FIELD(final_iterations),
           {.min = 1, .max = 10000, .doc = "...and of the final one."})
      .Add("max_map_extent_m",
           RFS_OPTION_FIELD(max_map_extent_m),
           {.unit = "m",
            .min = 1,
            .max = 1e6,
            .doc = "Cells farther from the origin are refused, against "
                   "runaway odometry."})
      .Add("max_grid_cells",
           RFS_OPTION_FIELD(max_grid_cells),
           {.min = 1024,
            .max = 2147483647,
            .doc = "Grids of more cells are refused (about 8 bytes a "
                   "cell), against runaway odometry."});
}

}  // namespace

const OptionSchema<GraphSlamLocalOptions>& GraphSlamLocalOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<GraphSlamLocalOptions>();
    AddSubmaps(*s);
    AddMatch(*s);
    return s;
  }();
  return *schema;
}

Status GraphSlamLocalOptions::Validate() const {
  const std::string p = "GraphSlamOptions.local";
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, p));
  if (min_range_m >= max_range_m) {
    return InvalidArgumentError("must be below max_range_m",
                                p + ".min_range_m");
  }
  if (search_linear_window_m / resolution_m > 200) {
    return InvalidArgumentError("spans more than 200 cells",
                                p + ".search_linear_window_m");
  }
  return Status::Ok();
}

const OptionSchema<GraphSlamLoopOptions>& GraphSlamLoopOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<GraphSlamLoopOptions>();
    AddLoopSearch(*s);
    AddLoopConstraint(*s);
    return s;
  }();
  return *schema;
}

Status GraphSlamLoopOptions::Validate() const {
  return Schema().Validate(*this, "GraphSlamOptions.loop");
}

const OptionSchema<GraphSlamOptions>& GraphSlamOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<GraphSlamOptions>();
    s->Include(RFS_OPTION_FIELD(local), GraphSlamLocalOptions::Schema())
        .Include(
            "loop", RFS_OPTION_FIELD(loop), GraphSlamLoopOptions::Schema());
    AddGraph(*s);
    return s;
  }();
  return *schema;
}

Status GraphSlamOptions::Validate() const {
  RFS_RETURN_IF_ERROR(local.Validate());
  RFS_RETURN_IF_ERROR(loop.Validate());
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "GraphSlamOptions"));
  if (!std::isfinite(initial_map_T_base.x()) ||
      !std::isfinite(initial_map_T_base.y()) ||
      !std::isfinite(initial_map_T_base.theta())) {
    return InvalidArgumentError("must be finite",
                                "GraphSlamOptions.initial_map_T_base");
  }
  return Status::Ok();
}

}  // namespace rfs::slam
