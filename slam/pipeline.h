#ifndef RFS_SLAM_PIPELINE_H_
#define RFS_SLAM_PIPELINE_H_

#include <cstdint>
#include <span>
#include <string_view>

#include "core/status.h"
#include "slam/online_stage.h"

namespace rfs::slam {

// The SLAM variants a run can name (ARCHITECTURE.md section 7, the paper's
// Fig. 3). Later issues add rgbd, dpslam and the +qr variants here.
enum class PipelineVariant {
  kOdometry,         // "odometry": dead reckoning, encoder + command timing.
  kOdometryBearing,  // "odometry+bearing": the online stage.
};

struct PipelineVariantInfo {
  PipelineVariant variant;
  std::string_view name;
  std::string_view description;
  bool needs_frames;  // Whether RunPipeline calls the frame loader.
};

// Every variant, in a fixed order.
std::span<const PipelineVariantInfo> PipelineVariants();
std::string_view PipelineVariantName(PipelineVariant variant);
// InvalidArgument listing the known names for anything else.
StatusOr<PipelineVariant> ParsePipelineVariant(std::string_view name);

// A run's full description: the variant, the seed and every stage's options.
// The job runner fills it from the run's JSON (whose keys follow the field
// names below: "online.tinyslam.cell_size_m"), validates it, stores the
// effective spec with the run and calls RunPipeline; the same spec, survey
// and seed give the same trajectory. Defaults are the papers' (see each
// options struct and docs/algorithms.md, which also lists the valid ranges).
struct PipelineSpec {
  PipelineVariant variant = PipelineVariant::kOdometryBearing;
  // Seeds every randomised stage (tinySLAM's Monte-Carlo search): it
  // replaces the stages' own seed fields (online.tinyslam.seed).
  uint64_t seed = 0xdead;
  OnlineStageOptions online;

  // The options as the run uses them: `online` with the seed applied.
  OnlineStageOptions EffectiveOnlineOptions() const;

  // InvalidArgument with the context of the bad part ("online.tinyslam")
  // and a message naming the field ("TinySlamOptions.cell_size_m must be
  // ...").
  Status Validate() const;
};

// Runs the spec's variant. `load_frame` may be empty for variants that do
// not need frames. Errors: as Validate, RunDeadReckoning and
// RunOdometryBearing.
StatusOr<OnlineTrajectory> RunPipeline(const PipelineSpec& spec,
                                       const OnlineSurvey& survey,
                                       const FrameLoader& load_frame,
                                       const RunHooks& hooks = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_PIPELINE_H_
