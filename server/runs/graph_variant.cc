// Variant `graph`: the job side of slam/graph_slam.h. Loads the motion input
// and the scans (server/runs/scan_inputs.h), runs the submap graph SLAM, and
// stores its trajectory, the occupancy grid of every node's scan at its
// optimised pose, the pose graph (g2o) and a summary.
#include "server/runs/graph_variant.h"

#include <numbers>
#include <string>
#include <vector>

#include "server/runs/scan_inputs.h"
#include "slam/graph_slam.h"
#include "slam/pose_graph/graph_io.h"

namespace rfs::server::runs {
namespace {

using Type = OptionSpec::Type;
constexpr double kDeg = std::numbers::pi / 180;

// The options whose default depends on the scan source (kFromScanSource)
// take the laser defaults (slam::GraphSlamOptions) or the depth ones
// (slam::DepthSurveyGraphSlamOptions).
std::vector<OptionSpec> GraphOptionSpecs() {
  const slam::GraphSlamOptions d;
  const slam::GraphSlamOptions depth = slam::DepthSurveyGraphSlamOptions();
  const auto by_source = FromScanSourceText;
  return {
      {"motion",
       Type::kString,
       "odometry+bearing",
       0,
       0,
       {"odometry+bearing", "odometry"},
       "The variant whose trajectory (with its default options) predicts "
       "each scan's pose: the online stage (default) or dead reckoning; a "
       "laser log's is its odometry."},
      {"scans",
       Type::kString,
       "auto",
       0,
       0,
       {"auto", "depth", "laser"},
       "Horizon scans from the depth frames, or an imported log's laser "
       "scans; auto takes depth when the survey has RGB-D frames."},
      {"resolution_m",
       Type::kNumber,
       d.local.resolution_m,
       0.01,
       0.5,
       {},
       "Submap cell size; finer sharpens the match and slows every search."},
      {"scans_per_submap",
       Type::kInteger,
       d.local.scans_per_submap,
       1,
       10000,
       {},
       "Nodes a submap takes while it is the newest (it gets as many again "
       "as the older one); fewer keep its drift small."},
      {"max_range_m",
       Type::kNumber,
       d.local.max_range_m,
       0.5,
       100,
       {},
       "Returns at or beyond this (or the scanner's maximum) free space "
       "instead of marking a wall."},
      {"min_travel_m",
       Type::kNumber,
       d.local.min_travel_m,
       0,
       10,
       {},
       "A scan becomes a node after this much travel..."},
      {"min_turn_deg",
       Type::kNumber,
       d.local.min_turn_rad / kDeg,
       0,
       180,
       {},
       "...or this much turning since the last node."},
      {"real_time_search",
       Type::kBool,
       d.local.real_time_search,
       0,
       0,
       {},
       "The correlative search before the Ceres refinement (off: Ceres "
       "starts at the prediction)."},
      {"search_linear_window_m",
       Type::kNumber,
       d.local.search_linear_window_m,
       0,
       2,
       {},
       "Its window in position around the prediction."},
      {"search_angular_window_deg",
       Type::kNumber,
       d.local.search_angular_window_rad / kDeg,
       0,
       90,
       {},
       "Its window in heading."},
      {"translation_weight",
       Type::kNumber,
       kFromScanSource,
       -1,
       1000,
       {},
       "Ceres's pull towards the predicted position (per metre); raising it "
       "trusts the motion input over the map." +
           by_source(d.local.translation_weight,
                     depth.local.translation_weight)},
      {"rotation_weight",
       Type::kNumber,
       kFromScanSource,
       -1,
       1000,
       {},
       "Ceres's pull towards the predicted heading (per radian)." +
           by_source(d.local.rotation_weight, depth.local.rotation_weight)},
      {"loop.sampling_ratio",
       Type::kNumber,
       d.loop.sampling_ratio,
       0,
       1,
       {},
       "Share of the (node, finished submap) pairs searched for loop "
       "closures; 0 turns loop closure off."},
      {"loop.max_distance_m",
       Type::kNumber,
       d.loop.max_distance_m,
       0,
       100,
       {},
       "Only submaps this near the node's current estimate are searched."},
      {"loop.linear_window_m",
       Type::kNumber,
       kFromScanSource,
       -1,
       50,
       {},
       "The branch-and-bound window in position." +
           by_source(d.loop.linear_window_m, depth.loop.linear_window_m)},
      {"loop.angular_window_deg",
       Type::kNumber,
       kFromScanSource,
       -1,
       180,
       {},
       "The branch-and-bound window in heading." +
           by_source(d.loop.angular_window_rad / kDeg,
                     depth.loop.angular_window_rad / kDeg)},
      {"loop.min_score",
       Type::kNumber,
       d.loop.min_score,
       0.1,
       0.9,
       {},
       "A match must score this (mean probability of its points) to become "
       "a constraint."},
      {"optimize_every_nodes",
       Type::kInteger,
       d.optimize_every_nodes,
       1,
       100000,
       {},
       "The pose graph is solved after this many new nodes (and at the "
       "end)."},
  };
}

}  // namespace

VariantDefinition GraphVariant() {
  VariantDefinition v;
  v.name = "graph";
  v.description =
      "Submap graph SLAM (Hess et al., ICRA 2016: Cartographer's 2D): "
      "correlative scan matching refined by Ceres into submaps, "
      "branch-and-bound loop closure, a sparse pose graph on Ceres with a "
      "Huber loss; on the depth horizon scans or a log's laser scans.";
  v.options = OptionTable(GraphOptionSpecs());
  v.execute = [](RunContext& rc) -> StatusOr<storage::RunResults> {
    const auto get = [&](const char* name) -> const nlohmann::json& {
      return OptionTable::Get(rc.options, name);
    };
    RFS_ASSIGN_OR_RETURN(ScanInputs inputs, LoadScanInputs(rc));
    slam::GraphSlamOptions o = inputs.scan_source == "depth"
                                   ? slam::DepthSurveyGraphSlamOptions()
                                   : slam::GraphSlamOptions();
    const auto set = [&](const char* name, double& field, double scale) {
      const double v = get(name);
      if (v != kFromScanSource) field = v * scale;
    };
    o.local.resolution_m = get("resolution_m");
    o.local.scans_per_submap = get("scans_per_submap");
    o.local.max_range_m = get("max_range_m");
    o.local.min_travel_m = get("min_travel_m");
    o.local.min_turn_rad = get("min_turn_deg").get<double>() * kDeg;
    o.local.real_time_search = get("real_time_search");
    o.local.search_linear_window_m = get("search_linear_window_m");
    o.local.search_angular_window_rad =
        get("search_angular_window_deg").get<double>() * kDeg;
    set("translation_weight", o.local.translation_weight, 1.0);
    set("rotation_weight", o.local.rotation_weight, 1.0);
    o.loop.sampling_ratio = get("loop.sampling_ratio");
    o.loop.max_distance_m = get("loop.max_distance_m");
    set("loop.linear_window_m", o.loop.linear_window_m, 1.0);
    set("loop.angular_window_deg", o.loop.angular_window_rad, kDeg);
    o.loop.min_score = get("loop.min_score");
    o.optimize_every_nodes = get("optimize_every_nodes");
    o.initial_map_T_base = inputs.motion.front().odom_T_base;
    o.seed = static_cast<uint64_t>(rc.seed);
    RFS_RETURN_IF_ERROR(o.Validate());
    RFS_ASSIGN_OR_RETURN(slam::GraphSlamRun run,
                         slam::RunGraphSlam(
                             inputs.scans,
                             inputs.motion,
                             inputs.base_T_laser,
                             o,
                             [&rc](double f, std::string_view) {
                               rc.progress(0.5 + 0.5 * f, "graph");
                             },
                             rc.stop_requested));
    storage::RunResults r;
    RFS_RETURN_IF_ERROR(StoreScanRun(run.trajectory, run.map, "graph", r));
    RFS_ASSIGN_OR_RETURN(
        std::string g2o,
        slam::FormatPoseGraph(run.graph, slam::PoseGraphFormat::kG2o));
    r.artifacts.push_back({"graph.g2o", "text/plain", std::move(g2o)});
    const slam::GraphSlamSummary& s = run.summary;
    r.summary_json =
        nlohmann::json{
            {"text", s.ToString()},
            {"motion_input", inputs.motion_name},
            {"motion_summary", inputs.motion_summary},
            {"scan_source", inputs.scan_source},
            {"empty_scans", inputs.empty_scans},
            {"scans", s.scans},
            {"matched", s.matched},
            {"skipped_sparse", s.skipped_sparse},
            {"skipped_outside_odometry", s.skipped_outside_odometry},
            {"nodes", s.nodes},
            {"submaps", s.submaps},
            {"loop_searches", s.loop_searches},
            {"loop_closures", s.loop_closures},
            {"loop_rejected", s.loop_rejected},
            {"optimizations", s.optimizations},
            {"local_s", s.local_s},
            {"loop_s", s.loop_s},
            {"optimize_s", s.optimize_s},
            {"s_per_s_of_data", s.data_s > 0 ? s.total_s / s.data_s : 0.0},
            {"peak_grid_bytes", s.peak_bytes},
            {"last_solve", s.last_solve},
            {"map",
             {{"width_cells", run.map.width_cells},
              {"height_cells", run.map.height_cells},
              {"resolution_m", run.map.resolution_m},
              {"origin_x_m", run.map.origin_x_m},
              {"origin_y_m", run.map.origin_y_m}}}}
            .dump();
    rc.progress(1, "graph done");
    return r;
  };
  return v;
}

}  // namespace rfs::server::runs
