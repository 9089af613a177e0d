#include "slam/pipeline.h"

#include <array>
#include <string>

namespace rfs::slam {
namespace {

constexpr std::array<PipelineVariantInfo, 2> kVariants = {{
    {PipelineVariant::kOdometry,
     "odometry",
     "dead reckoning: encoder translation, rotation from motor-command "
     "timing",
     false},
    {PipelineVariant::kOdometryBearing,
     "odometry+bearing",
     "encoder translation, bearing from tinySLAM on depth horizon scans near "
     "obstacles and from visual rotation in open space",
     true},
}};

}  // namespace

std::span<const PipelineVariantInfo> PipelineVariants() { return kVariants; }

std::string_view PipelineVariantName(PipelineVariant variant) {
  for (const PipelineVariantInfo& info : kVariants) {
    if (info.variant == variant) return info.name;
  }
  return "unknown";
}

StatusOr<PipelineVariant> ParsePipelineVariant(std::string_view name) {
  std::string known;
  for (const PipelineVariantInfo& info : kVariants) {
    if (info.name == name) return info.variant;
    if (!known.empty()) known += ", ";
    known += info.name;
  }
  return InvalidArgumentError(
      "unknown variant \"" + std::string(name) + "\" (known: " + known + ")",
      "variant");
}

OnlineStageOptions PipelineSpec::EffectiveOnlineOptions() const {
  OnlineStageOptions options = online;
  options.tinyslam.seed = seed;
  return options;
}

Status PipelineSpec::Validate() const {
  if (PipelineVariantName(variant) == "unknown") {
    return InvalidArgumentError("unknown variant value", "variant");
  }
  return online.Validate().WithContext("online");
}

StatusOr<OnlineTrajectory> RunPipeline(const PipelineSpec& spec,
                                       const OnlineSurvey& survey,
                                       const FrameLoader& load_frame,
                                       const RunHooks& hooks) {
  RFS_RETURN_IF_ERROR(spec.Validate());
  const OnlineStageOptions options = spec.EffectiveOnlineOptions();
  switch (spec.variant) {
    case PipelineVariant::kOdometry:
      return RunDeadReckoning(survey, options, hooks);
    case PipelineVariant::kOdometryBearing:
      return RunOdometryBearing(survey, load_frame, options, hooks);
  }
  return InvalidArgumentError("unknown variant value", "variant");
}

}  // namespace rfs::slam
