// Variant `graph`: the job side of slam/graph_slam.h. Loads the motion input
// and the scans (slam/variants/scan_inputs.h), runs the submap graph SLAM, and
// stores its trajectory, the occupancy grid of every node's scan at its
// optimised pose, the pose graph (g2o) and a summary.

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "slam/graph_slam.h"
#include "slam/pose_graph/graph_io.h"
#include "slam/variants/scan_inputs.h"

namespace rfs::slam {
namespace {

// Options marked input_default take the scan source's value
// (GraphSlamOptions for laser, DepthSurveyGraphSlamOptions) at
// kInputDefault; the run applies the values over that source's defaults.
struct GraphVariantOptions {
  ScanInputOptions input;
  GraphSlamOptions graph;
};

const OptionSchema<GraphVariantOptions>& GraphVariantSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<GraphVariantOptions>();
    AddScanInputs(*s,
                  "The variant whose trajectory (with its default options) "
                  "predicts each scan's pose: the online stage (default) or "
                  "dead reckoning; a laser log's is its odometry.");
    GraphVariantOptions depth;
    depth.graph = DepthSurveyGraphSlamOptions();
    s->Include(RFS_OPTION_FIELD(graph), GraphSlamOptions::Schema())
        .MarkInputDefaults(s->defaults(), depth, DefaultBySource);
    return s;
  }();
  return *schema;
}

}  // namespace

Variant GraphVariant() {
  Variant v;
  v.name = "graph";
  v.description =
      "Submap graph SLAM (Hess et al., ICRA 2016: Cartographer's 2D): "
      "correlative scan matching refined by Ceres into submaps, "
      "branch-and-bound loop closure, a sparse pose graph on Ceres with a "
      "Huber loss; on the depth horizon scans or a log's laser scans.";
  v.inputs = ScanVariantInputs();
  v.options = GraphVariantSchema();
  v.run = [](const VariantInput& rc) -> StatusOr<VariantResult> {
    const auto& schema = GraphVariantSchema();
    auto options = schema.defaults();
    schema.Apply(rc.options, options);
    RFS_ASSIGN_OR_RETURN(ScanInputs inputs, LoadScanInputs(rc, options.input));
    // Options the schema does not expose, and those left at their input
    // default, keep the scan source's values.
    options.graph = inputs.scan_source == "depth"
                        ? slam::DepthSurveyGraphSlamOptions()
                        : slam::GraphSlamOptions();
    schema.Apply(rc.options, options);
    slam::GraphSlamOptions& o = options.graph;
    o.initial_map_T_base = inputs.motion.front().odom_T_base;
    o.seed = static_cast<uint64_t>(rc.seed);
    RFS_RETURN_IF_ERROR(o.Validate());
    RFS_ASSIGN_OR_RETURN(slam::GraphSlamRun run,
                         slam::RunGraphSlam(inputs.scans,
                                            inputs.motion,
                                            inputs.base_T_laser,
                                            o,
                                            rc.hooks.Within(0.5, 1)));
    VariantResult r;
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
    rc.hooks.Report(1, "graph done");
    return r;
  };
  return v;
}

}  // namespace rfs::slam
