#ifndef RFS_SERVER_RUNS_EXPORT_H_
#define RFS_SERVER_RUNS_EXPORT_H_

#include <string>
#include <string_view>
#include <vector>

#include "core/records.h"
#include "core/status.h"
#include "storage/run_store.h"

namespace rfs::server::runs {

enum class TrajectoryFormat { kTum, kCsv };
// "tum" or "csv"; kInvalidArgument otherwise.
StatusOr<TrajectoryFormat> ParseTrajectoryFormat(std::string_view name);

// A trajectory as text. `header` lines (without "# ") say which frame and
// which run or survey it is; TUM readers (evaluate_ate.py, ours) skip them.
//   tum: "# ..." lines, then "t x y z qx qy qz qw" with t in seconds;
//   csv: "# ..." lines, then "t_ns,x_m,y_m,z_m,qx,qy,qz,qw,source".
std::string FormatTrajectory(const std::vector<storage::RunPose>& poses,
                             TrajectoryFormat format,
                             const std::vector<std::string>& header);

std::vector<storage::RunPose> GroundTruthPoses(
    const std::vector<GroundTruthPose>& ground_truth);

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_EXPORT_H_
