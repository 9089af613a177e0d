// The one description of the online stage's options (core/options.h): its
// own two and its algorithms' (wheel odometry, visual rotation, the horizon
// scan, tinySLAM), each nested under its name. online_stage.h says why each
// default is what it is.

#include <cmath>

#include "slam/online_stage.h"

namespace rfs::slam {

const OptionSchema<OnlineStageOptions>& OnlineStageOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<OnlineStageOptions>();
    s->Add("open_space_range_m",
           RFS_OPTION_FIELD(open_space_range_m),
           {.unit = "m",
            .min = 0.5,
            .max = 20,
            .doc = "The paper's switch: tinySLAM when an obstacle is nearer "
                   "than this in the horizon scan, visual rotation "
                   "otherwise (5 m)."})
        .Add("min_near_beams",
             RFS_OPTION_FIELD(min_near_beams),
             {.min = 1,
              .max = 2000,
              .doc = "Beams that must see such an obstacle; more ignores a "
                     "lone return."})
        .Include("odometry",
                 RFS_OPTION_FIELD(odometry),
                 CommandOdometryOptions::Schema())
        .Include(
            "visual", RFS_OPTION_FIELD(visual), VisualRotationOptions::Schema())
        .Include(
            "horizon", RFS_OPTION_FIELD(horizon), HorizonScanOptions::Schema())
        .Include(
            "tinyslam", RFS_OPTION_FIELD(tinyslam), TinySlamOptions::Schema());
    return s;
  }();
  return *schema;
}

Status OnlineStageOptions::Validate() const {
  RFS_RETURN_IF_ERROR(odometry.Validate().WithContext("odometry"));
  RFS_RETURN_IF_ERROR(visual.Validate().WithContext("visual"));
  RFS_RETURN_IF_ERROR(horizon.Validate().WithContext("horizon"));
  RFS_RETURN_IF_ERROR(tinyslam.Validate().WithContext("tinyslam"));
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "OnlineStageOptions"));
  if (!initial_map_T_base.translation().allFinite() ||
      !std::isfinite(initial_map_T_base.theta())) {
    return InvalidArgumentError("must be finite",
                                "OnlineStageOptions.initial_map_T_base");
  }
  return Status::Ok();
}

}  // namespace rfs::slam
