#include "slam/variant_options.h"

#include <cstdio>
#include <utility>
#include <variant>
#include <vector>

#include "core/angle.h"

namespace rfs::slam {
namespace {

// " -1 (default): L for laser scans, D for depth horizon scans.", for an
// input_default option's doc.
std::string BySource(const OptionValue& laser, const OptionValue& depth) {
  const auto number = [](const OptionValue& v) {
    return std::holds_alternative<double>(v)
               ? std::get<double>(v)
               : static_cast<double>(std::get<int64_t>(v));
  };
  char buffer[128];
  std::snprintf(buffer,
                sizeof(buffer),
                " -1 (default): %g for laser scans, %g for depth horizon "
                "scans.",
                number(laser),
                number(depth));
  return buffer;
}

template <typename T>
void AddScanInputs(OptionSchema<T>& s, const char* motion_doc) {
  s.AddChoice("motion",
              RFS_OPTION_FIELD(input.motion),
              {"odometry+bearing", "odometry"},
              motion_doc)
      .AddChoice("scans",
                 RFS_OPTION_FIELD(input.scans),
                 {"auto", "depth", "laser"},
                 "Horizon scans from the depth frames, or an imported log's "
                 "laser scans; auto takes depth when the survey has RGB-D "
                 "frames.");
}

}  // namespace

const OptionSchema<DeadReckoningVariantOptions>& DeadReckoningOptionSchema() {
  static const auto* schema = [] {
    // The turn rate is offered with 0, "the manifest's", which the variant
    // replaces before dead reckoning.
    OptionSchema<CommandOdometryOptions> commands =
        CommandOdometryOptions::Schema();
    commands.Exclude({"turn_speed_radps"});
    auto* s = new OptionSchema<DeadReckoningVariantOptions>();
    s->AddChoice("source",
                 RFS_OPTION_FIELD(source),
                 {"auto", "commands", "odometry_pose", "wheel_encoders"},
                 "Which odometry to dead-reckon: the front encoder with the "
                 "motor commands (the paper's robot), a stream of planar "
                 "odometry poses, or two wheel encoders; auto takes the "
                 "first the survey has in that order.")
        .Add("turn_speed_radps",
             RFS_OPTION_FIELD(commands.turn_speed_radps),
             {.unit = "rad/s",
              .min = 0,
              .max = 10,
              .doc = "Commanded on-the-spot turn rate; 0 takes the "
                     "manifest's (the paper's robot: 0.46 rad/s)."})
        .Include(RFS_OPTION_FIELD(commands), commands);
    return s;
  }();
  return *schema;
}

const OptionSchema<OnlineStageOptions>& OnlineStageOptionSchema() {
  // The variant takes the turn rate and the depth range from the manifest.
  static const auto* schema = [] {
    auto* s =
        new OptionSchema<OnlineStageOptions>(OnlineStageOptions::Schema());
    s->Exclude({"odometry.turn_speed_radps",
                "horizon.min_range_m",
                "horizon.max_range_m"});
    return s;
  }();
  return *schema;
}

const OptionSchema<RgbdVariantOptions>& RgbdOptionSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RgbdVariantOptions>();
    // The variant always fuses the keyframes (model.ply).
    s->Include(RFS_OPTION_FIELD(tracking), RgbdTrackingOptions::Schema())
        .Exclude({"build_cloud"})
        .Add("odometry_fallback",
             RFS_OPTION_FIELD(odometry_fallback),
             {.doc = "A step whose vision fails takes the wheel odometry's "
                     "increment (marked odometry-fallback); off keeps the "
                     "previous pose (marked unestimated)."});
    return s;
  }();
  return *schema;
}

const OptionSchema<DpSlamVariantOptions>& DpSlamOptionSchema() {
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
        .MarkInputDefaults(laser, s->defaults(), BySource);
    return s;
  }();
  return *schema;
}

const OptionSchema<GraphVariantOptions>& GraphOptionSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<GraphVariantOptions>();
    AddScanInputs(*s,
                  "The variant whose trajectory (with its default options) "
                  "predicts each scan's pose: the online stage (default) or "
                  "dead reckoning; a laser log's is its odometry.");
    GraphVariantOptions depth;
    depth.graph = DepthSurveyGraphSlamOptions();
    s->Include(RFS_OPTION_FIELD(graph), GraphSlamOptions::Schema())
        .MarkInputDefaults(s->defaults(), depth, BySource);
    return s;
  }();
  return *schema;
}

const OptionSchema<QrVariantOptions>& QrOptionSchema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrVariantOptions>();
    s->Add("source_run",
           RFS_OPTION_FIELD(source_run),
           {.min = 0,
            .max = 9.2e18,
            .doc = "The run whose map-frame trajectory is registered (a run "
                   "of the base variant of this survey; the new run links "
                   "to it). 0 runs the base variant first, in this job, "
                   "with these options and seed."})
        .Include("qr", RFS_OPTION_FIELD(schedule), QrScheduleOptions::Schema())
        .Add("qr.upscale",
             RFS_OPTION_FIELD(upscale),
             {.doc = "Try a 2x upscaled frame when nothing decodes at native "
                     "resolution (reads codes from 4-7 m, about 10 times the "
                     "cost on such frames)."})
        .Include(
            "qr", RFS_OPTION_FIELD(detection), QrDetectionOptions::Schema())
        .Include("qr", RFS_OPTION_FIELD(pose), QrPoseOptions::Schema())
        .Include("qr",
                 RFS_OPTION_FIELD(registration),
                 QrRegistrationOptions::Schema())
        .Add("qr.use_start_pose",
             RFS_OPTION_FIELD(use_start_pose),
             {.doc = "Hold the run's first pose at the manifest's start_pose "
                     "(where the robot left, with its stated std) beside the "
                     "codes, when the bundle gives one: the stretch before "
                     "the first code is then fixed at both ends instead of "
                     "extrapolated."});
    return s;
  }();
  return *schema;
}

}  // namespace rfs::slam
