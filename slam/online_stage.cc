#include "slam/online_stage.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <span>
#include <utility>

#include "core/angle.h"
#include "slam/image_io.h"

namespace rfs::slam {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

std::string FrameContext(size_t index, Time t) {
  return "frame " + std::to_string(index) + " (t " + FormatSeconds(t) + " s)";
}

// Progress at most every 0.5 % of the frames.
class Progress {
 public:
  Progress(const RunHooks& hooks, size_t total, std::string_view stage)
      : hooks_(hooks),
        total_(std::max<size_t>(total, 1)),
        every_(std::max<size_t>(total / 200, 1)),
        stage_(stage) {}
  void Report(size_t done) {
    if (!hooks_.progress) return;
    if (done != total_ && done % every_ != 0) return;
    hooks_.progress(static_cast<double>(done) / static_cast<double>(total_),
                    stage_);
  }
  Status CheckCancelled() const {
    if (hooks_.cancelled && hooks_.cancelled()) {
      return CancelledError(std::string(stage_) + " was cancelled");
    }
    return Status::Ok();
  }

 private:
  const RunHooks& hooks_;
  size_t total_;
  size_t every_;
  std::string_view stage_;
};

Status CheckFrameOrder(const std::vector<RgbdFrameRef>& frames) {
  for (size_t i = 1; i < frames.size(); ++i) {
    if (!(frames[i].t > frames[i - 1].t)) {
      return InvalidArgumentError("frames are not in increasing time order",
                                  FrameContext(i, frames[i].t));
    }
  }
  return Status::Ok();
}

// The signed distance the dead reckoning moved the base between two of its
// poses: the chord, negative when it went backwards. Turns on the spot move
// it by nothing (their encoder distance is discarded, wheel_odometry.h).
double SignedTravel(const Rigid2d& increment) {
  const double d = increment.translation().norm();
  return increment.x() >= 0 ? d : -d;
}

OnlineTrajectory NewTrajectory(std::string_view variant) {
  OnlineTrajectory out;
  out.summary.variant = std::string(variant);
  return out;
}

void Finish(OnlineTrajectory& out) {
  OnlineSummary& s = out.summary;
  s.steps = static_cast<int64_t>(out.steps.size());
  for (size_t i = 0; i < out.steps.size(); ++i) {
    const OnlineStep& step = out.steps[i];
    switch (step.source) {
      case BearingSource::kVisual:
        ++s.visual_steps;
        break;
      case BearingSource::kTinySlam:
        ++s.tinyslam_steps;
        break;
      case BearingSource::kOdometry:
        ++s.odometry_steps;
        break;
    }
    s.total_ms += step.elapsed_ms;
    s.max_step_ms = std::max(s.max_step_ms, step.elapsed_ms);
    if (i > 0) {
      s.path_m += (step.map_T_base.translation() -
                   out.steps[i - 1].map_T_base.translation())
                      .norm();
    }
  }
}

// The odometry+bearing stage between frames: its heading sources, and what
// it keeps of the previous stepped frame: its dead-reckoning pose, its
// encoded RGB (decoded only if the next step needs visual rotation) and
// whether the visual estimator's last frame is it (then it streams on).
struct OdometryBearingState {
  const OnlineSurvey& survey;
  const OnlineStageOptions& options;
  OnlineSummary& summary;
  HorizonScanner scanner;
  VisualRotationEstimator visual;
  TinySlam tinyslam;
  Rigid2d pose;
  std::optional<Rigid2d> previous_odom;
  std::vector<uint8_t> previous_rgb;
  size_t previous_index = 0;
  std::optional<size_t> visual_last_index;
};

StatusOr<OdometryBearingState> CreateOdometryBearing(
    const OnlineSurvey& survey,
    const OnlineStageOptions& options,
    OnlineSummary& summary) {
  const OnlineSensors& sensors = survey.sensors;
  RFS_ASSIGN_OR_RETURN(
      HorizonScanner scanner,
      HorizonScanner::Create(
          sensors.depth_camera, sensors.base_T_depth(), options.horizon));
  RFS_ASSIGN_OR_RETURN(
      VisualRotationEstimator visual,
      VisualRotationEstimator::Create(sensors.rgb_camera, options.visual));
  // Horizon scans are in the base frame already: the "laser" is the base.
  RFS_ASSIGN_OR_RETURN(
      TinySlam tinyslam,
      TinySlam::Create(
          options.tinyslam, Rigid2d::Identity(), options.initial_map_T_base));
  return OdometryBearingState{.survey = survey,
                              .options = options,
                              .summary = summary,
                              .scanner = std::move(scanner),
                              .visual = std::move(visual),
                              .tinyslam = std::move(tinyslam),
                              .pose = options.initial_map_T_base};
}

std::string PreviousRgbContext(const OdometryBearingState& state) {
  return FrameContext(state.previous_index,
                      state.survey.frames[state.previous_index].t) +
         ": rgb";
}

// Near obstacles: tinySLAM's heading, searched around the odometry's
// prediction. tinySLAM keeps its whole pose for its own map; the output
// takes only the heading (its translation is the encoder's). Returns
// tinySLAM's pose.
StatusOr<Rigid2d> TinySlamBearing(OdometryBearingState& state,
                                  const Scan2d& scan,
                                  const Rigid2d& increment,
                                  const std::string& context,
                                  OnlineStep& step) {
  const TinySlam& tinyslam = state.tinyslam;
  const auto tinyslam_start = Clock::now();
  StatusOr<TinySlamStep> match =
      tinyslam.Match(scan, tinyslam.map_T_base() * increment);
  if (!match.ok()) return match.status().WithContext(context);
  state.summary.tinyslam_ms += MsSince(tinyslam_start);
  step.source = BearingSource::kTinySlam;
  step.bearing_change_rad =
      NormalizeAngle(match->map_T_base.theta() - tinyslam.map_T_base().theta());
  step.tinyslam_points = match->obstacle_points;
  step.tinyslam_start_distance = match->search.start_distance;
  step.tinyslam_distance = match->search.distance;
  return match->map_T_base;
}

// Open space: the yaw between the previous RGB image and this one.
Status VisualBearing(OdometryBearingState& state,
                     size_t index,
                     const std::vector<uint8_t>& rgb,
                     const std::string& context,
                     OnlineStep& step) {
  OnlineSummary& summary = state.summary;
  const auto decode_rgb_start = Clock::now();
  const bool streaming = state.visual_last_index &&
                         *state.visual_last_index == state.previous_index;
  std::optional<RgbImage> previous_image;
  if (!streaming) {
    StatusOr<RgbImage> decoded = DecodeRgb(state.previous_rgb);
    if (!decoded.ok()) {
      return decoded.status().WithContext(PreviousRgbContext(state));
    }
    previous_image = std::move(*decoded);
  }
  StatusOr<RgbImage> image = DecodeRgb(rgb);
  if (!image.ok()) return image.status().WithContext(context + ": rgb");
  summary.decode_ms += MsSince(decode_rgb_start);
  const auto visual_start = Clock::now();
  if (previous_image) {
    state.visual.Reset();
    StatusOr<VisualRotationResult> first =
        state.visual.AddFrame(*previous_image);
    if (!first.ok()) {
      return first.status().WithContext(PreviousRgbContext(state));
    }
  }
  StatusOr<VisualRotationResult> yaw = state.visual.AddFrame(*image);
  if (!yaw.ok()) return yaw.status().WithContext(context + ": rgb");
  state.visual_last_index = index;
  summary.visual_ms += MsSince(visual_start);
  step.visual_yaw_rad = yaw->yaw_rad;
  step.visual_confidence = yaw->confidence;
  if (yaw->yaw_rad) {
    step.source = BearingSource::kVisual;
    step.bearing_change_rad = *yaw->yaw_rad;
  } else {
    ++summary.visual_refusals;
  }
  return Status::Ok();
}

// The frame's horizon scan, from its decoded depth image.
StatusOr<HorizonScan> ScanFrame(OdometryBearingState& state,
                                const EncodedRgbdFrame& frame,
                                Time t,
                                const std::string& context) {
  const auto decode_start = Clock::now();
  StatusOr<DepthImage> depth =
      DecodeDepth(frame.depth, state.survey.sensors.depth_scale_m_per_unit);
  if (!depth.ok()) return depth.status().WithContext(context + ": depth");
  state.summary.decode_ms += MsSince(decode_start);
  const auto scan_start = Clock::now();
  StatusOr<HorizonScan> horizon = state.scanner.Convert(*depth, t);
  if (!horizon.ok()) return horizon.status().WithContext(context + ": depth");
  state.summary.scan_ms += MsSince(scan_start);
  return horizon;
}

// Steps frame `index` at its dead-reckoning pose `odom`: the encoder's
// travel, and the heading from tinySLAM near obstacles, else from visual
// rotation, else from the encoder.
StatusOr<OnlineStep> StepOdometryBearing(OdometryBearingState& state,
                                         size_t index,
                                         const Rigid2d& odom,
                                         EncodedRgbdFrame& frame,
                                         const std::string& context) {
  const OnlineStageOptions& options = state.options;
  const Time t = state.survey.frames[index].t;
  RFS_ASSIGN_OR_RETURN(const HorizonScan horizon,
                       ScanFrame(state, frame, t, context));
  const Scan2d& scan = horizon.scan;
  int near_beams = 0;
  for (const float r : scan.ranges_m) {
    if (r > 0 && r < options.open_space_range_m) ++near_beams;
  }
  OnlineStep step;
  step.t = t;
  step.near_beams = near_beams;
  Rigid2d tinyslam_pose = state.tinyslam.map_T_base();
  if (state.previous_odom) {
    const Rigid2d increment = state.previous_odom->inverse() * odom;
    step.travel_m = SignedTravel(increment);
    step.odometry_change_rad = increment.theta();
    step.bearing_change_rad = increment.theta();
    step.source = BearingSource::kOdometry;
    if (near_beams >= options.min_near_beams) {
      RFS_ASSIGN_OR_RETURN(
          tinyslam_pose,
          TinySlamBearing(state, scan, increment, context, step));
    } else {
      RFS_RETURN_IF_ERROR(
          VisualBearing(state, index, frame.rgb, context, step));
    }
    state.pose = state.pose * ArcMotion(step.travel_m, step.bearing_change_rad);
    if (step.source != BearingSource::kTinySlam) {
      // tinySLAM follows the step the other source steered, so its heading
      // stays the output's.
      tinyslam_pose = state.tinyslam.map_T_base() *
                      ArcMotion(step.travel_m, step.bearing_change_rad);
    }
  }
  step.map_T_base = state.pose;
  // Every scan goes into tinySLAM's map, whichever source steered, so that
  // the map is there when the robot comes back near obstacles.
  const auto integrate_start = Clock::now();
  RFS_RETURN_IF_ERROR(
      state.tinyslam.Integrate(scan, tinyslam_pose).WithContext(context));
  state.summary.tinyslam_ms += MsSince(integrate_start);
  state.previous_odom = odom;
  state.previous_rgb = std::move(frame.rgb);
  state.previous_index = index;
  return step;
}

}  // namespace

std::string_view BearingSourceName(BearingSource source) {
  switch (source) {
    case BearingSource::kVisual:
      return "visual";
    case BearingSource::kTinySlam:
      return "tinyslam";
    case BearingSource::kOdometry:
      return "odometry";
  }
  return "unknown";
}

Status OnlineSensors::Validate() const {
  RFS_RETURN_IF_ERROR(rgb_camera.Validate().WithContext("rgb_camera"));
  RFS_RETURN_IF_ERROR(depth_camera.Validate().WithContext("depth_camera"));
  if (!(depth_scale_m_per_unit > 0) || !std::isfinite(depth_scale_m_per_unit)) {
    return InvalidArgumentError(
        "OnlineSensors.depth_scale_m_per_unit must be positive and finite, "
        "not " +
        std::to_string(depth_scale_m_per_unit));
  }
  const auto finite = [](const Rigid3d& p) {
    return p.translation().allFinite() && p.rotation().coeffs().allFinite() &&
           std::abs(p.rotation().norm() - 1.0) < 1e-6;
  };
  if (!finite(base_T_camera) || !finite(camera_T_depth)) {
    return InvalidArgumentError(
        "OnlineSensors.base_T_camera and camera_T_depth must be finite with "
        "unit quaternions");
  }
  return Status::Ok();
}

TinySlamOptions OnlineTinySlamDefaults() {
  TinySlamOptions options;
  options.map_size_cells = 4096;
  options.cell_size_m = 0.02;
  options.origin_fraction_x = 0.5;
  options.origin_fraction_y = 0.5;
  options.map_quality = 20;
  options.no_return_range_m = 0.0;
  options.search.interpolate_map = true;
  options.search.refine_levels = 5;
  options.search.fit_iterations = 3;
  return options;
}

VisualRotationOptions OnlineVisualDefaults() {
  VisualRotationOptions options;
  options.bin_width_rad = 0.05 * std::numbers::pi / 180.0;
  return options;
}

std::string OnlineSummary::ToString() const {
  char buffer[512];
  std::snprintf(buffer,
                sizeof(buffer),
                "%s: %lld steps (tinyslam %lld, visual %lld, odometry %lld of "
                "which %lld visual refusals; %lld frames skipped), %.2f m, "
                "%.2f ms per step (decode %.2f, scan %.2f, visual %.2f, "
                "tinySLAM %.2f), max %.1f ms",
                variant.c_str(),
                static_cast<long long>(steps),
                static_cast<long long>(tinyslam_steps),
                static_cast<long long>(visual_steps),
                static_cast<long long>(odometry_steps),
                static_cast<long long>(visual_refusals),
                static_cast<long long>(skipped_frames),
                path_m,
                ms_per_step(),
                steps > 0 ? decode_ms / steps : 0.0,
                steps > 0 ? scan_ms / steps : 0.0,
                steps > 0 ? visual_ms / steps : 0.0,
                steps > 0 ? tinyslam_ms / steps : 0.0,
                max_step_ms);
  return buffer;
}

std::vector<OdometryPose> OnlineTrajectory::Poses() const {
  std::vector<OdometryPose> poses;
  poses.reserve(steps.size());
  for (const OnlineStep& s : steps) poses.push_back({s.t, s.map_T_base});
  return poses;
}

StatusOr<OnlineTrajectory> RunDeadReckoning(const OnlineSurvey& survey,
                                            const OnlineStageOptions& options,
                                            const RunHooks& hooks) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(CheckFrameOrder(survey.frames));
  const auto start = Clock::now();
  RFS_ASSIGN_OR_RETURN(
      CommandOdometryResult dead_reckoning,
      DeadReckonCommands(survey.encoder, survey.commands, options.odometry));
  const double setup_ms = MsSince(start);
  std::vector<Time> times;
  if (survey.frames.empty()) {
    for (const OdometrySample& s : survey.encoder) times.push_back(s.t);
  } else {
    for (const RgbdFrameRef& f : survey.frames) times.push_back(f.t);
  }
  OnlineTrajectory out = NewTrajectory("odometry");
  Progress progress(hooks, times.size(), "odometry");
  std::optional<Rigid2d> first_odom;
  for (size_t i = 0; i < times.size(); ++i) {
    if (i % 64 == 0) RFS_RETURN_IF_ERROR(progress.CheckCancelled());
    const auto step_start = Clock::now();
    const std::optional<Rigid2d> odom =
        InterpolatePose(dead_reckoning.poses, times[i]);
    if (!odom) {
      ++out.summary.skipped_frames;
      continue;
    }
    if (!first_odom) first_odom = odom;
    OnlineStep step;
    step.t = times[i];
    // The dead reckoning re-based so that its first step sits at the
    // initial pose.
    step.map_T_base =
        options.initial_map_T_base * first_odom->inverse() * *odom;
    if (!out.steps.empty()) {
      const Rigid2d increment =
          (out.steps.back().map_T_base.inverse() * step.map_T_base);
      step.travel_m = SignedTravel(increment);
      step.odometry_change_rad = increment.theta();
      step.bearing_change_rad = increment.theta();
    }
    step.elapsed_ms = MsSince(step_start);
    out.steps.push_back(step);
    progress.Report(i + 1);
  }
  if (out.steps.empty()) {
    return InvalidArgumentError("no frame lies inside the encoder's time span");
  }
  // The dead reckoning itself, shared by the steps.
  out.steps.front().elapsed_ms += setup_ms;
  Finish(out);
  return out;
}

StatusOr<OnlineTrajectory> RunOdometryBearing(const OnlineSurvey& survey,
                                              const FrameLoader& load_frame,
                                              const OnlineStageOptions& options,
                                              const RunHooks& hooks) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(survey.sensors.Validate().WithContext("sensors"));
  if (survey.frames.empty()) {
    return InvalidArgumentError(
        "odometry+bearing needs RGB-D frames; the survey has none");
  }
  if (!load_frame) {
    return InvalidArgumentError("odometry+bearing needs a frame loader");
  }
  RFS_RETURN_IF_ERROR(CheckFrameOrder(survey.frames));
  OnlineTrajectory out = NewTrajectory("odometry+bearing");
  const auto setup_start = Clock::now();
  RFS_ASSIGN_OR_RETURN(
      CommandOdometryResult dead_reckoning,
      DeadReckonCommands(survey.encoder, survey.commands, options.odometry));
  RFS_ASSIGN_OR_RETURN(OdometryBearingState state,
                       CreateOdometryBearing(survey, options, out.summary));
  const double setup_ms = MsSince(setup_start);

  Progress progress(hooks, survey.frames.size(), "odometry+bearing");
  for (size_t i = 0; i < survey.frames.size(); ++i) {
    RFS_RETURN_IF_ERROR(progress.CheckCancelled());
    const RgbdFrameRef& ref = survey.frames[i];
    const std::optional<Rigid2d> odom =
        InterpolatePose(dead_reckoning.poses, ref.t);
    if (!odom) {
      ++out.summary.skipped_frames;
      progress.Report(i + 1);
      continue;
    }
    const auto step_start = Clock::now();
    const std::string context = FrameContext(i, ref.t);
    StatusOr<EncodedRgbdFrame> loaded = load_frame(i, ref);
    if (!loaded.ok()) return loaded.status().WithContext(context);
    RFS_ASSIGN_OR_RETURN(
        OnlineStep step,
        StepOdometryBearing(state, i, *odom, *loaded, context));
    step.elapsed_ms = MsSince(step_start);
    out.steps.push_back(std::move(step));
    progress.Report(i + 1);
  }
  if (out.steps.empty()) {
    return InvalidArgumentError("no frame lies inside the encoder's time span");
  }
  out.steps.front().elapsed_ms += setup_ms;
  out.map = state.tinyslam.map();
  Finish(out);
  return out;
}

}  // namespace rfs::slam
