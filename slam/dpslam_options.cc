// The one description of DP-SLAM's options (core/options.h): the ranges
// Validate() checks, and the names, units and docs a run spec and the API's
// option tables use. The header says why each default is what it is.

#include <cmath>
#include <string>

#include "core/angle.h"
#include "slam/dpslam.h"

namespace rfs::slam {
namespace {

Status FiniteAxis(const CdtAxis& a, const char* field) {
  if (!std::isfinite(a.mean_per_m) || !std::isfinite(a.mean_per_rad) ||
      !(a.std_per_m >= 0) || !(a.std_per_rad >= 0) || !(a.min_std >= 0) ||
      !std::isfinite(a.std_per_m) || !std::isfinite(a.std_per_rad) ||
      !std::isfinite(a.min_std)) {
    return InvalidArgumentError(
        "means must be finite and stds non-negative and finite", field);
  }
  return Status::Ok();
}

}  // namespace

const OptionSchema<DpSlamMotionOptions>& DpSlamMotionOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<DpSlamMotionOptions>();
    s->AddEnum("model",
               RFS_OPTION_FIELD(kind),
               EnumNames({DpSlamMotionModelKind::kOdometryNoise,
                          DpSlamMotionModelKind::kLearnedCdt},
                         DpSlamMotionModelName),
               "The odometry motion model (Thrun et al. 5.4, the alphas) or "
               "Eliazar and Parr's learned one (the C, D, T axes).")
        .Add("alpha1_rad_per_rad",
             RFS_OPTION_FIELD(alpha1_rad_per_rad),
             {.unit = "rad/rad",
              .min = 0,
              .max = 10,
              .doc = "Rotation noise per radian turned."})
        .Add("alpha2_rad_per_m",
             RFS_OPTION_FIELD(alpha2_rad_per_m),
             {.unit = "rad/m",
              .min = 0,
              .max = 10,
              .doc = "Rotation noise per metre travelled."})
        .Add("alpha3_m_per_m",
             RFS_OPTION_FIELD(alpha3_m_per_m),
             {.unit = "m/m",
              .min = 0,
              .max = 10,
              .doc = "Translation noise per metre travelled."})
        .Add("alpha4_m_per_rad",
             RFS_OPTION_FIELD(alpha4_m_per_rad),
             {.unit = "m/rad",
              .min = 0,
              .max = 10,
              .doc = "Translation noise per radian turned."})
        .Add("min_translation_std_m",
             RFS_OPTION_FIELD(min_translation_std_m),
             {.unit = "m",
              .min = 0,
              .max = 1,
              .doc = "Floor of the translation noise per integrated scan "
                     "(slip the odometry does not report)."})
        .Add("min_rotation_std_rad",
             RFS_OPTION_FIELD(min_rotation_std_rad),
             {.unit = "rad",
              .min = 0,
              .max = 1,
              .doc = "Floor of the rotation noise per integrated scan (0.002 "
                     "rad: 0.11 deg)."})
        .Add("noise_scale",
             RFS_OPTION_FIELD(noise_scale),
             {.min = 0,
              .max = 100,
              .doc = "Multiplies every std of either model; 0 takes the "
                     "odometry as it is."});
    return s;
  }();
  return *schema;
}

Status DpSlamMotionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "DpSlamMotionOptions"));
  RFS_RETURN_IF_ERROR(FiniteAxis(c, "DpSlamMotionOptions.c"));
  RFS_RETURN_IF_ERROR(FiniteAxis(d, "DpSlamMotionOptions.d"));
  return FiniteAxis(t, "DpSlamMotionOptions.t");
}

const OptionSchema<DpSlamScanMatchOptions>& DpSlamScanMatchOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<DpSlamScanMatchOptions>();
    s->Add("start_step_m",
           RFS_OPTION_FIELD(start_step_m),
           {.unit = "m",
            .min = 0.001,
            .max = 1,
            .doc = "First translation step of the hill climb from the "
                   "odometry's prediction; larger escapes worse predictions."})
        .Add("start_step_rad",
             RFS_OPTION_FIELD(start_step_rad),
             {.unit = "rad",
              .min = 0.001,
              .max = 1,
              .doc = "First rotation step of the hill climb."})
        .Add("refinements",
             RFS_OPTION_FIELD(refinements),
             {.min = 0,
              .max = 20,
              .doc = "Times the steps are halved; more give a finer match."})
        .Add(
            "max_evaluations",
            RFS_OPTION_FIELD(max_evaluations),
            {.min = 1, .max = 100000, .doc = "Most scores one match computes."})
        .Add("match_beam_stride",
             RFS_OPTION_FIELD(match_beam_stride),
             {.min = 1,
              .max = 100,
              .doc = "The climb scores every n-th of the filter's beams (the "
                     "kernel and the weight use them all)."})
        .Add("max_correction_m",
             RFS_OPTION_FIELD(max_correction_m),
             {.unit = "m",
              .min = 0.01,
              .max = 10,
              .doc = "A match further than this from the prediction fails "
                     "(the particle falls back to the odometry proposal)."})
        .Add("max_correction_rad",
             RFS_OPTION_FIELD(max_correction_rad),
             {.unit = "rad",
              .min = 0.01,
              .max = 3.2,
              .doc = "Likewise in rotation."})
        .Add("kernel_xy_m",
             RFS_OPTION_FIELD(kernel_xy_m),
             {.unit = "m",
              .min = 0.0001,
              .max = 1,
              .doc = "Half-width in x and y of the 3 x 3 x 3 poses around the "
                     "match the proposal is fitted to (GMapping: 0.01 m)."})
        .Add("kernel_theta_rad",
             RFS_OPTION_FIELD(kernel_theta_rad),
             {.unit = "rad",
              .min = 0.0001,
              .max = 1,
              .doc = "Likewise in rotation (GMapping: 0.005 rad)."})
        .Add("min_std_m",
             RFS_OPTION_FIELD(min_std_m),
             {.unit = "m",
              .min = 0,
              .max = 1,
              .doc = "Floor of the proposal's translation std."})
        .Add("min_std_rad",
             RFS_OPTION_FIELD(min_std_rad),
             {.unit = "rad",
              .min = 0,
              .max = 1,
              .doc = "Floor of the proposal's rotation std."});
    return s;
  }();
  return *schema;
}

Status DpSlamScanMatchOptions::Validate() const {
  return Schema().Validate(*this, "DpSlamScanMatchOptions");
}

namespace {

// The filter's size and its sampling.
void AddSampling(OptionSchema<DpSlamOptions>& s) {
  s.AddEnum("proposal",
            RFS_OPTION_FIELD(proposal),
            EnumNames({DpSlamProposal::kOdometry, DpSlamProposal::kScanMatch},
                      DpSlamProposalName),
            "How each particle's samples are drawn: through the motion model "
            "(DP-SLAM's), or around a scan match against the particle's own "
            "map (Grisetti et al. 2007's improved proposal; fewer particles "
            "hold large loops, each costs a match).")
      .AddEnum(
          "resampling",
          RFS_OPTION_FIELD(resampling),
          EnumNames({DpSlamResampling::kEveryStep, DpSlamResampling::kAdaptive},
                    DpSlamResamplingName),
          "every-step: DP-SLAM's, particles x samples_per_particle "
          "samples a step; adaptive: one sample a particle, weights "
          "carried, resampled only when the effective sample size falls "
          "below resample_threshold x particles (GMapping's).")
      .Add("resample_threshold",
           RFS_OPTION_FIELD(resample_threshold),
           {.min = 0.01,
            .max = 1,
            .doc = "Adaptive resampling's share of the particles (0.5); "
                   "raising it resamples more often."})
      .Add("likelihood_exponent",
           RFS_OPTION_FIELD(likelihood_exponent),
           {.min = 0.001,
            .max = 1,
            .doc = "Power of each step's scan likelihood in the weights "
                   "(1); lowering it evens the weights: fewer resamplings, "
                   "more hypotheses kept through a loop."})
      .Add("particles",
           RFS_OPTION_FIELD(particles),
           {.min = 1,
            .max = 10000,
            .doc = "Distinct particles kept per step (DP-SLAM's "
                   "PARTICLE_NUMBER, 50); time grows about linearly with it."})
      .Add("samples_per_particle",
           RFS_OPTION_FIELD(samples_per_particle),
           {.min = 1,
            .max = 1000,
            .doc = "Proposal samples per particle (the release: 10)."})
      .Add("survivor_draws_per_particle",
           RFS_OPTION_FIELD(survivor_draws_per_particle),
           {.min = 1,
            .max = 1000,
            .doc = "Resampling draws per particle that may found a particle "
                   "(the release: samples_per_particle); fewer keep fewer "
                   "long shots."})
      .Add("culling_passes",
           RFS_OPTION_FIELD(culling_passes),
           {.min = 1,
            .max = 64,
            .doc = "Interleaved beam subsets each scoring runs in, culling "
                   "after each (the release's PASSES: 9)."})
      .Add("culling_log_threshold",
           RFS_OPTION_FIELD(culling_log_threshold),
           {.min = 0.1,
            .max = 100,
            .doc = "Samples this far (log-likelihood) below the best after a "
                   "scoring pass are dropped (the release: 13); lower is "
                   "faster and riskier."});
}

// The map and the sensor model.
void AddMapAndSensor(OptionSchema<DpSlamOptions>& s) {
  s.Add("cell_size_m",
        RFS_OPTION_FIELD(cell_size_m),
        {.unit = "m",
         .min = 0.005,
         .max = 1,
         .doc = "Grid cell size (the release: 1/35 m)."})
      .Add("max_range_m",
           RFS_OPTION_FIELD(max_range_m),
           {.unit = "m",
            .min = 0.1,
            .max = 200,
            .doc = "Returns at or beyond this (or the scan's own maximum) are "
                   "'no return': they clear space without a stop."})
      .Add("min_range_m",
           RFS_OPTION_FIELD(min_range_m),
           {.unit = "m",
            .min = 0,
            .max = 200,
            .doc = "Nearer returns are ignored (the robot's own body)."})
      .Add("margin_beams",
           RFS_OPTION_FIELD(margin_beams),
           {.min = 0,
            .max = 10000,
            .doc = "Beams this many from either end of a scan are ignored."})
      .Add("beam_stride",
           RFS_OPTION_FIELD(beam_stride),
           {.min = 1,
            .max = 100,
            .doc = "Every n-th beam is used (a 320-column horizon scan at 4: "
                   "80 beams)."})
      .Add("min_beam_spacing_deg",
           RFS_OPTION_FIELD(min_beam_spacing_rad),
           {.unit = "deg",
            .min = 0,
            .max = 45,
            .doc = "Beams closer in bearing than this to the last one used "
                   "are skipped (0: every beam_stride-th is used).",
            .to_option = kDegPerRad,
            .from_option = kRadPerDeg})
      .Add("sweep_time_s_per_rad",
           RFS_OPTION_FIELD(sweep_time_s_per_rad),
           {.unit = "s/rad",
            .min = 0,
            .max = 0.5,
            .doc = "A sweeping scanner's time per radian, to move each return "
                   "to the scan's time stamp (0: the scan is instantaneous)."})
      .Add("range_std_m",
           RFS_OPTION_FIELD(range_std_m),
           {.unit = "m",
            .min = 0.001,
            .max = 10,
            .doc = "Range error std of the laser likelihood (0.05 m for a "
                   "Kinect horizon scan; the release's SICK model: 0.13 m)."})
      .Add("min_beam_likelihood",
           RFS_OPTION_FIELD(min_beam_likelihood),
           {.min = 0.001,
            .max = 0.99,
            .doc = "No beam counts as less likely than this, so one bad beam "
                   "cannot veto a pose (the release: 0.316)."})
      .Add("trace_past_range_m",
           RFS_OPTION_FIELD(trace_past_range_m),
           {.unit = "m",
            .min = 0.01,
            .max = 10,
            .doc = "A beam's full trace continues this far past its range."})
      .Add("quick_before_m",
           RFS_OPTION_FIELD(quick_before_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "The quick culling scores a beam from this far before its "
                   "range..."})
      .Add("quick_after_m",
           RFS_OPTION_FIELD(quick_after_m),
           {.unit = "m",
            .min = 0.001,
            .max = 10,
            .doc = "...to this far past it."})
      .Add("prior_stops_per_m",
           RFS_OPTION_FIELD(prior_stops_per_m),
           {.unit = "1/m",
            .min = 0,
            .max = 100,
            .doc = "Stops per metre of ray an unobserved cell is taken to "
                   "hold (L_PRIOR: 1/8)."})
      .Add("prior_distance_m",
           RFS_OPTION_FIELD(prior_distance_m),
           {.unit = "m",
            .min = 0.001,
            .max = 10,
            .doc = "Ray a first observation starts from, so one hit does not "
                   "make a cell opaque (4 cells)."});
}

// Which scans are integrated, and the blind stretches between them.
void AddIntegration(OptionSchema<DpSlamOptions>& s) {
  s.Add("min_travel_m",
        RFS_OPTION_FIELD(min_travel_m),
        {.unit = "m",
         .min = 0,
         .max = 10,
         .doc = "A scan is integrated once the odometry moved this far..."})
      .Add("min_turn_rad",
           RFS_OPTION_FIELD(min_turn_rad),
           {.unit = "rad",
            .min = 0,
            .max = 3.2,
            .doc = "...or turned this much since the last integrated scan."})
      .Add("min_returns",
           RFS_OPTION_FIELD(min_returns),
           {.min = 0,
            .max = 10000,
            .doc = "Scans with fewer returns are not integrated (open space); "
                   "the next integrated step widens its motion noise."})
      .Add("sparse_min_returns_on_map",
           RFS_OPTION_FIELD(sparse_min_returns_on_map),
           {.min = 0,
            .max = 10000,
            .doc = "A scan with fewer than min_returns returns is still "
                   "integrated when this many of them land on walls already "
                   "mapped (the last metres of a corridor before open "
                   "space)."})
      .Add("blind_noise_growth",
           RFS_OPTION_FIELD(blind_noise_growth),
           {.min = 0,
            .max = 10,
            .doc = "Motion std growth per skipped sparse scan."})
      .Add("max_blind_noise_scale",
           RFS_OPTION_FIELD(max_blind_noise_scale),
           {.min = 1,
            .max = 100,
            .doc = "Most that growth multiplies the motion stds by."})
      .Add("blind_overlap_radius_m",
           RFS_OPTION_FIELD(blind_overlap_radius_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "A return after a blind stretch counts as seeing the old "
                   "map within this distance of a wall cell..."})
      .Add("min_overlap_returns",
           RFS_OPTION_FIELD(min_overlap_returns),
           {.min = 0,
            .max = 10000,
            .doc = "...and with fewer such returns the stretch's odometry is "
                   "taken as it is, without widened noise."})
      .Add("window_margin_m",
           RFS_OPTION_FIELD(window_margin_m),
           {.unit = "m",
            .min = 0,
            .max = 100,
            .doc = "The map cache's window reaches this far past the sensor's "
                   "range (lookups outside are slower, not wrong)."})
      .Add("max_map_extent_m",
           RFS_OPTION_FIELD(max_map_extent_m),
           {.unit = "m",
            .min = 1,
            .max = 1e6,
            .doc = "Poses or returns further from the origin are refused, "
                   "against runaway odometry."});
}

// What no single range can say.
Status CheckSpans(const DpSlamOptions& o) {
  if (o.max_range_m / o.cell_size_m > 20000) {
    return InvalidArgumentError("spans more than 20000 cells",
                                "DpSlamOptions.max_range_m");
  }
  if (o.min_range_m >= o.max_range_m) {
    return InvalidArgumentError("must be below max_range_m",
                                "DpSlamOptions.min_range_m");
  }
  if (o.blind_overlap_radius_m / o.cell_size_m > 64) {
    return InvalidArgumentError("spans more than 64 cells",
                                "DpSlamOptions.blind_overlap_radius_m");
  }
  if ((o.max_range_m + o.trace_past_range_m + o.window_margin_m) /
          o.cell_size_m >
      4096) {
    return InvalidArgumentError(
        "max_range_m + trace_past_range_m + window_margin_m spans more than "
        "4096 cells",
        "DpSlamOptions.window_margin_m");
  }
  if (o.max_map_extent_m / o.cell_size_m > 1e8) {
    return InvalidArgumentError("spans more than 1e8 cells",
                                "DpSlamOptions.max_map_extent_m");
  }
  return Status::Ok();
}

}  // namespace

const OptionSchema<DpSlamOptions>& DpSlamOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<DpSlamOptions>();
    AddSampling(*s);
    AddMapAndSensor(*s);
    AddIntegration(*s);
    s->Include("motion_noise",
               RFS_OPTION_FIELD(motion),
               DpSlamMotionOptions::Schema())
        .Include("scan_match",
                 RFS_OPTION_FIELD(scan_match),
                 DpSlamScanMatchOptions::Schema());
    return s;
  }();
  return *schema;
}

Status DpSlamOptions::Validate() const {
  RFS_RETURN_IF_ERROR(motion.Validate());
  RFS_RETURN_IF_ERROR(scan_match.Validate());
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "DpSlamOptions"));
  RFS_RETURN_IF_ERROR(CheckSpans(*this));
  if (!std::isfinite(initial_map_T_base.x()) ||
      !std::isfinite(initial_map_T_base.y()) ||
      !std::isfinite(initial_map_T_base.theta())) {
    return InvalidArgumentError("must be finite",
                                "DpSlamOptions.initial_map_T_base");
  }
  return Status::Ok();
}

}  // namespace rfs::slam
