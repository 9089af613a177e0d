// Variant `dpslam`: the job side of slam/dpslam.h. Loads the motion input (the
// trajectory another built-in variant computes on the same survey), makes the
// horizon scans from the depth frames (or takes an imported log's laser
// scans), runs the filter, and stores the best particle's trajectory, the
// occupancy grid (nav2 map_server PGM + YAML, and a PNG) and a summary.

#include <algorithm>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "slam/dpslam.h"
#include "slam/variants/scan_inputs.h"

namespace rfs::slam {
namespace {

// Options marked input_default take the scan source's value
// (LaserLogDpSlamOptions or DepthSurveyDpSlamOptions) at kInputDefault; the
// run applies the values over that source's defaults.
struct DpSlamVariantOptions {
  ScanInputOptions input;
  DpSlamOptions dpslam = DepthSurveyDpSlamOptions();
};

const OptionSchema<DpSlamVariantOptions>& DpSlamVariantSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<DpSlamVariantOptions>();
    AddScanInputs(*s,
                  "The variant whose trajectory (with its default options) "
                  "is the filter's motion input: the online stage (default) "
                  "or dead reckoning.");
    DpSlamVariantOptions laser;
    laser.dpslam = LaserLogDpSlamOptions();
    // The variant draws survivors as the release does: one per sample.
    s->Include(RFS_OPTION_FIELD(dpslam), DpSlamOptions::Schema())
        .Exclude({"survivor_draws_per_particle"})
        .MarkInputDefaults(laser, s->defaults(), DefaultBySource);
    return s;
  }();
  return *schema;
}

}  // namespace

Variant DpSlamVariant() {
  Variant v;
  v.name = "dpslam";
  v.description =
      "DP-SLAM (Eliazar & Parr 2003/2004; paper section III-D): a particle "
      "filter whose particles share one occupancy grid through an ancestry "
      "tree, on the depth horizon scans with odometry+bearing as motion "
      "input; stores the best particle's trajectory and its map.";
  v.inputs = ScanVariantInputs();
  v.options = DpSlamVariantSchema();
  v.run = [](const VariantInput& rc) -> StatusOr<VariantResult> {
    const auto& schema = DpSlamVariantSchema();
    auto options = schema.defaults();
    schema.Apply(rc.options, options);
    RFS_ASSIGN_OR_RETURN(ScanInputs inputs, LoadScanInputs(rc, options.input));
    const std::vector<OdometryPose>& motion = inputs.motion;

    // Options the schema does not expose, and those left at their input
    // default, keep the scan source's values.
    options.dpslam = inputs.scan_source == "laser"
                         ? slam::LaserLogDpSlamOptions()
                         : slam::DepthSurveyDpSlamOptions();
    schema.Apply(rc.options, options);
    slam::DpSlamOptions& o = options.dpslam;
    o.survivor_draws_per_particle = o.samples_per_particle;
    o.initial_map_T_base = motion.front().odom_T_base;
    o.seed = static_cast<uint64_t>(rc.seed);
    RFS_RETURN_IF_ERROR(o.Validate());
    RFS_ASSIGN_OR_RETURN(slam::DpSlamRun run,
                         slam::RunDpSlam(inputs.scans,
                                         motion,
                                         inputs.base_T_laser,
                                         o,
                                         {},
                                         rc.hooks.Within(0.5, 1)));

    VariantResult r;
    RFS_RETURN_IF_ERROR(StoreScanRun(run.trajectory, run.map, "dpslam", r));

    const slam::DpSlamSummary& s = run.summary;
    nlohmann::json neff = nlohmann::json::array();
    for (const slam::DpSlamStep& step : run.steps) {
      if (step.kind != slam::DpSlamStepKind::kIntegrated) continue;
      neff.push_back({{"t_ns", step.t.ns()},
                      {"effective_particles", step.effective_particles}});
    }
    r.summary_json = nlohmann::json{
        {"text", s.ToString()},
        {"motion_input", inputs.motion_name},
        {"motion_summary", inputs.motion_summary},
        {"scan_source", inputs.scan_source},
        {"empty_scans", inputs.empty_scans},
        {"particles", s.particles},
        {"samples", s.samples},
        {"scans", s.scans},
        {"integrated", s.integrated},
        {"skipped_small_motion", s.skipped_small_motion},
        {"skipped_sparse", s.skipped_sparse},
        {"skipped_outside_odometry", s.skipped_outside_odometry},
        {"ms_per_integrated_scan", s.ms_per_integrated_scan},
        {"max_ms_per_scan", s.max_ms_per_scan},
        {"s_per_s_of_data", s.data_s > 0 ? s.total_s / s.data_s : 0.0},
        {"mean_effective_particles", s.mean_effective_particles},
        {"min_effective_particles", s.min_effective_particles},
        {"peak_memory_bytes", s.peak_memory.bytes},
        {"peak_ancestry_nodes", s.peak_memory.ancestry_nodes},
        {"peak_map_entries", s.peak_memory.map_entries},
        {"map",
         {{"width_cells", run.map.width_cells},
          {"height_cells", run.map.height_cells},
          {"resolution_m", run.map.resolution_m},
          {"origin_x_m", run.map.origin_x_m},
          {"origin_y_m", run.map.origin_y_m}}},
        {"proposal", slam::DpSlamProposalName(o.proposal)},
        {"resampling", slam::DpSlamResamplingName(o.resampling)},
        {"resamplings", s.resamplings},
        {"match_failure_share", s.match_failure_share},
        {"effective_particles",
         std::move(
             neff)}}.dump();
    rc.hooks.Report(1, "dpslam done");
    return r;
  };
  return v;
}

}  // namespace rfs::slam
