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

// The RGB-D odometry's names, frames and the motion's steps in order. The
// options' description and validation are in rgbd_options.cc, feature
// extraction and matching in rgbd_features.cc, the closed form and RANSAC in
// rgbd_ransac.cc, the motion from the features in rgbd_motion_features.cc
// and its ICP refinement in rgbd_motion_icp.cc.
namespace rfs::slam {

using internal::Clock;
using internal::CovarianceOf;
using internal::kOrbDescriptorBytes;
using internal::kSiftDescriptorFloats;
using internal::Matrix6d;
using internal::MsSince;
using internal::RadToDeg;

// ---------------------------------------------------------------- names

std::string_view FeatureTypeName(FeatureType type) {
  return type == FeatureType::kSift ? "sift" : "orb";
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
