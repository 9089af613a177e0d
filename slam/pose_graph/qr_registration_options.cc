// The one description of the QR registration's options (core/options.h):
// the ranges Validate() checks, and the names, units and docs a run spec and
// the API's option tables use. qr_registration.h says why each default is
// what it is.

#include "core/angle.h"
#include "slam/pose_graph/qr_registration.h"

namespace rfs::slam {
namespace {

// Which poses of the run become nodes, and the run's motion noise between
// them.
void AddKeyframes(OptionSchema<QrRegistrationOptions>& s) {
  s.Add("keyframe_distance_m",
        RFS_OPTION_FIELD(keyframe_distance_m),
        {.unit = "m",
         .min = 0.01,
         .max = 100,
         .doc = "A pose-graph node after this much travel (0.5 m); lower "
                "gives a finer correction and a slower solve."})
      .Add("keyframe_angle_deg",
           RFS_OPTION_FIELD(keyframe_angle_rad),
           {.unit = "deg",
            .min = 0.1,
            .max = 180,
            .doc = "A node after this much turning (10 degrees).",
            .to_option = kDegPerRad,
            .from_option = kRadPerDeg})
      .Add("keyframe_interval_s",
           RFS_OPTION_FIELD(keyframe_interval_s),
           {.unit = "s",
            .min = 0,
            .max = 3600,
            .doc = "A node at least this often, so that a sighting during a "
                   "long stop has nodes near it (0: off)."})
      .Add("translation_sigma_per_sqrt_m",
           RFS_OPTION_FIELD(translation_sigma_per_sqrt_m),
           {.unit = "m/sqrt(m)",
            .min = 1e-4,
            .max = 10,
            .doc = "The source trajectory's position noise per sqrt(metre) "
                   "travelled; raising it lets the sightings bend the run "
                   "more."})
      .Add("heading_sigma_per_sqrt_m",
           RFS_OPTION_FIELD(heading_sigma_per_sqrt_m),
           {.unit = "rad/sqrt(m)",
            .min = 1e-5,
            .max = 10,
            .doc = "Its heading noise (radians) per sqrt(metre) travelled."})
      .Add("heading_sigma_per_sqrt_rad",
           RFS_OPTION_FIELD(heading_sigma_per_sqrt_rad),
           {.unit = "rad/sqrt(rad)",
            .min = 1e-5,
            .max = 10,
            .doc = "Its heading noise (radians) per sqrt(radian) turned."})
      .Add("min_translation_sigma_m",
           RFS_OPTION_FIELD(min_translation_sigma_m),
           {.unit = "m",
            .min = 1e-5,
            .max = 1,
            .doc = "Floor of an edge's position sigma (a stop is not "
                   "infinitely certain)."})
      .Add("min_heading_sigma_rad",
           RFS_OPTION_FIELD(min_heading_sigma_rad),
           {.unit = "rad",
            .min = 1e-6,
            .max = 1,
            .doc = "Floor of an edge's heading sigma."});
}

// Which sightings are used.
void AddSightings(OptionSchema<QrRegistrationOptions>& s) {
  s.Add("max_sighting_distance_m",
        RFS_OPTION_FIELD(max_sighting_distance_m),
        {.unit = "m",
         .min = 0.5,
         .max = 20,
         .doc = "Sightings of codes farther than this are not used (their "
                "pose is too uncertain)."})
      .Add("drop_inconsistent",
           RFS_OPTION_FIELD(drop_inconsistent),
           {.doc = "Sightings whose depth and PnP disagreed are not used."})
      .Add("reject_weight_below",
           RFS_OPTION_FIELD(reject_weight_below),
           {.min = 0,
            .max = 0.99,
            .doc = "Sightings the loss weighs below this are removed and the "
                   "graph solved again (0 keeps every one)."});
}

}  // namespace

const OptionSchema<QrRegistrationOptions>& QrRegistrationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrRegistrationOptions>();
    AddKeyframes(*s);
    AddSightings(*s);
    s->Include(RFS_OPTION_FIELD(solver), PoseGraphOptions::Schema());
    return s;
  }();
  return *schema;
}

Status QrRegistrationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(solver.Validate().WithContext("solver"));
  return Schema().Validate(*this, "QrRegistrationOptions");
}

}  // namespace rfs::slam
