// The one description of the RGB-D odometry's and tracking's options
// (core/options.h): the ranges Validate() checks, and the names, units and
// docs a run spec and the API's option tables use. The headers
// (rgbd_frame.h, rgbd_odometry.h, point_cloud_map.h, rgbd_tracking.h) say
// why each default is what it is.

#include <numbers>

#include "slam/point_cloud_map.h"
#include "slam/rgbd_frame.h"
#include "slam/rgbd_odometry.h"
#include "slam/rgbd_tracking.h"

namespace rfs::slam {
namespace {

constexpr double kPi = std::numbers::pi;

}  // namespace

// ---------------------------------------------------------- registration

const OptionSchema<RgbdRegistrationOptions>& RgbdRegistrationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RgbdRegistrationOptions>();
    s->Add("min_depth_m",
           RFS_OPTION_FIELD(min_depth_m),
           {.unit = "m",
            .min = 0,
            .max = 10,
            .doc = "Depth nearer than this is dropped (the Kinect v1 measures "
                   "from about 0.5 m)."})
        .Add("max_depth_m",
             RFS_OPTION_FIELD(max_depth_m),
             {.unit = "m",
              .min = 0.5,
              .max = 10,
              .doc = "Depth beyond this is dropped (the Kinect's error grows "
                     "with the square of the range)."});
    return s;
  }();
  return *schema;
}

Status RgbdRegistrationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "RgbdRegistrationOptions"));
  if (!(max_depth_m > min_depth_m)) {
    return InvalidArgumentError("must be above min_depth_m",
                                "RgbdRegistrationOptions.max_depth_m");
  }
  return Status::Ok();
}

// -------------------------------------------------------------- features

namespace {

void AddSiftAndOrb(OptionSchema<FeatureOptions>& s) {
  s.Add("sift_octave_layers",
        RFS_OPTION_FIELD(sift_octave_layers),
        {.min = 1,
         .max = 10,
         .doc = "SIFT: scales per octave (Lowe: 3); more find more keypoints "
                "at a higher cost."})
      .Add("sift_contrast_threshold",
           RFS_OPTION_FIELD(sift_contrast_threshold),
           {.min = 0.001,
            .max = 0.5,
            .doc = "SIFT: keypoints of lower contrast are dropped (Lowe: "
                   "0.04); raising it drops weak keypoints on blank walls."})
      .Add("sift_edge_threshold",
           RFS_OPTION_FIELD(sift_edge_threshold),
           {.min = 1,
            .max = 100,
            .doc = "SIFT: keypoints on edges, with a principal curvature "
                   "ratio above this, are dropped (Lowe: 10); lower drops "
                   "more."})
      .Add("sift_sigma",
           RFS_OPTION_FIELD(sift_sigma),
           {.unit = "px",
            .min = 0.5,
            .max = 5,
            .doc = "SIFT: blur of the first octave (Lowe: 1.6)."})
      .Add("sift_double_image",
           RFS_OPTION_FIELD(sift_double_image),
           {.doc = "SIFT: double the image before the first octave, as Lowe "
                   "does (more fine-scale keypoints for weak texture, three "
                   "times the extraction time)."})
      .Add("orb_scale_factor",
           RFS_OPTION_FIELD(orb_scale_factor),
           {.min = 1.01,
            .max = 2,
            .doc = "ORB: scale step between pyramid levels (OpenCV: 1.2)."})
      .Add("orb_levels",
           RFS_OPTION_FIELD(orb_levels),
           {.min = 1,
            .max = 16,
            .doc = "ORB: pyramid levels (OpenCV: 8); more cover a wider "
                   "range of scales."})
      .Add("orb_fast_threshold",
           RFS_OPTION_FIELD(orb_fast_threshold),
           {.min = 1,
            .max = 255,
            .doc = "ORB: FAST corner threshold in grey levels (OpenCV: 20); "
                   "lower finds corners of weaker contrast."});
}

}  // namespace

const OptionSchema<FeatureOptions>& FeatureOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<FeatureOptions>();
    s->AddEnum(
         "type",
         RFS_OPTION_FIELD(type),
         EnumNames({FeatureType::kSift, FeatureType::kOrb}, FeatureTypeName),
         "Keypoints and descriptors: SIFT (the paper's, Henry et "
         "al.'s) or ORB (about 4x faster to extract, slightly less "
         "accurate).")
        .Add("max_features",
             RFS_OPTION_FIELD(max_features),
             {.min = 50,
              .max = 20000,
              .doc = "Keypoints kept per frame (the strongest); more costs "
                     "matching time."});
    AddSiftAndOrb(*s);
    s->Add("max_depth_spread_fraction",
           RFS_OPTION_FIELD(max_depth_spread_fraction),
           {.min = 0,
            .max = 1,
            .doc = "A keypoint is dropped when the depths around it spread "
                   "over more than this share of its own (an occluding "
                   "edge); raising it keeps more keypoints on silhouettes."});
    return s;
  }();
  return *schema;
}

Status FeatureOptions::Validate() const {
  return Schema().Validate(*this, "FeatureOptions");
}

// ---------------------------------------------------------------- RANSAC

const OptionSchema<RansacOptions>& RansacOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RansacOptions>();
    s->Add("confidence",
           RFS_OPTION_FIELD(confidence),
           {.min = 0.5,
            .max = 0.999999,
            .doc = "Probability of drawing one outlier-free sample that the "
                   "adaptive stop asks for; raising it draws more samples on "
                   "hard pairs."})
        .Add("max_iterations",
             RFS_OPTION_FIELD(max_iterations),
             {.min = 1, .max = 1000000, .doc = "Most samples drawn per pair."})
        .Add("inlier_threshold_m",
             RFS_OPTION_FIELD(inlier_threshold_m),
             {.unit = "m",
              .min = 0.0005,
              .max = 0.5,
              .doc = "A matched pair is an inlier within this distance..."})
        .Add("inlier_threshold_per_m2",
             RFS_OPTION_FIELD(inlier_threshold_per_m2),
             {.unit = "1/m",
              .min = 0,
              .max = 0.1,
              .doc = "...plus this times the square of its depth (the "
                     "Kinect's error grows with z^2); raising either accepts "
                     "noisier points and more outliers."})
        .Add("min_inliers",
             RFS_OPTION_FIELD(min_inliers),
             {.min = 3,
              .max = 10000,
              .doc = "Fewer inliers than this is a failure: too little "
                     "evidence for a motion."})
        .Add("refinement_rounds",
             RFS_OPTION_FIELD(refinement_rounds),
             {.min = 0,
              .max = 100,
              .doc = "Most refits of the transform on all inliers (it stops "
                     "when the set no longer changes)."})
        .Add("min_sample_side_m",
             RFS_OPTION_FIELD(min_sample_side_m),
             {.unit = "m",
              .min = 0,
              .max = 1,
              .doc = "A sample with a triangle side shorter than this is "
                     "redrawn: it would fix the rotation poorly."});
    return s;
  }();
  return *schema;
}

Status RansacOptions::Validate() const {
  return Schema().Validate(*this, "RansacOptions");
}

// -------------------------------------------------------------- matching

const OptionSchema<MatchingOptions>& MatchingOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<MatchingOptions>();
    s->Add("ratio",
           RFS_OPTION_FIELD(ratio),
           {.min = 0.1,
            .max = 1,
            .doc = "Lowe's ratio test: a match is kept when its distance is "
                   "below this share of the second nearest's (0.8); lower "
                   "keeps fewer, surer matches."})
        .Add("mutual",
             RFS_OPTION_FIELD(mutual),
             {.doc = "Also require the match to be the nearest in the other "
                     "direction."});
    return s;
  }();
  return *schema;
}

Status MatchingOptions::Validate() const {
  return Schema().Validate(*this, "MatchingOptions");
}

// ------------------------------------------------------------------- ICP

namespace {

// The clouds, the pairing and the iterations.
void AddIcpClouds(OptionSchema<IcpOptions>& s) {
  s.Add("pixel_stride",
        RFS_OPTION_FIELD(pixel_stride),
        {.min = 1,
         .max = 32,
         .doc = "Every n-th pixel of each row and column is lifted into the "
                "clouds; larger is faster and coarser."})
      .Add("voxel_size_m",
           RFS_OPTION_FIELD(voxel_size_m),
           {.unit = "m",
            .min = 0.001,
            .max = 1,
            .doc = "Voxel edge the moving cloud is sampled on (one point a "
                   "voxel); smaller keeps more points."})
      .Add("max_source_points",
           RFS_OPTION_FIELD(max_source_points),
           {.min = 10,
            .max = 1000000,
            .doc = "The moving cloud is thinned evenly to at most this many "
                   "points; ICP's cost is linear in it."})
      .Add("normal_step_cells",
           RFS_OPTION_FIELD(normal_step_cells),
           {.min = 1,
            .max = 50,
            .doc = "Half-span in grid cells of the tangents a reference "
                   "normal is taken from; longer averages more depth noise "
                   "and rounds edges off."})
      .Add("max_correspondence_distance_m",
           RFS_OPTION_FIELD(max_correspondence_distance_m),
           {.unit = "m",
            .min = 0.001,
            .max = 1,
            .doc = "Farthest pair of the first iteration (a coarse start "
                   "still finds pairs)..."})
      .Add("min_correspondence_distance_m",
           RFS_OPTION_FIELD(min_correspondence_distance_m),
           {.unit = "m",
            .min = 0.001,
            .max = 1,
            .doc = "...shrinking geometrically to this by the last (the end "
                   "is not pulled by outliers)."})
      .Add("max_iterations",
           RFS_OPTION_FIELD(max_iterations),
           {.min = 1, .max = 1000, .doc = "Most ICP iterations."})
      .Add("convergence_translation_m",
           RFS_OPTION_FIELD(convergence_translation_m),
           {.unit = "m",
            .min = 1e-7,
            .max = 0.01,
            .doc = "ICP stops when an update moves less than this..."})
      .Add("convergence_rotation_rad",
           RFS_OPTION_FIELD(convergence_rotation_rad),
           {.unit = "rad",
            .min = 1e-7,
            .max = 0.01,
            .doc = "...and turns less than this."})
      .Add("feature_weight",
           RFS_OPTION_FIELD(feature_weight),
           {.min = 0,
            .max = 1,
            .doc = "RGBD-ICP's alpha: weight of the keypoint term against "
                   "the dense term (low for a Kinect, whose colour and depth "
                   "are not taken at the same instant)."});
}

// The checks that decide whether ICP's result is kept.
void AddIcpChecks(OptionSchema<IcpOptions>& s) {
  s.Add("min_overlap",
        RFS_OPTION_FIELD(min_overlap),
        {.min = 0,
         .max = 1,
         .doc = "ICP is rejected when fewer of the moving points than this "
                "share are paired at the end (no overlap, or it slid "
                "away)."})
      .Add("max_normalized_rms",
           RFS_OPTION_FIELD(max_normalized_rms),
           {.min = 0.1,
            .max = 100,
            .doc = "...or when its point-to-plane RMS exceeds this many depth "
                   "noise sigmas (1: a perfect fit to the noise model)."})
      .Add("max_correction_translation_m",
           RFS_OPTION_FIELD(max_correction_translation_m),
           {.unit = "m",
            .min = 0.001,
            .max = 1,
            .doc = "ICP may move the features' estimate by at most this..."})
      .Add("max_correction_rotation_rad",
           RFS_OPTION_FIELD(max_correction_rotation_rad),
           {.unit = "rad",
            .min = 0.001,
            .max = kPi,
            .doc = "...and turn it by at most this..."})
      .Add("min_feature_agreement",
           RFS_OPTION_FIELD(min_feature_agreement),
           {.min = 0,
            .max = 1,
            .doc = "...and keep at least this share of the RANSAC inliers; "
                   "otherwise the features' estimate is kept."})
      .Add("min_constraint_ratio",
           RFS_OPTION_FIELD(min_constraint_ratio),
           {.min = 0,
            .max = 0.99,
            .doc = "Below this stability ratio (Gelfand et al.: smallest "
                   "over largest eigenvalue of the point-to-plane Hessian; "
                   "a plane gives 0) the geometry cannot fix the motion and "
                   "ICP is not trusted."});
}

}  // namespace

const OptionSchema<IcpOptions>& IcpOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<IcpOptions>();
    s->AddEnum("method",
               RFS_OPTION_FIELD(method),
               EnumNames({IcpMethod::kNone,
                          IcpMethod::kRgbdIcp,
                          IcpMethod::kPointToPlane,
                          IcpMethod::kGeneralized},
                         IcpMethodName),
               "Refinement after RANSAC: Henry's joint feature + "
               "point-to-plane RGBD-ICP, PCL's point-to-plane ICP or GICP "
               "(dense only), or none.");
    AddIcpClouds(*s);
    AddIcpChecks(*s);
    return s;
  }();
  return *schema;
}

Status IcpOptions::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "IcpOptions"));
  if (max_correspondence_distance_m < min_correspondence_distance_m) {
    return InvalidArgumentError(
        "must be at least min_correspondence_distance_m",
        "IcpOptions.max_correspondence_distance_m");
  }
  return Status::Ok();
}

// ----------------------------------------------------------------- noise

const OptionSchema<SensorNoiseModel>& SensorNoiseModel::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<SensorNoiseModel>();
    s->Add("pixel_noise_px",
           RFS_OPTION_FIELD(pixel_noise_px),
           {.unit = "px",
            .min = 0.01,
            .max = 10,
            .doc = "Keypoint localisation noise, across the ray."})
        .Add("depth_noise_floor_m",
             RFS_OPTION_FIELD(depth_noise_floor_m),
             {.unit = "m",
              .min = 1e-5,
              .max = 0.1,
              .doc = "Depth noise at zero range..."})
        .Add("depth_noise_per_m2",
             RFS_OPTION_FIELD(depth_noise_per_m2),
             {.unit = "1/m",
              .min = 0,
              .max = 0.1,
              .doc = "...plus this times the square of the depth "
                     "(Khoshelham and Elberink: 1.5 mm at 1 m, 4 cm at 5 "
                     "m); far points weigh correspondingly less."});
    return s;
  }();
  return *schema;
}

Status SensorNoiseModel::Validate() const {
  return Schema().Validate(*this, "SensorNoiseModel");
}

// ---------------------------------------------------------------- motion

namespace {

void AddPlausibility(OptionSchema<MotionOptions>& s) {
  s.Add("icp_only_min_overlap",
        RFS_OPTION_FIELD(icp_only_min_overlap),
        {.min = 0,
         .max = 1,
         .doc = "When the features fail, ICP alone is accepted only with "
                "this overlap..."})
      .Add("icp_only_max_translation_m",
           RFS_OPTION_FIELD(icp_only_max_translation_m),
           {.unit = "m",
            .min = 0.001,
            .max = 5,
            .doc = "...within this distance of the prior..."})
      .Add("icp_only_max_rotation_rad",
           RFS_OPTION_FIELD(icp_only_max_rotation_rad),
           {.unit = "rad",
            .min = 0.001,
            .max = kPi,
            .doc = "...and this rotation of it."})
      .Add("max_translation_m",
           RFS_OPTION_FIELD(max_translation_m),
           {.unit = "m",
            .min = 0.01,
            .max = 10,
            .doc = "An estimate moving the camera farther than this from its "
                   "reference frame is implausible (a failed step)..."})
      .Add("max_rotation_rad",
           RFS_OPTION_FIELD(max_rotation_rad),
           {.unit = "rad",
            .min = 0.001,
            .max = kPi,
            .doc = "...or turning it more than this."})
      .Add("min_valid_depth_fraction",
           RFS_OPTION_FIELD(min_valid_depth_fraction),
           {.min = 0,
            .max = 1,
            .doc = "Frames with a smaller share of valid depth pixels are "
                   "unusable."});
}

}  // namespace

const OptionSchema<MotionOptions>& MotionOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<MotionOptions>();
    s->Add("use_features",
           RFS_OPTION_FIELD(use_features),
           {.doc = "Match keypoints (RANSAC) before ICP; off, ICP alone "
                   "starts from the prior."});
    AddPlausibility(*s);
    s->Include("noise", RFS_OPTION_FIELD(noise), SensorNoiseModel::Schema())
        .Include(
            "matching", RFS_OPTION_FIELD(matching), MatchingOptions::Schema())
        .Include("ransac", RFS_OPTION_FIELD(ransac), RansacOptions::Schema())
        .Include("icp", RFS_OPTION_FIELD(icp), IcpOptions::Schema());
    return s;
  }();
  return *schema;
}

Status MotionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(noise.Validate());
  RFS_RETURN_IF_ERROR(matching.Validate());
  RFS_RETURN_IF_ERROR(ransac.Validate());
  RFS_RETURN_IF_ERROR(icp.Validate());
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "MotionOptions"));
  if (!use_features && icp.method == IcpMethod::kNone) {
    return InvalidArgumentError(
        "features off and ICP off leave nothing to estimate with",
        "MotionOptions.use_features");
  }
  return Status::Ok();
}

// ------------------------------------------------------------- the model

const OptionSchema<PointCloudMapOptions>& PointCloudMapOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<PointCloudMapOptions>();
    s->Add("voxel_size_m",
           RFS_OPTION_FIELD(voxel_size_m),
           {.unit = "m",
            .min = 0.005,
            .max = 1,
            .doc = "Voxel edge of the fused model (model.ply); memory grows "
                   "as its inverse square."})
        .Add("max_voxels",
             RFS_OPTION_FIELD(max_voxels),
             {.min = 1000,
              .max = 20000000,
              .doc = "Memory bound of the model: past it the grid coarsens "
                     "(voxels double) so a long survey's model stays within "
                     "it (about 64 bytes a voxel)."})
        .Add("pixel_stride",
             RFS_OPTION_FIELD(pixel_stride),
             {.min = 1,
              .max = 64,
              .doc = "Every n-th pixel of each row and column of a keyframe "
                     "is fused."})
        .Add("max_depth_m",
             RFS_OPTION_FIELD(max_depth_m),
             {.unit = "m",
              .min = 0.1,
              .max = 10,
              .doc = "Depth beyond this stays out of the model (far points "
                     "would blur near surfaces)."});
    return s;
  }();
  return *schema;
}

Status PointCloudMapOptions::Validate() const {
  return Schema().Validate(*this, "PointCloudMapOptions");
}

// -------------------------------------------------------------- tracking

const OptionSchema<KeyframeOptions>& KeyframeOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<KeyframeOptions>();
    s->Add("max_translation_m",
           RFS_OPTION_FIELD(max_translation_m),
           {.unit = "m",
            .min = 0.01,
            .max = 2,
            .doc = "A new keyframe when the camera moved this far from the "
                   "current one..."})
        .Add("max_rotation_rad",
             RFS_OPTION_FIELD(max_rotation_rad),
             {.unit = "rad",
              .min = 0.01,
              .max = 1.5,
              .doc = "... or turned this much."})
        .Add("min_overlap",
             RFS_OPTION_FIELD(min_overlap),
             {.min = 0,
              .max = 1,
              .doc = "... or the share of the keyframe's features still "
                     "matched fell below this."});
    return s;
  }();
  return *schema;
}

Status KeyframeOptions::Validate() const {
  return Schema().Validate(*this, "KeyframeOptions");
}

namespace {

void AddPipeline(OptionSchema<RgbdTrackingOptions>& s) {
  s.Add("retry_previous_frame",
        RFS_OPTION_FIELD(retry_previous_frame),
        {.doc = "A frame that fails against the keyframe is tried against "
                "the previous frame before falling back."})
      .Add("threads",
           RFS_OPTION_FIELD(threads),
           {.min = 1,
            .max = 64,
            .doc = "Threads preparing frames (decoding, features) ahead of "
                   "the matching; the result does not depend on it."})
      .Add("lookahead_frames",
           RFS_OPTION_FIELD(lookahead_frames),
           {.min = 0,
            .max = 256,
            .doc = "Frames prepared ahead of the one being matched (about 3 "
                   "MB each at 640x480); 0: twice the threads."})
      .Add("build_cloud",
           RFS_OPTION_FIELD(build_cloud),
           {.doc = "Fuse the keyframes into a coloured voxel model."});
}

}  // namespace

const OptionSchema<RgbdTrackingOptions>& RgbdTrackingOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<RgbdTrackingOptions>();
    // The motion's options are offered at the top (icp.method, not
    // motion.icp.method), as the rgbd variant always has.
    s->Include(RFS_OPTION_FIELD(registration),
               RgbdRegistrationOptions::Schema())
        .Include(
            "features", RFS_OPTION_FIELD(features), FeatureOptions::Schema())
        .Include(RFS_OPTION_FIELD(motion), MotionOptions::Schema())
        .Include("keyframes",
                 RFS_OPTION_FIELD(keyframes),
                 KeyframeOptions::Schema());
    AddPipeline(*s);
    s->Include(
        "cloud", RFS_OPTION_FIELD(cloud), PointCloudMapOptions::Schema());
    return s;
  }();
  return *schema;
}

Status RgbdTrackingOptions::Validate() const {
  RFS_RETURN_IF_ERROR(registration.Validate());
  RFS_RETURN_IF_ERROR(features.Validate());
  RFS_RETURN_IF_ERROR(motion.Validate());
  RFS_RETURN_IF_ERROR(keyframes.Validate());
  RFS_RETURN_IF_ERROR(cloud.Validate());
  return Schema().Validate(*this, "RgbdTrackingOptions");
}

}  // namespace rfs::slam
