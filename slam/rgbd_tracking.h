#ifndef RFS_SLAM_RGBD_TRACKING_H_
#define RFS_SLAM_RGBD_TRACKING_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/image.h"
#include "core/options.h"
#include "core/progress.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "slam/evaluation.h"
#include "slam/point_cloud_map.h"
#include "slam/rgbd_frame.h"
#include "slam/rgbd_odometry.h"

namespace rfs::slam {

// RGB-D tracking over a survey (the `rgbd` variant; paper section III-C,
// Henry et al. 2010): each frame's motion is estimated against the current
// keyframe (EstimateMotion), a new keyframe is taken when the camera has
// moved or turned far enough or the overlap has shrunk, and a step whose
// vision fails falls back, explicitly marked, to another motion source
// (the wheel odometry). Frames are prepared (decoded by the loader,
// registered, features and ICP cloud) on worker threads ahead of the
// matching, which runs in order on the calling thread.

// One frame as the loader gives it: decoded images (slam::DecodeRgb and
// DecodeDepth decode a bundle's bytes) and the frame's time.
struct RgbdTrackingInput {
  Time t;
  RgbImage rgb;
  DepthImage depth;
};

// Loads frame `index` (0 .. frame_count - 1). Called once per index, from
// the worker threads (up to `threads` calls at once, for different
// indices, roughly in increasing order): it must be thread-safe. An error
// stops the run with that error.
using RgbdFrameLoader =
    std::function<StatusOr<RgbdTrackingInput>(size_t index)>;

// The camera's motion from frame `from` to frame `to` according to another
// source (wheel odometry through base_T_camera): camera_from_T_camera_to,
// or nullopt when that source has nothing for the interval. Called on the
// calling thread only.
using MotionFallback =
    std::function<std::optional<Rigid3d>(size_t from, size_t to)>;

struct KeyframeOptions {
  // A frame becomes the next keyframe when its motion from the current
  // keyframe exceeds either of these, or when its estimate's overlap falls
  // below min_overlap (RANSAC inliers over the keyframe's features; ICP
  // overlap for ICP-only estimates). Larger keyframe spacing means less
  // drift per metre (fewer chained estimates) but weaker overlap.
  double max_translation_m = 0.15;
  double max_rotation_rad = 10 * std::numbers::pi / 180;
  double min_overlap = 0.25;

  // The options a run spec sets, with their ranges (rgbd_options.cc).
  static const OptionSchema<KeyframeOptions>& Schema();
  Status Validate() const;
};

struct RgbdTrackingOptions {
  RgbdRegistrationOptions registration;
  FeatureOptions features;
  MotionOptions motion;
  KeyframeOptions keyframes;
  // When a frame fails against the keyframe, try the previous frame before
  // falling back (recovers when the keyframe went stale, at the cost of a
  // second estimate and the previous frame's normals).
  bool retry_previous_frame = true;
  // Threads that prepare frames (load, register, features, ICP cloud); the
  // motion estimation runs on the calling thread meanwhile. 1 prepares on
  // the calling thread (no workers). The result does not depend on it.
  int threads = 2;
  // Frames prepared ahead of the one being matched; 0 chooses 2 * threads.
  // Bounds the memory held by the pipeline (about 3 MB per 640x480 frame).
  int lookahead_frames = 0;
  // Seeds RANSAC (each step mixes in its frame indices).
  uint64_t seed = 1;
  // Fuse the keyframes into a coloured voxel-grid model.
  bool build_cloud = false;
  PointCloudMapOptions cloud;

  // Every option but the seed, with their ranges (rgbd_options.cc): the
  // registration's and the motion's at the top ("max_depth_m",
  // "icp.method"), the others under "features.", "keyframes.", "cloud.".
  static const OptionSchema<RgbdTrackingOptions>& Schema();
  // InvalidArgument naming the field ("RgbdTrackingOptions.threads",
  // "IcpOptions.feature_weight").
  Status Validate() const;
};

// Where a frame's pose came from.
enum class PoseSource {
  kFirstFrame,     // The map frame: the first camera pose.
  kKeyframe,       // Vision against the keyframe.
  kPreviousFrame,  // Vision against the previous frame (after a failure
                   // against the keyframe).
  kFallback,       // Vision failed; the fallback's motion.
  kUnestimated,    // Vision failed and the fallback had nothing: the pose
                   // is the previous one, and is not an estimate.
};
std::string_view PoseSourceName(PoseSource source);

struct RgbdTrackingStep {
  size_t index = 0;
  Time t;
  Rigid3d map_T_camera;
  PoseSource source = PoseSource::kFirstFrame;
  bool keyframe = false;       // This frame became a keyframe.
  size_t reference_index = 0;  // The keyframe it was matched against.
  // Against the keyframe (absent for the first frame), and, when that
  // failed and the retry ran, against the previous frame.
  std::optional<MotionEstimate> estimate;
  std::optional<MotionEstimate> retry;
  // Why vision failed (kNone when it did not): the keyframe estimate's
  // reason.
  MotionFailure failure = MotionFailure::kNone;
  // Preparation, on a worker: loading (decoding), registration, features,
  // ICP cloud; then motion estimation(s) and the cloud fusion on the
  // calling thread.
  double load_ms = 0;
  double register_ms = 0;
  double features_ms = 0;
  double cloud_ms = 0;
  double motion_ms = 0;
};

struct StageTimes {
  double mean_ms = 0;
  double median_ms = 0;
  double max_ms = 0;
};

struct RgbdTrackingResult {
  std::vector<RgbdTrackingStep> steps;
  // map_T_camera of every frame, map = the first camera.
  Trajectory trajectory;
  std::vector<size_t> keyframes;
  // The fused model, when build_cloud.
  std::vector<ColoredPoint> cloud;
  double cloud_voxel_size_m = 0;
  size_t cloud_memory_bytes = 0;

  int failed_steps = 0;  // Vision failed (fallback or unestimated).
  int fallback_steps = 0;
  int unestimated_steps = 0;
  int retried_steps = 0;  // Recovered against the previous frame.
  // failed_steps by MotionFailure (indexed by its value).
  std::array<int, 8> failures_by_reason{};
  StageTimes load, registration, features, icp_cloud, motion;
  double wall_ms_per_frame = 0;
  int threads = 1;

  // "rgbd (sift, rgbd-icp): 120 frames, 9 keyframes, 2 failed (2 fallback:
  // degenerate-geometry 2); per frame load 8.1 ms, register 2.0, features
  // 52.3, cloud 3.1, motion 11.4 (median); wall 31.2 ms/frame on 2 threads".
  std::string Summary() const;
};

// Tracks frames 0 .. frame_count - 1 through the loader. A frame whose
// vision fails (against the keyframe and, with retry_previous_frame, the
// previous frame) takes the fallback's motion, or keeps the previous pose
// as kUnestimated without one; it becomes the next keyframe only if it has
// the depth and features to be matched against, so that after a blank
// stretch the frames re-anchor on the last good keyframe. `fallback` may be
// empty. Errors: InvalidArgument for bad options, calibration or
// frame_count 0, or a frame whose size does not match the calibration
// (with "frame N"); the loader's error (with "frame N"); Internal for an
// OpenCV or PCL exception; Cancelled when hooks.cancelled (asked before
// every frame) returns true. The same inputs and options give the same
// result, whatever `threads`.
StatusOr<RgbdTrackingResult> TrackRgbd(size_t frame_count,
                                       const RgbdCalibration& calibration,
                                       const RgbdFrameLoader& loader,
                                       const MotionFallback& fallback,
                                       const RgbdTrackingOptions& options,
                                       const RunHooks& hooks = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_RGBD_TRACKING_H_
