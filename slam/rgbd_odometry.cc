#include "slam/rgbd_odometry.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "slam/internal/pcl_backend.h"
#include "slam/internal/rgbd_motion.h"

// The RGB-D odometry's names, options' validation, frames and the motion's
// steps in order. Feature extraction and matching are in rgbd_features.cc,
// the closed form and RANSAC in rgbd_ransac.cc, the motion from the
// features in rgbd_motion_features.cc and its ICP refinement in
// rgbd_motion_icp.cc.
namespace rfs::slam {

using internal::Clock;
using internal::CovarianceOf;
using internal::Finite;
using internal::kOrbDescriptorBytes;
using internal::kSiftDescriptorFloats;
using internal::Matrix6d;
using internal::MsSince;
using internal::RadToDeg;

namespace {

Status Check(bool ok,
             const char* options,
             const char* field,
             double value,
             const char* expected) {
  if (ok) return Status::Ok();
  return InvalidArgumentError(
      std::string("must be ") + expected + ", not " + std::to_string(value),
      std::string(options) + "." + field);
}

}  // namespace

// ---------------------------------------------------------------- names

std::string_view FeatureTypeName(FeatureType type) {
  return type == FeatureType::kSift ? "sift" : "orb";
}

StatusOr<FeatureType> ParseFeatureType(std::string_view text) {
  if (text == "sift") return FeatureType::kSift;
  if (text == "orb") return FeatureType::kOrb;
  return InvalidArgumentError("unknown feature type '" + std::string(text) +
                              "' (known: sift, orb)");
}

std::string_view IcpMethodName(IcpMethod method) {
  switch (method) {
    case IcpMethod::kNone:
      return "none";
    case IcpMethod::kRgbdIcp:
      return "rgbd-icp";
    case IcpMethod::kPointToPlane:
      return "point-to-plane";
    case IcpMethod::kGeneralized:
      return "gicp";
  }
  return "none";
}

StatusOr<IcpMethod> ParseIcpMethod(std::string_view text) {
  for (IcpMethod m : {IcpMethod::kNone,
                      IcpMethod::kRgbdIcp,
                      IcpMethod::kPointToPlane,
                      IcpMethod::kGeneralized}) {
    if (text == IcpMethodName(m)) return m;
  }
  return InvalidArgumentError(
      "unknown ICP method '" + std::string(text) +
      "' (known: none, rgbd-icp, point-to-plane, gicp)");
}

std::string_view MotionFailureName(MotionFailure failure) {
  switch (failure) {
    case MotionFailure::kNone:
      return "none";
    case MotionFailure::kNoDepth:
      return "no-depth";
    case MotionFailure::kTooFewFeatures:
      return "too-few-features";
    case MotionFailure::kTooFewMatches:
      return "too-few-matches";
    case MotionFailure::kTooFewInliers:
      return "too-few-inliers";
    case MotionFailure::kDegenerateGeometry:
      return "degenerate-geometry";
    case MotionFailure::kIcpDiverged:
      return "icp-diverged";
    case MotionFailure::kImplausibleMotion:
      return "implausible-motion";
  }
  return "none";
}

std::string_view MotionSourceName(MotionSource source) {
  switch (source) {
    case MotionSource::kNone:
      return "none";
    case MotionSource::kFeaturesAndIcp:
      return "features+icp";
    case MotionSource::kFeatures:
      return "features";
    case MotionSource::kIcp:
      return "icp";
  }
  return "none";
}

std::string_view IcpOutcomeName(IcpOutcome outcome) {
  switch (outcome) {
    case IcpOutcome::kNotRun:
      return "not-run";
    case IcpOutcome::kAccepted:
      return "accepted";
    case IcpOutcome::kRejectedDegenerate:
      return "rejected-degenerate";
    case IcpOutcome::kRejectedDiverged:
      return "rejected-diverged";
  }
  return "not-run";
}

// ---------------------------------------------------------- validation

Status FeatureOptions::Validate() const {
  constexpr const char* k = "FeatureOptions";
  RFS_RETURN_IF_ERROR(Check(max_features >= 3 && max_features <= 100000,
                            k,
                            "max_features",
                            max_features,
                            "within [3, 100000]"));
  RFS_RETURN_IF_ERROR(Check(sift_octave_layers >= 1 && sift_octave_layers <= 10,
                            k,
                            "sift_octave_layers",
                            sift_octave_layers,
                            "within [1, 10]"));
  RFS_RETURN_IF_ERROR(
      Check(sift_contrast_threshold > 0 && Finite(sift_contrast_threshold),
            k,
            "sift_contrast_threshold",
            sift_contrast_threshold,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(sift_edge_threshold > 0 && Finite(sift_edge_threshold),
            k,
            "sift_edge_threshold",
            sift_edge_threshold,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(sift_sigma > 0 && Finite(sift_sigma),
                            k,
                            "sift_sigma",
                            sift_sigma,
                            "positive"));
  RFS_RETURN_IF_ERROR(Check(orb_scale_factor > 1 && orb_scale_factor <= 2,
                            k,
                            "orb_scale_factor",
                            orb_scale_factor,
                            "within (1, 2]"));
  RFS_RETURN_IF_ERROR(Check(orb_levels >= 1 && orb_levels <= 16,
                            k,
                            "orb_levels",
                            orb_levels,
                            "within [1, 16]"));
  RFS_RETURN_IF_ERROR(
      Check(orb_fast_threshold >= 1 && orb_fast_threshold <= 255,
            k,
            "orb_fast_threshold",
            orb_fast_threshold,
            "within [1, 255]"));
  RFS_RETURN_IF_ERROR(
      Check(max_depth_spread_fraction >= 0 && max_depth_spread_fraction <= 1,
            k,
            "max_depth_spread_fraction",
            max_depth_spread_fraction,
            "within [0, 1]"));
  return Status::Ok();
}

Status RansacOptions::Validate() const {
  constexpr const char* k = "RansacOptions";
  RFS_RETURN_IF_ERROR(Check(confidence > 0 && confidence < 1,
                            k,
                            "confidence",
                            confidence,
                            "within (0, 1)"));
  RFS_RETURN_IF_ERROR(Check(max_iterations >= 1 && max_iterations <= 1000000,
                            k,
                            "max_iterations",
                            max_iterations,
                            "within [1, 1e6]"));
  RFS_RETURN_IF_ERROR(
      Check(inlier_threshold_m > 0 && Finite(inlier_threshold_m),
            k,
            "inlier_threshold_m",
            inlier_threshold_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(inlier_threshold_per_m2 >= 0 && Finite(inlier_threshold_per_m2),
            k,
            "inlier_threshold_per_m2",
            inlier_threshold_per_m2,
            "non-negative"));
  RFS_RETURN_IF_ERROR(
      Check(min_inliers >= 3, k, "min_inliers", min_inliers, "at least 3"));
  RFS_RETURN_IF_ERROR(Check(refinement_rounds >= 0 && refinement_rounds <= 100,
                            k,
                            "refinement_rounds",
                            refinement_rounds,
                            "within [0, 100]"));
  RFS_RETURN_IF_ERROR(Check(min_sample_side_m >= 0 && Finite(min_sample_side_m),
                            k,
                            "min_sample_side_m",
                            min_sample_side_m,
                            "non-negative"));
  return Status::Ok();
}

Status MatchingOptions::Validate() const {
  return Check(ratio > 0 && ratio <= 1,
               "MatchingOptions",
               "ratio",
               ratio,
               "within (0, 1]");
}

Status IcpOptions::Validate() const {
  constexpr const char* k = "IcpOptions";
  RFS_RETURN_IF_ERROR(Check(pixel_stride >= 1 && pixel_stride <= 32,
                            k,
                            "pixel_stride",
                            pixel_stride,
                            "within [1, 32]"));
  RFS_RETURN_IF_ERROR(Check(voxel_size_m >= 0.001 && voxel_size_m <= 1,
                            k,
                            "voxel_size_m",
                            voxel_size_m,
                            "within [0.001, 1]"));
  RFS_RETURN_IF_ERROR(Check(max_source_points >= 10,
                            k,
                            "max_source_points",
                            max_source_points,
                            "at least 10"));
  RFS_RETURN_IF_ERROR(Check(normal_step_cells >= 1 && normal_step_cells <= 50,
                            k,
                            "normal_step_cells",
                            normal_step_cells,
                            "within [1, 50]"));
  RFS_RETURN_IF_ERROR(Check(min_correspondence_distance_m > 0 &&
                                Finite(min_correspondence_distance_m),
                            k,
                            "min_correspondence_distance_m",
                            min_correspondence_distance_m,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(max_correspondence_distance_m >= min_correspondence_distance_m &&
                Finite(max_correspondence_distance_m),
            k,
            "max_correspondence_distance_m",
            max_correspondence_distance_m,
            "finite and at least min_correspondence_distance_m"));
  RFS_RETURN_IF_ERROR(Check(max_iterations >= 1 && max_iterations <= 1000,
                            k,
                            "max_iterations",
                            max_iterations,
                            "within [1, 1000]"));
  RFS_RETURN_IF_ERROR(
      Check(convergence_translation_m > 0 && Finite(convergence_translation_m),
            k,
            "convergence_translation_m",
            convergence_translation_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(convergence_rotation_rad > 0 && Finite(convergence_rotation_rad),
            k,
            "convergence_rotation_rad",
            convergence_rotation_rad,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(feature_weight >= 0 && feature_weight <= 1,
                            k,
                            "feature_weight",
                            feature_weight,
                            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(Check(min_overlap >= 0 && min_overlap <= 1,
                            k,
                            "min_overlap",
                            min_overlap,
                            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(
      Check(max_normalized_rms > 0 && Finite(max_normalized_rms),
            k,
            "max_normalized_rms",
            max_normalized_rms,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(
      max_correction_translation_m > 0 && Finite(max_correction_translation_m),
      k,
      "max_correction_translation_m",
      max_correction_translation_m,
      "positive"));
  RFS_RETURN_IF_ERROR(Check(max_correction_rotation_rad > 0 &&
                                max_correction_rotation_rad <= std::numbers::pi,
                            k,
                            "max_correction_rotation_rad",
                            max_correction_rotation_rad,
                            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(
      Check(min_feature_agreement >= 0 && min_feature_agreement <= 1,
            k,
            "min_feature_agreement",
            min_feature_agreement,
            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(
      Check(min_constraint_ratio >= 0 && min_constraint_ratio < 1,
            k,
            "min_constraint_ratio",
            min_constraint_ratio,
            "within [0, 1)"));
  return Status::Ok();
}

Status SensorNoiseModel::Validate() const {
  constexpr const char* k = "SensorNoiseModel";
  RFS_RETURN_IF_ERROR(Check(pixel_noise_px > 0 && Finite(pixel_noise_px),
                            k,
                            "pixel_noise_px",
                            pixel_noise_px,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(depth_noise_floor_m > 0 && Finite(depth_noise_floor_m),
            k,
            "depth_noise_floor_m",
            depth_noise_floor_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(depth_noise_per_m2 >= 0 && Finite(depth_noise_per_m2),
            k,
            "depth_noise_per_m2",
            depth_noise_per_m2,
            "non-negative"));
  return Status::Ok();
}

Status MotionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(noise.Validate());
  RFS_RETURN_IF_ERROR(matching.Validate());
  RFS_RETURN_IF_ERROR(ransac.Validate());
  RFS_RETURN_IF_ERROR(icp.Validate());
  constexpr const char* k = "MotionOptions";
  RFS_RETURN_IF_ERROR(
      Check(icp_only_min_overlap >= 0 && icp_only_min_overlap <= 1,
            k,
            "icp_only_min_overlap",
            icp_only_min_overlap,
            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(Check(
      icp_only_max_translation_m > 0 && Finite(icp_only_max_translation_m),
      k,
      "icp_only_max_translation_m",
      icp_only_max_translation_m,
      "positive"));
  RFS_RETURN_IF_ERROR(Check(icp_only_max_rotation_rad > 0 &&
                                icp_only_max_rotation_rad <= std::numbers::pi,
                            k,
                            "icp_only_max_rotation_rad",
                            icp_only_max_rotation_rad,
                            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(Check(max_translation_m > 0 && Finite(max_translation_m),
                            k,
                            "max_translation_m",
                            max_translation_m,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(max_rotation_rad > 0 && max_rotation_rad <= std::numbers::pi,
            k,
            "max_rotation_rad",
            max_rotation_rad,
            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(
      Check(min_valid_depth_fraction >= 0 && min_valid_depth_fraction <= 1,
            k,
            "min_valid_depth_fraction",
            min_valid_depth_fraction,
            "within [0, 1]"));
  if (!use_features && icp.method == IcpMethod::kNone) {
    return InvalidArgumentError(
        "features off and ICP off leave nothing to estimate with",
        "MotionOptions.use_features");
  }
  return Status::Ok();
}

// --------------------------------------------------------- OdometryFrame

struct OdometryFrame::Impl {
  RgbdFrame frame;
  FrameFeatures features;
  internal::IcpCloud cloud;
  IcpOptions icp;
  PinholeCamera camera;
  int valid_depth_pixels = 0;
};

OdometryFrame::OdometryFrame(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
OdometryFrame::OdometryFrame(OdometryFrame&&) noexcept = default;
OdometryFrame& OdometryFrame::operator=(OdometryFrame&&) noexcept = default;
OdometryFrame::~OdometryFrame() = default;

const RgbdFrame& OdometryFrame::frame() const { return impl_->frame; }
const FrameFeatures& OdometryFrame::features() const { return impl_->features; }
Time OdometryFrame::t() const { return impl_->frame.t; }
int OdometryFrame::cloud_points() const {
  return static_cast<int>(impl_->cloud.points().size());
}

StatusOr<OdometryFrame> OdometryFrame::Create(RgbdFrame frame,
                                              FrameFeatures features,
                                              const IcpOptions& icp) {
  RFS_RETURN_IF_ERROR(icp.Validate());
  const size_t pixels = static_cast<size_t>(frame.camera.width_px) *
                        static_cast<size_t>(frame.camera.height_px);
  if (frame.depth_m.size() != pixels) {
    return InvalidArgumentError(
        "the frame's depth does not match its camera's size", "odometry frame");
  }
  const size_t n = features.keypoints.size();
  const bool sift = features.type == FeatureType::kSift;
  const size_t want = n * (sift ? kSiftDescriptorFloats : kOrbDescriptorBytes);
  if ((sift ? features.sift_descriptors.size()
            : features.orb_descriptors.size()) != want) {
    return InvalidArgumentError("the descriptors do not match the keypoints",
                                "odometry frame");
  }
  RFS_ASSIGN_OR_RETURN(internal::IcpCloud cloud,
                       internal::IcpCloud::FromFrame(frame, icp));
  auto impl = std::make_unique<Impl>(Impl{
      std::move(frame), std::move(features), std::move(cloud), icp, {}, 0});
  impl->camera = impl->frame.camera;
  impl->valid_depth_pixels = impl->frame.valid_depth_pixels;
  return OdometryFrame(std::move(impl));
}

Status OdometryFrame::PrepareAsReference() {
  return impl_->cloud.BuildReference(impl_->frame, impl_->icp);
}

void OdometryFrame::ReleaseImages() {
  impl_->frame.rgb = RgbImage{};
  impl_->frame.depth_m = std::vector<float>{};
}

// ---------------------------------------------------------------- motion

std::string MotionEstimate::Summary() const {
  char buffer[512];
  if (!ok()) {
    std::snprintf(buffer,
                  sizeof(buffer),
                  "failed (%s): %s; %d/%d features, %d matches, %d inliers; "
                  "%.1f ms",
                  std::string(MotionFailureName(failure)).c_str(),
                  failure_detail.c_str(),
                  reference_features,
                  current_features,
                  matches,
                  ransac_inliers,
                  elapsed_ms);
    return buffer;
  }
  std::snprintf(buffer,
                sizeof(buffer),
                "%s: t %.4f m, r %.3f deg; %d matches, %d inliers (rms %.1f "
                "mm); icp %s%s%s%s, %d it, overlap %.2f, rms %.1f mm, "
                "constraint %.3f; %.1f ms",
                std::string(MotionSourceName(source)).c_str(),
                reference_T_current.translation().norm(),
                RadToDeg(reference_T_current.angle_rad()),
                matches,
                ransac_inliers,
                feature_rms_m * 1000,
                std::string(IcpOutcomeName(icp)).c_str(),
                icp_detail.empty() ? "" : " (",
                icp_detail.c_str(),
                icp_detail.empty() ? "" : ")",
                icp_iterations,
                icp_overlap,
                icp_rms_m * 1000,
                geometric_constraint,
                elapsed_ms);
  return buffer;
}

StatusOr<MotionEstimate> EstimateMotion(OdometryFrame& reference,
                                        const OdometryFrame& current,
                                        const MotionOptions& options,
                                        const Rigid3d& prior,
                                        uint64_t seed) {
  const auto start = Clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  const OdometryFrame::Impl& ref = *reference.impl_;
  const OdometryFrame::Impl& cur = *current.impl_;
  if (ref.features.type != cur.features.type) {
    return InvalidArgumentError("the two frames have different feature types",
                                "motion estimation");
  }
  MotionEstimate est;
  est.reference_features = static_cast<int>(ref.features.keypoints.size());
  est.current_features = static_cast<int>(cur.features.keypoints.size());
  auto finish = [&](MotionFailure failure, std::string detail) {
    est.failure = failure;
    est.failure_detail = std::move(detail);
    est.source = MotionSource::kNone;
    est.elapsed_ms = MsSince(start);
    return est;
  };

  const double pixels =
      static_cast<double>(ref.camera.width_px) * ref.camera.height_px;
  const double ref_depth = ref.valid_depth_pixels / pixels;
  const double cur_depth = cur.valid_depth_pixels / pixels;
  if (ref_depth < options.min_valid_depth_fraction ||
      cur_depth < options.min_valid_depth_fraction) {
    char detail[160];
    std::snprintf(detail,
                  sizeof(detail),
                  "valid depth on %.1f %% (reference) and %.1f %% (current) "
                  "of the pixels, need %.1f %%",
                  100 * ref_depth,
                  100 * cur_depth,
                  100 * options.min_valid_depth_fraction);
    return finish(MotionFailure::kNoDepth, detail);
  }
  const IcpOptions& icp = options.icp;
  if (icp.method != IcpMethod::kNone) {
    // The reference side as the frame was built (stride, normals), for the
    // method asked for now.
    IcpOptions build = reference.impl_->icp;
    build.method = icp.method;
    RFS_RETURN_IF_ERROR(
        reference.impl_->cloud.BuildReference(reference.impl_->frame, build));
  }

  // Features: matches, RANSAC, inlier re-estimation.
  internal::FeatureMotion features;
  if (options.use_features) {
    RFS_ASSIGN_OR_RETURN(features,
                         internal::MotionFromFeatures(ref.features,
                                                      ref.camera,
                                                      cur.features,
                                                      cur.camera,
                                                      options,
                                                      seed,
                                                      est));
  }

  Rigid3d result;
  Matrix6d information = Matrix6d::Zero();
  if (icp.method != IcpMethod::kNone) {
    const auto icp_start = Clock::now();
    const std::vector<Eigen::Vector3f> source =
        cur.cloud.Sample(icp.max_source_points);
    auto refined =
        features.ok
            ? internal::RefineWithIcp(source, ref.cloud, features, options, est)
            : internal::IcpFromPrior(
                  source, ref.cloud, prior, features, options, est);
    est.icp_ms = MsSince(icp_start);
    if (!refined.ok()) return refined.status();
    if (refined->failed) return finish(refined->failure, refined->detail);
    result = refined->result;
    information = refined->information;
  } else {
    if (!features.ok) return finish(features.failure, features.detail);
    est.source = MotionSource::kFeatures;
    result = features.estimate;
    information = internal::FeatureInformation(features.pairs, result);
  }

  if (result.translation().norm() > options.max_translation_m ||
      result.angle_rad() > options.max_rotation_rad) {
    char detail[160];
    std::snprintf(detail,
                  sizeof(detail),
                  "%.3f m, %.1f deg between the frames (limits %.3f m, %.1f "
                  "deg)",
                  result.translation().norm(),
                  RadToDeg(result.angle_rad()),
                  options.max_translation_m,
                  RadToDeg(options.max_rotation_rad));
    return finish(MotionFailure::kImplausibleMotion, detail);
  }
  est.reference_T_current = result;
  est.information = information;
  est.covariance = CovarianceOf(information);
  est.elapsed_ms = MsSince(start);
  return est;
}

}  // namespace rfs::slam
