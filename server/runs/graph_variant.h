#ifndef RFS_SERVER_RUNS_GRAPH_VARIANT_H_
#define RFS_SERVER_RUNS_GRAPH_VARIANT_H_

#include "server/runs/run_job.h"

namespace rfs::server::runs {

// Variant `graph`: the submap graph SLAM of slam/graph_slam.h (Cartographer's
// way) on the survey's depth horizon scans or laser scans, with another
// variant's trajectory as its motion input.
VariantDefinition GraphVariant();

}  // namespace rfs::server::runs

#endif  // RFS_SERVER_RUNS_GRAPH_VARIANT_H_
