// The one description of visual rotation's options (core/options.h): the
// ranges Validate() checks, and the names, units and docs a run spec and the
// API's option tables use. The header says why each default is what it is.

#include <string>

#include "slam/visual_rotation.h"

namespace rfs::slam {
namespace {

// The corner and tracking options (Shi-Tomasi, pyramidal Lucas-Kanade).
void AddTracking(OptionSchema<VisualRotationOptions>& s) {
  s.Add("max_features",
        RFS_OPTION_FIELD(max_features),
        {.min = 10,
         .max = 5000,
         .doc = "Shi-Tomasi corners tracked between frames; more give more "
                "votes and cost tracking time linearly."})
      .Add("feature_quality",
           RFS_OPTION_FIELD(feature_quality),
           {.min = 0.0001,
            .max = 0.99,
            .doc = "Weakest corner kept, relative to the strongest; raising "
                   "it keeps fewer, crisper corners."})
      .Add("min_feature_distance_px",
           RFS_OPTION_FIELD(min_feature_distance_px),
           {.unit = "px",
            .min = 0,
            .max = 200,
            .doc = "Least spacing between corners; raising it spreads them "
                   "over the image."})
      .Add("feature_block_size_px",
           RFS_OPTION_FIELD(feature_block_size_px),
           {.unit = "px",
            .min = 3,
            .max = 31,
            .doc = "Side of the corner detector's window (odd)."})
      .Add("lk_window_px",
           RFS_OPTION_FIELD(lk_window_px),
           {.unit = "px",
            .min = 5,
            .max = 101,
            .doc = "Lucas-Kanade window side (odd); larger follows larger "
                   "motion and blur, at quadratic cost."})
      .Add("lk_pyramid_levels",
           RFS_OPTION_FIELD(lk_pyramid_levels),
           {.min = 0,
            .max = 8,
            .doc = "Pyramid levels above the image; each doubles the motion "
                   "the tracker can follow."})
      .Add("lk_max_iterations",
           RFS_OPTION_FIELD(lk_max_iterations),
           {.min = 1,
            .max = 1000,
            .doc = "Lucas-Kanade iterations per level at most."})
      .Add("lk_epsilon_px",
           RFS_OPTION_FIELD(lk_epsilon_px),
           {.unit = "px",
            .min = 0.0001,
            .max = 10,
            .doc = "Lucas-Kanade stops once a step moves less than this."})
      .Add("max_forward_backward_px",
           RFS_OPTION_FIELD(max_forward_backward_px),
           {.unit = "px",
            .min = 0,
            .max = 100,
            .doc = "Tracks that do not come back within this of their corner "
                   "are dropped (0: off; on doubles the tracking cost)."});
}

// The yaw vote and its refusals.
void AddVote(OptionSchema<VisualRotationOptions>& s) {
  s.Add("max_abs_yaw_rad",
        RFS_OPTION_FIELD(max_abs_yaw_rad),
        {.unit = "rad",
         .min = 0.01,
         .max = 1.5,
         .doc = "Largest yaw change a frame pair may show; larger votes are "
                "outliers."})
      .Add("bin_width_rad",
           RFS_OPTION_FIELD(bin_width_rad),
           {.unit = "rad",
            .min = 0.00001,
            .max = 0.1,
            .doc = "Width of the vote histogram's bins; wider tolerates more "
                   "parallax and blurs the peak."})
      .Add("window_bins",
           RFS_OPTION_FIELD(window_bins),
           {.min = 1,
            .max = 1000,
            .doc = "Adjacent bins of the winning window, whose median vote "
                   "is the yaw."})
      .Add("min_agreeing_features",
           RFS_OPTION_FIELD(min_agreeing_features),
           {.min = 1,
            .max = 5000,
            .doc = "Fewer tracks in the winning window refuse the estimate; "
                   "raising it trades coverage for reliability."})
      .Add("min_confidence",
           RFS_OPTION_FIELD(min_confidence),
           {.min = 0,
            .max = 1,
            .doc = "A smaller share of the tracks in the winning window "
                   "refuses the estimate."});
}

Status Odd(int value, const char* field) {
  if (value % 2 == 1) return Status::Ok();
  return InvalidArgumentError("must be odd, not " + std::to_string(value),
                              std::string("VisualRotationOptions.") + field);
}

}  // namespace

const OptionSchema<VisualRotationOptions>& VisualRotationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<VisualRotationOptions>();
    AddTracking(*s);
    AddVote(*s);
    return s;
  }();
  return *schema;
}

Status VisualRotationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "VisualRotationOptions"));
  // OpenCV's windows have a centre pixel.
  RFS_RETURN_IF_ERROR(Odd(feature_block_size_px, "feature_block_size_px"));
  RFS_RETURN_IF_ERROR(Odd(lk_window_px, "lk_window_px"));
  if (!(bin_width_rad < max_abs_yaw_rad)) {
    return InvalidArgumentError("must be below max_abs_yaw_rad",
                                "VisualRotationOptions.bin_width_rad");
  }
  return Status::Ok();
}

}  // namespace rfs::slam
