#include "slam/rgbd_tracking.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <utility>

#include "core/ordered_prefetch.h"

namespace rfs::slam {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start)
      .count();
}

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

uint64_t StepSeed(uint64_t seed, size_t reference, size_t current) {
  return SplitMix64(seed ^ SplitMix64(reference * 0x100000001b3ULL + current));
}

StageTimes TimesOf(std::vector<double> v) {
  StageTimes s;
  if (v.empty()) return s;
  double sum = 0;
  for (double x : v) sum += x;
  s.mean_ms = sum / static_cast<double>(v.size());
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  s.median_ms = n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  s.max_ms = v.back();
  return s;
}

// One frame made ready for matching, with what each stage cost.
struct Prepared {
  Status status;
  std::shared_ptr<OdometryFrame> frame;
  double load_ms = 0;
  double register_ms = 0;
  double features_ms = 0;
  double cloud_ms = 0;
};

Prepared Prepare(size_t index,
                 const RgbdFrameLoader& loader,
                 const RgbdRegistrar& registrar,
                 FeatureExtractor& extractor,
                 const IcpOptions& icp) {
  Prepared p;
  auto start = Clock::now();
  StatusOr<RgbdTrackingInput> input = loader(index);
  p.load_ms = MsSince(start);
  if (!input.ok()) {
    p.status = input.status();
    return p;
  }
  start = Clock::now();
  StatusOr<RgbdFrame> frame =
      registrar.Register(input->t, input->rgb, input->depth);
  p.register_ms = MsSince(start);
  if (!frame.ok()) {
    p.status = frame.status();
    return p;
  }
  start = Clock::now();
  StatusOr<FrameFeatures> features = extractor.Extract(*frame);
  p.features_ms = MsSince(start);
  if (!features.ok()) {
    p.status = features.status();
    return p;
  }
  start = Clock::now();
  StatusOr<OdometryFrame> prepared =
      OdometryFrame::Create(std::move(*frame), std::move(*features), icp);
  p.cloud_ms = MsSince(start);
  if (!prepared.ok()) {
    p.status = prepared.status();
    return p;
  }
  p.frame = std::make_shared<OdometryFrame>(std::move(*prepared));
  return p;
}

// Whether a frame can be a keyframe after a failure: enough depth and
// features to be matched against.
bool UsableAsReference(const OdometryFrame& frame,
                       const RgbdTrackingOptions& options) {
  const RgbdFrame& f = frame.frame();
  const double pixels =
      static_cast<double>(f.camera.width_px) * f.camera.height_px;
  if (f.valid_depth_pixels < options.motion.min_valid_depth_fraction * pixels)
    return false;
  return !options.motion.use_features ||
         static_cast<int>(frame.features().keypoints.size()) >=
             options.motion.ransac.min_inliers;
}

// The keyframe test's overlap for an accepted estimate.
double OverlapOf(const MotionEstimate& e) {
  if (e.source == MotionSource::kIcp) return e.icp_overlap;
  return static_cast<double>(e.ransac_inliers) /
         std::max(1, e.reference_features);
}

StatusOr<std::vector<FeatureExtractor>> CreateExtractors(
    const FeatureOptions& options, int count) {
  std::vector<FeatureExtractor> extractors;
  for (int w = 0; w < count; ++w) {
    RFS_ASSIGN_OR_RETURN(FeatureExtractor e, FeatureExtractor::Create(options));
    extractors.push_back(std::move(e));
  }
  return extractors;
}

// The frames tracking matches against: the keyframe, and the previous frame
// a failed match is retried against.
struct References {
  std::shared_ptr<OdometryFrame> keyframe, previous;
  size_t keyframe_index = 0, previous_index = 0;
  Rigid3d map_T_keyframe, map_T_previous;

  // Makes `frame` the previous frame. Only the newest frame keeps its
  // images: its normals may still be needed (as the next keyframe, or for a
  // retry against it); every older keyframe has been a reference already.
  void Advance(const std::shared_ptr<OdometryFrame>& frame,
               size_t index,
               const Rigid3d& map_T_camera) {
    if (keyframe && keyframe != frame) keyframe->ReleaseImages();
    if (previous && previous != frame) previous->ReleaseImages();
    previous = frame;
    previous_index = index;
    map_T_previous = map_T_camera;
  }
};

// Every frame's stage times, for the result's statistics.
struct StageSamples {
  std::vector<double> load_ms, register_ms, features_ms, cloud_ms, motion_ms;

  void Add(const RgbdTrackingStep& step) {
    load_ms.push_back(step.load_ms);
    register_ms.push_back(step.register_ms);
    features_ms.push_back(step.features_ms);
    cloud_ms.push_back(step.cloud_ms);
    motion_ms.push_back(step.motion_ms);
  }

  void StoreTimes(RgbdTrackingResult& result) {
    result.load = TimesOf(std::move(load_ms));
    result.registration = TimesOf(std::move(register_ms));
    result.features = TimesOf(std::move(features_ms));
    result.icp_cloud = TimesOf(std::move(cloud_ms));
    result.motion = TimesOf(std::move(motion_ms));
  }
};

RgbdTrackingStep StepOf(size_t index, const Prepared& p) {
  RgbdTrackingStep step;
  step.index = index;
  step.t = p.frame->t();
  step.load_ms = p.load_ms;
  step.register_ms = p.register_ms;
  step.features_ms = p.features_ms;
  step.cloud_ms = p.cloud_ms;
  return step;
}

// After the keyframe match failed: matches the frame against the previous
// one when that is another frame; returns whether that placed the frame.
StatusOr<bool> RetryPrevious(const OdometryFrame& frame,
                             size_t index,
                             const References& refs,
                             const std::optional<Rigid3d>& increment,
                             const RgbdTrackingOptions& options,
                             RgbdTrackingStep& step) {
  if (!options.retry_previous_frame ||
      refs.previous_index == refs.keyframe_index) {
    return false;
  }
  RFS_ASSIGN_OR_RETURN(
      MotionEstimate retry,
      EstimateMotion(*refs.previous,
                     frame,
                     options.motion,
                     increment.value_or(Rigid3d::Identity()),
                     StepSeed(options.seed, refs.previous_index, index)));
  const bool recovered = retry.ok();
  if (recovered) {
    step.map_T_camera = refs.map_T_previous * retry.reference_T_current;
    step.source = PoseSource::kPreviousFrame;
    step.reference_index = refs.previous_index;
  }
  step.retry = std::move(retry);
  return recovered;
}

// Places a frame vision could not: the fallback's increment from the
// previous frame, or the previous frame's pose without one.
void FallBack(const std::optional<Rigid3d>& increment,
              const References& refs,
              RgbdTrackingStep& step,
              RgbdTrackingResult& result) {
  ++result.failed_steps;
  ++result.failures_by_reason[static_cast<size_t>(step.failure)];
  if (increment) {
    step.map_T_camera = refs.map_T_previous * *increment;
    step.source = PoseSource::kFallback;
    ++result.fallback_steps;
  } else {
    step.map_T_camera = refs.map_T_previous;
    step.source = PoseSource::kUnestimated;
    ++result.unestimated_steps;
  }
}

// Places a frame after the first against the keyframe, else the previous
// frame, else the fallback; returns whether it becomes the next keyframe.
StatusOr<bool> TrackFrame(const OdometryFrame& frame,
                          size_t index,
                          const References& refs,
                          const MotionFallback& fallback,
                          const RgbdTrackingOptions& options,
                          RgbdTrackingStep& step,
                          RgbdTrackingResult& result) {
  step.reference_index = refs.keyframe_index;
  const std::optional<Rigid3d> increment =
      fallback ? fallback(index - 1, index) : std::nullopt;
  const Rigid3d keyframe_T_previous =
      refs.map_T_keyframe.inverse() * refs.map_T_previous;
  const Rigid3d prior =
      keyframe_T_previous * increment.value_or(Rigid3d::Identity());
  RFS_ASSIGN_OR_RETURN(
      MotionEstimate estimate,
      EstimateMotion(*refs.keyframe,
                     frame,
                     options.motion,
                     prior,
                     StepSeed(options.seed, refs.keyframe_index, index)));
  if (estimate.ok()) {
    step.map_T_camera = refs.map_T_keyframe * estimate.reference_T_current;
    step.source = PoseSource::kKeyframe;
    const Rigid3d& m = estimate.reference_T_current;
    const bool new_keyframe =
        m.translation().norm() > options.keyframes.max_translation_m ||
        m.angle_rad() > options.keyframes.max_rotation_rad ||
        OverlapOf(estimate) < options.keyframes.min_overlap;
    step.estimate = std::move(estimate);
    return new_keyframe;
  }
  step.failure = estimate.failure;
  step.estimate = std::move(estimate);
  RFS_ASSIGN_OR_RETURN(
      const bool recovered,
      RetryPrevious(frame, index, refs, increment, options, step));
  if (recovered) {
    ++result.retried_steps;
  } else {
    FallBack(increment, refs, step, result);
  }
  // Tracking resumes from this frame when it can serve as a reference; a
  // frame without depth or features (a blank wall) cannot, and the next frame
  // is matched against the old keyframe again (re-anchoring there when the
  // view comes back).
  return recovered || UsableAsReference(frame, options);
}

}  // namespace

std::string_view PoseSourceName(PoseSource source) {
  switch (source) {
    case PoseSource::kFirstFrame:
      return "first-frame";
    case PoseSource::kKeyframe:
      return "keyframe";
    case PoseSource::kPreviousFrame:
      return "previous-frame";
    case PoseSource::kFallback:
      return "fallback";
    case PoseSource::kUnestimated:
      return "unestimated";
  }
  return "unestimated";
}

std::string RgbdTrackingResult::Summary() const {
  std::string reasons;
  for (size_t r = 1; r < failures_by_reason.size(); ++r) {
    if (failures_by_reason[r] == 0) continue;
    if (!reasons.empty()) reasons += ", ";
    reasons += std::string(MotionFailureName(static_cast<MotionFailure>(r))) +
               " " + std::to_string(failures_by_reason[r]);
  }
  char buffer[640];
  std::snprintf(buffer,
                sizeof(buffer),
                "rgbd: %zu frames, %zu keyframes, %d failed (%d fallback, %d "
                "unestimated%s%s), %d recovered against the previous frame; "
                "per frame (median) load %.1f ms, register %.1f, features "
                "%.1f, cloud %.1f, motion %.1f; wall %.1f ms/frame on %d "
                "thread%s",
                steps.size(),
                keyframes.size(),
                failed_steps,
                fallback_steps,
                unestimated_steps,
                reasons.empty() ? "" : "; ",
                reasons.c_str(),
                retried_steps,
                load.median_ms,
                registration.median_ms,
                features.median_ms,
                icp_cloud.median_ms,
                motion.median_ms,
                wall_ms_per_frame,
                threads,
                threads == 1 ? "" : "s");
  return buffer;
}

StatusOr<RgbdTrackingResult> TrackRgbd(size_t frame_count,
                                       const RgbdCalibration& calibration,
                                       const RgbdFrameLoader& loader,
                                       const MotionFallback& fallback,
                                       const RgbdTrackingOptions& options,
                                       const RunHooks& hooks) {
  const auto start = Clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  if (frame_count == 0)
    return InvalidArgumentError("no frames to track", "TrackRgbd");
  if (!loader) return InvalidArgumentError("no frame loader", "TrackRgbd");
  RFS_ASSIGN_OR_RETURN(
      RgbdRegistrar registrar,
      RgbdRegistrar::Create(calibration, options.registration));
  const int workers = options.threads > 1 ? options.threads : 0;
  RFS_ASSIGN_OR_RETURN(
      std::vector<FeatureExtractor> extractors,
      CreateExtractors(options.features, std::max(workers, 1)));
  const size_t lookahead = options.lookahead_frames > 0
                               ? static_cast<size_t>(options.lookahead_frames)
                               : static_cast<size_t>(2 * std::max(workers, 1));
  std::optional<PointCloudMap> cloud;
  if (options.build_cloud) {
    RFS_ASSIGN_OR_RETURN(PointCloudMap map,
                         PointCloudMap::Create(options.cloud));
    cloud = std::move(map);
  }

  RgbdTrackingResult result;
  result.threads = options.threads;
  result.steps.reserve(frame_count);
  result.trajectory.reserve(frame_count);
  StageSamples samples;
  References refs;
  {
    // Frames are prepared on `workers` threads (each with its own feature
    // extractor) while this one tracks them in order.
    OrderedPrefetch<Prepared> pipeline(
        frame_count, workers, lookahead, [&](size_t index, int worker) {
          return Prepare(index,
                         loader,
                         registrar,
                         extractors[static_cast<size_t>(worker)],
                         options.motion.icp);
        });
    for (size_t i = 0; i < frame_count; ++i) {
      if (hooks.Cancelled()) {
        return CancelledError("RGB-D tracking cancelled at frame " +
                              std::to_string(i));
      }
      Prepared p = pipeline.Take(i);
      if (!p.status.ok())
        return p.status.WithContext("frame " + std::to_string(i));
      const auto motion_start = Clock::now();
      RgbdTrackingStep step = StepOf(i, p);
      bool new_keyframe = true;
      if (i == 0) {
        step.source = PoseSource::kFirstFrame;
      } else {
        RFS_ASSIGN_OR_RETURN(
            new_keyframe,
            TrackFrame(*p.frame, i, refs, fallback, options, step, result));
      }
      if (new_keyframe) {
        step.keyframe = true;
        result.keyframes.push_back(i);
        if (cloud) {
          RFS_RETURN_IF_ERROR(
              cloud->AddFrame(p.frame->frame(), step.map_T_camera)
                  .WithContext("frame " + std::to_string(i)));
        }
        refs.keyframe = p.frame;
        refs.keyframe_index = i;
        refs.map_T_keyframe = step.map_T_camera;
      }
      refs.Advance(p.frame, i, step.map_T_camera);
      step.motion_ms = MsSince(motion_start);
      samples.Add(step);
      result.trajectory.push_back({step.t, step.map_T_camera});
      result.steps.push_back(std::move(step));
      hooks.Report(
          static_cast<double>(i + 1) / static_cast<double>(frame_count),
          "tracking");
    }
  }
  if (cloud) {
    result.cloud = cloud->Points();
    result.cloud_voxel_size_m = cloud->voxel_size_m();
    result.cloud_memory_bytes = cloud->memory_bytes();
  }
  samples.StoreTimes(result);
  result.wall_ms_per_frame = MsSince(start) / static_cast<double>(frame_count);
  return result;
}

}  // namespace rfs::slam
