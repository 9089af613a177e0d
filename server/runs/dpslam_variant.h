#ifndef RFS_SERVER_RUNS_DPSLAM_VARIANT_H_
#define RFS_SERVER_RUNS_DPSLAM_VARIANT_H_

#include "server/runs/run_job.h"

namespace rfs::server::runs {

// Variant `dpslam` (issue 8, paper section III-D): DP-SLAM on the survey's
// horizon scans (depth) or laser scans, with another variant's trajectory
// as its motion input (odometry+bearing by default).
VariantDefinition DpSlamVariant();

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_DPSLAM_VARIANT_H_
