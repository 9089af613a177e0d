#ifndef RFS_SERVER_RUNS_RGBD_VARIANT_H_
#define RFS_SERVER_RUNS_RGBD_VARIANT_H_

#include <string_view>

#include "server/runs/run_job.h"

namespace rfs::server::runs {

// The artifact of an `rgbd` run holding its fused model: a binary PLY of
// coloured points in the map frame (rfsurvey export cloud reads it).
inline constexpr std::string_view kRgbdModelArtifact = "model.ply";

// The `rgbd` variant: RGB-D odometry against keyframes with the wheel
// odometry as the fallback of a failed step (slam::TrackRgbd). Each pose's
// source is "rgbd", "odometry-fallback" or "unestimated" (vision failed and
// there was no odometry); the summary has the per-stage timings, the share
// of failed steps and their reasons.
VariantDefinition RgbdVariant();

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_RGBD_VARIANT_H_
