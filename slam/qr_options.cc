// The one description of the QR sightings' options (core/options.h): the
// detection, which frames are examined, and a sighting's pose. Validate()
// checks their ranges; a run spec and the API's option tables use their
// names, units and docs. The headers say why each default is what it is.

#include <string>

#include "slam/qr_detection.h"
#include "slam/qr_pose.h"

namespace rfs::slam {

const OptionSchema<QrDetectionOptions>& QrDetectionOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrDetectionOptions>();
    s->Add("try_harder",
           RFS_OPTION_FIELD(try_harder),
           {.doc = "zxing's denser scan for finder patterns (off: about half "
                   "the time, codes seen small or slanted are lost)."})
        .Add("try_rotate",
             RFS_OPTION_FIELD(try_rotate),
             {.doc = "Also scan the frame rotated."})
        .Add("exhaustive",
             RFS_OPTION_FIELD(exhaustive),
             {.doc = "Run every upscale and binariser even after a code "
                     "decoded (more codes a frame, at the cost of the "
                     "upscaled passes)."})
        .Add("merge_distance_fraction",
             RFS_OPTION_FIELD(merge_distance_fraction),
             {.min = 0.05,
              .max = 2,
              .doc = "Decodes of one text whose centres are nearer than this "
                     "share of their side are one code."});
    return s;
  }();
  return *schema;
}

Status QrDetectionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "QrDetectionOptions"));
  if (binarizers.empty()) {
    return InvalidArgumentError("needs at least one binarizer",
                                "QrDetectionOptions.binarizers");
  }
  double previous = 1.0;
  for (size_t i = 0; i < upscale_factors.size(); ++i) {
    const double f = upscale_factors[i];
    if (!(f > previous) || f > 8) {
      return InvalidArgumentError(
          "must increase, above 1 and at most 8 (found " + std::to_string(f) +
              ")",
          "QrDetectionOptions.upscale_factors[" + std::to_string(i) + "]");
    }
    previous = f;
  }
  return Status::Ok();
}

const OptionSchema<QrScheduleOptions>& QrScheduleOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrScheduleOptions>();
    s->Add("every_k_frames",
           RFS_OPTION_FIELD(every_k_frames),
           {.min = 1,
            .max = 1000,
            .doc = "Frames examined for codes: every k-th, plus the dense "
                   "passes around sightings. Raising it saves detection "
                   "time and risks missing short passes (5 at 5 Hz: one "
                   "frame a second)."})
        .Add("dense_radius_frames",
             RFS_OPTION_FIELD(dense_radius_frames),
             {.min = 0,
              .max = 100,
              .doc = "Every frame within this many of a frame with a "
                     "sighting or a candidate is examined too (0: only the "
                     "sparse frames)."});
    return s;
  }();
  return *schema;
}

Status QrScheduleOptions::Validate() const {
  return Schema().Validate(*this, "QrScheduleOptions");
}

namespace {

// The depth plane fit and the PnP cross-check.
void AddPoseFit(OptionSchema<QrPoseOptions>& s) {
  s.Add("quad_shrink_fraction",
        RFS_OPTION_FIELD(quad_shrink_fraction),
        {.min = 0,
         .max = 0.8,
         .doc = "The code's outline is shrunk by this share of its size "
                "before depth pixels are taken (no wall or depth edge in "
                "the fit)."})
      .Add("min_depth_points",
           RFS_OPTION_FIELD(min_depth_points),
           {.min = 3,
            .max = 100000,
            .doc = "Fewer valid depth pixels in the code give no depth "
                   "estimate."})
      .Add("plane_inlier_m",
           RFS_OPTION_FIELD(plane_inlier_m),
           {.unit = "m",
            .min = 0,
            .max = 0.5,
            .doc = "The RANSAC plane's inlier distance at zero range..."})
      .Add("plane_inlier_per_m2",
           RFS_OPTION_FIELD(plane_inlier_per_m2),
           {.unit = "1/m",
            .min = 0,
            .max = 0.5,
            .doc = "...growing by this times the squared range (the "
                   "Kinect's error)."})
      .Add("ransac_iterations",
           RFS_OPTION_FIELD(ransac_iterations),
           {.min = 1, .max = 100000, .doc = "Planes RANSAC tries."})
      .Add("min_inlier_fraction",
           RFS_OPTION_FIELD(min_inlier_fraction),
           {.min = 0.01,
            .max = 1,
            .doc = "The plane needs this share of the points as inliers."})
      .Add("max_pnp_disagreement_m",
           RFS_OPTION_FIELD(max_pnp_disagreement_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "Depth and PnP (with the printed size) further apart mark "
                   "the sighting inconsistent..."})
      .Add("max_pnp_disagreement_rad",
           RFS_OPTION_FIELD(max_pnp_disagreement_rad),
           {.unit = "rad",
            .min = 0,
            .max = 3.2,
            .doc = "...or turned further apart than this."})
      .Add("corner_sigma_px",
           RFS_OPTION_FIELD(corner_sigma_px),
           {.unit = "px",
            .min = 0,
            .max = 100,
            .doc = "Corner noise behind the PnP distance's sigma."});
}

// The sighting's covariance.
void AddPoseNoise(OptionSchema<QrPoseOptions>& s) {
  s.Add("range_sigma_m",
        RFS_OPTION_FIELD(range_sigma_m),
        {.unit = "m",
         .min = 0.0001,
         .max = 10,
         .doc = "Sigma along the ray at zero range; raising the sigmas "
                "trusts sightings less against the run's own motion..."})
      .Add("range_sigma_per_m2",
           RFS_OPTION_FIELD(range_sigma_per_m2),
           {.unit = "1/m",
            .min = 0,
            .max = 10,
            .doc = "...growing by this times the squared range."})
      .Add("lateral_sigma_m",
           RFS_OPTION_FIELD(lateral_sigma_m),
           {.unit = "m",
            .min = 0.0001,
            .max = 10,
            .doc = "Sigma across the ray at zero range..."})
      .Add("lateral_sigma_per_m",
           RFS_OPTION_FIELD(lateral_sigma_per_m),
           {.unit = "m/m",
            .min = 0,
            .max = 10,
            .doc = "...growing by this per metre of range."})
      .Add("heading_sigma_rad",
           RFS_OPTION_FIELD(heading_sigma_rad),
           {.unit = "rad",
            .min = 0.0001,
            .max = 3.2,
            .doc = "Heading sigma at zero range..."})
      .Add("heading_sigma_per_m",
           RFS_OPTION_FIELD(heading_sigma_per_m),
           {.unit = "rad/m",
            .min = 0,
            .max = 10,
            .doc = "...growing by this per metre of range."})
      .Add("obliquity_gain",
           RFS_OPTION_FIELD(obliquity_gain),
           {.min = 0,
            .max = 100,
            .doc = "Every sigma grows by this times the tangent of the angle "
                   "the code is seen at."})
      .Add("landmark_sigma_m",
           RFS_OPTION_FIELD(landmark_sigma_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "How far the poster may hang from where its text says..."})
      .Add("landmark_sigma_rad",
           RFS_OPTION_FIELD(landmark_sigma_rad),
           {.unit = "rad",
            .min = 0,
            .max = 3.2,
            .doc = "...and how far it may be turned."});
}

}  // namespace

const OptionSchema<QrPoseOptions>& QrPoseOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<QrPoseOptions>();
    AddPoseFit(*s);
    AddPoseNoise(*s);
    return s;
  }();
  return *schema;
}

Status QrPoseOptions::Validate() const {
  return Schema().Validate(*this, "QrPoseOptions");
}

}  // namespace rfs::slam
