// Variant `dpslam`: the job side of slam/dpslam.h. Loads the motion input (the
// trajectory another built-in variant computes on the same survey), makes the
// horizon scans from the depth frames (or takes an imported log's laser
// scans), runs the filter, and stores the best particle's trajectory, the
// occupancy grid (nav2 map_server PGM + YAML, and a PNG) and a summary.
#include "server/runs/dpslam_variant.h"

#include <algorithm>
#include <string>
#include <type_traits>
#include <vector>

#include "server/runs/scan_inputs.h"
#include "slam/dpslam.h"

namespace rfs::server::runs {
namespace {

using Type = OptionSpec::Type;

// Defaults for a depth survey (slam::DepthSurveyDpSlamOptions); those that
// differ for a laser log's scans (slam::LaserLogDpSlamOptions) default to
// kFromScanSource.
std::vector<OptionSpec> DpSlamOptionSpecs() {
  const slam::DpSlamOptions d = slam::DepthSurveyDpSlamOptions();
  const slam::DpSlamOptions laser = slam::LaserLogDpSlamOptions();
  return {
      {"motion",
       Type::kString,
       "odometry+bearing",
       0,
       0,
       {"odometry+bearing", "odometry"},
       "The variant whose trajectory (with its default options) is the "
       "filter's motion input: the online stage (default) or dead "
       "reckoning."},
      {"scans",
       Type::kString,
       "auto",
       0,
       0,
       {"auto", "depth", "laser"},
       "Horizon scans from the depth frames, or an imported log's laser "
       "scans; auto takes depth when the survey has RGB-D frames."},
      {"proposal",
       Type::kString,
       std::string(slam::DpSlamProposalName(d.proposal)),
       0,
       0,
       {"odometry", "scan-match"},
       "How each particle's samples are drawn: through the motion model "
       "(DP-SLAM's), or around a scan match against the particle's own map "
       "(Grisetti et al. 2007's improved proposal; fewer particles hold "
       "large loops, each costs a match)."},
      {"resampling",
       Type::kString,
       std::string(slam::DpSlamResamplingName(d.resampling)),
       0,
       0,
       {"every-step", "adaptive"},
       "every-step: DP-SLAM's, particles x samples_per_particle samples a "
       "step; adaptive: one sample a particle, weights carried, resampled "
       "only when the effective sample size falls below resample_threshold "
       "x particles (GMapping's)."},
      {"resample_threshold",
       Type::kNumber,
       d.resample_threshold,
       0.01,
       1,
       {},
       "Adaptive resampling's share of the particles (0.5); raising it "
       "resamples more often."},
      {"min_beam_spacing_deg",
       Type::kNumber,
       d.min_beam_spacing_rad * 180 / 3.14159265358979323846,
       0,
       45,
       {},
       "Beams closer in bearing than this to the last one used are skipped "
       "(0: every beam_stride-th is used)."},
      {"particles",
       Type::kInteger,
       d.particles,
       1,
       5000,
       {},
       "Distinct particles kept per step (DP-SLAM's PARTICLE_NUMBER, 50); "
       "time grows about linearly with it."},
      {"samples_per_particle",
       Type::kInteger,
       static_cast<int>(kFromScanSource),
       -1,
       100,
       {},
       "Proposal samples per particle (the release: 10)." +
           FromScanSourceText(laser.samples_per_particle,
                              d.samples_per_particle)},
      {"culling_log_threshold",
       Type::kNumber,
       kFromScanSource,
       -1,
       100,
       {},
       "Samples this far (log-likelihood) below the best after a scoring "
       "pass are dropped (the release: 13); lower is faster and riskier." +
           FromScanSourceText(laser.culling_log_threshold,
                              d.culling_log_threshold)},
      {"cell_size_m",
       Type::kNumber,
       d.cell_size_m,
       0.01,
       0.5,
       {},
       "Grid cell size (the release: 1/35 m)."},
      {"range_std_m",
       Type::kNumber,
       d.range_std_m,
       0.005,
       1,
       {},
       "Range error std of the laser likelihood (0.05 m for a Kinect "
       "horizon scan; the release's SICK model: 0.13 m)."},
      {"beam_stride",
       Type::kInteger,
       d.beam_stride,
       1,
       100,
       {},
       "Every n-th beam is used (a 320-column horizon scan at 4: 80 "
       "beams)."},
      {"max_range_m",
       Type::kNumber,
       d.max_range_m,
       0.5,
       80,
       {},
       "Returns at or beyond this (or the scan's own maximum) are 'no "
       "return': they clear space without a stop."},
      {"min_returns",
       Type::kInteger,
       d.min_returns,
       0,
       10000,
       {},
       "Scans with fewer returns are not integrated (open space); the next "
       "integrated step widens its motion noise."},
      {"sparse_min_returns_on_map",
       Type::kInteger,
       d.sparse_min_returns_on_map,
       0,
       10000,
       {},
       "A scan with fewer than min_returns returns is still integrated "
       "when this many of them land on walls already mapped (the last "
       "metres of a corridor before open space)."},
      {"blind_noise_growth",
       Type::kNumber,
       d.blind_noise_growth,
       0,
       10,
       {},
       "Motion std growth per skipped sparse scan."},
      {"motion_noise.alpha1_rad_per_rad",
       Type::kNumber,
       d.motion.alpha1_rad_per_rad,
       0,
       10,
       {},
       "Rotation noise per radian turned."},
      {"motion_noise.alpha2_rad_per_m",
       Type::kNumber,
       d.motion.alpha2_rad_per_m,
       0,
       10,
       {},
       "Rotation noise per metre travelled."},
      {"motion_noise.alpha3_m_per_m",
       Type::kNumber,
       d.motion.alpha3_m_per_m,
       0,
       10,
       {},
       "Translation noise per metre travelled."},
      {"motion_noise.alpha4_m_per_rad",
       Type::kNumber,
       d.motion.alpha4_m_per_rad,
       0,
       10,
       {},
       "Translation noise per radian turned."},
      {"motion_noise.min_rotation_std_rad",
       Type::kNumber,
       d.motion.min_rotation_std_rad,
       0,
       1,
       {},
       "Floor of the rotation noise per integrated scan (0.002 rad: 0.11 "
       "deg)."},
      {"min_travel_m",
       Type::kNumber,
       kFromScanSource,
       -1,
       10,
       {},
       "A scan is integrated once the odometry moved this far..." +
           FromScanSourceText(laser.min_travel_m, d.min_travel_m)},
      {"min_turn_rad",
       Type::kNumber,
       kFromScanSource,
       -1,
       3.2,
       {},
       "...or turned this much since the last integrated scan." +
           FromScanSourceText(laser.min_turn_rad, d.min_turn_rad)},
  };
}

}  // namespace

VariantDefinition DpSlamVariant() {
  VariantDefinition v;
  v.name = "dpslam";
  v.description =
      "DP-SLAM (Eliazar & Parr 2003/2004; paper section III-D): a particle "
      "filter whose particles share one occupancy grid through an ancestry "
      "tree, on the depth horizon scans with odometry+bearing as motion "
      "input; stores the best particle's trajectory and its map.";
  v.options = OptionTable(DpSlamOptionSpecs());
  v.execute = [](RunContext& rc) -> StatusOr<storage::RunResults> {
    const auto get = [&](const char* name) -> const nlohmann::json& {
      return OptionTable::Get(rc.options, name);
    };
    RFS_ASSIGN_OR_RETURN(ScanInputs inputs, LoadScanInputs(rc));
    const std::vector<OdometryPose>& motion = inputs.motion;

    // Options the table does not expose, and those left at
    // kFromScanSource, keep the scan source's values.
    slam::DpSlamOptions o = inputs.scan_source == "laser"
                                ? slam::LaserLogDpSlamOptions()
                                : slam::DepthSurveyDpSlamOptions();
    const auto set = [&](const char* name, auto& field) {
      const double v = get(name);
      if (v != kFromScanSource) {
        field = static_cast<std::remove_reference_t<decltype(field)>>(v);
      }
    };
    RFS_ASSIGN_OR_RETURN(
        o.proposal,
        slam::ParseDpSlamProposal(get("proposal").get<std::string>()));
    RFS_ASSIGN_OR_RETURN(
        o.resampling,
        slam::ParseDpSlamResampling(get("resampling").get<std::string>()));
    o.resample_threshold = get("resample_threshold");
    o.min_beam_spacing_rad = get("min_beam_spacing_deg").get<double>() *
                             3.14159265358979323846 / 180;
    o.particles = get("particles");
    set("samples_per_particle", o.samples_per_particle);
    o.survivor_draws_per_particle = o.samples_per_particle;
    set("culling_log_threshold", o.culling_log_threshold);
    o.cell_size_m = get("cell_size_m");
    o.range_std_m = get("range_std_m");
    o.beam_stride = get("beam_stride");
    o.max_range_m = get("max_range_m");
    o.min_returns = get("min_returns");
    o.sparse_min_returns_on_map = get("sparse_min_returns_on_map");
    o.blind_noise_growth = get("blind_noise_growth");
    o.motion.alpha1_rad_per_rad = get("motion_noise.alpha1_rad_per_rad");
    o.motion.alpha2_rad_per_m = get("motion_noise.alpha2_rad_per_m");
    o.motion.alpha3_m_per_m = get("motion_noise.alpha3_m_per_m");
    o.motion.alpha4_m_per_rad = get("motion_noise.alpha4_m_per_rad");
    o.motion.min_rotation_std_rad = get("motion_noise.min_rotation_std_rad");
    set("min_travel_m", o.min_travel_m);
    set("min_turn_rad", o.min_turn_rad);
    o.initial_map_T_base = motion.front().odom_T_base;
    o.seed = static_cast<uint64_t>(rc.seed);
    RFS_RETURN_IF_ERROR(o.Validate());
    RFS_ASSIGN_OR_RETURN(slam::DpSlamRun run,
                         slam::RunDpSlam(
                             inputs.scans,
                             motion,
                             inputs.base_T_laser,
                             o,
                             {},
                             [&rc](double f, std::string_view) {
                               rc.progress(0.5 + 0.5 * f, "dpslam");
                             },
                             rc.stop_requested));

    storage::RunResults r;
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
    rc.progress(1, "dpslam done");
    return r;
  };
  return v;
}

}  // namespace rfs::server::runs
