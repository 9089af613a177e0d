#ifndef RFS_SLAM_POSE_GRAPH_GRAPH_IO_H_
#define RFS_SLAM_POSE_GRAPH_GRAPH_IO_H_

#include <string>
#include <string_view>

#include "core/status.h"
#include "slam/pose_graph/pose_graph.h"

namespace rfs::slam {

// Text formats of planar pose graphs. The library parses and formats text;
// reading and writing files (and gunzipping w10000.graph.gz) is the caller's.

enum class PoseGraphFormat {
  // g2o: `VERTEX_SE2 id x y theta`, `EDGE_SE2 i j dx dy dtheta I11 I12 I13
  // I22 I23 I33` (upper triangle, row-major, order x, y, theta), `FIX id`,
  // `EDGE_PRIOR_SE2 id x y theta I11 I12 I13 I22 I23 I33` (g2o's
  // EdgeSE2Prior: an absolute pose of one node).
  kG2o,
  // TORO / HOG-Man 2D: `VERTEX2 id x y theta` (or `VERTEX`), `EDGE2 i j dx dy
  // dtheta I_xx I_xy I_yy I_tt I_xt I_yt` (or `EDGE`): the same quantities as
  // g2o's, but the information entries in TORO's order (posegraph2.cpp
  // load: inf_ff inf_fs inf_ss inf_rr inf_fr inf_sr).
  kToro,
};
// "g2o", "toro"; InvalidArgument otherwise.
StatusOr<PoseGraphFormat> ParsePoseGraphFormat(std::string_view text);
std::string_view PoseGraphFormatName(PoseGraphFormat format);

// The format of a file by its first record: VERTEX2/EDGE2/VERTEX/EDGE lines
// are TORO, anything else g2o.
PoseGraphFormat DetectPoseGraphFormat(std::string_view text);

// Parses a pose graph. Blank lines and lines starting with '#' are skipped
// (TORO's "#SEQUENTIAL EDGES" markers). Nodes that edges name but no VERTEX
// line gives are added with has_guess false (see InitialGuessFromOdometry).
// Errors: InvalidArgument "<name>:<line>: <what>" for an unknown record
// (g2o's 3D or landmark types are refused, not skipped: a partial graph
// would optimise to a wrong answer), a missing or extra field, a field that
// is not a finite number, a duplicate vertex, and what ValidatePoseGraph
// refuses.
StatusOr<PoseGraph2d> ParseG2o(std::string_view text,
                               std::string_view name = "graph.g2o");
StatusOr<PoseGraph2d> ParseToro(std::string_view text,
                                std::string_view name = "graph.graph");
// Either, by DetectPoseGraphFormat.
StatusOr<PoseGraph2d> ParsePoseGraph(std::string_view text,
                                     std::string_view name);

// Writes nodes (VERTEX lines; FIX lines for fixed nodes in g2o), then edges,
// with the shortest decimal that reads back to the same double, so that
// parse(format(g)) == g. g2o writes priors on one node as EDGE_PRIOR_SE2; a
// prior between two nodes (a QR sighting between keyframes) has no g2o
// record and is written on the node nearer in time, its measurement carried
// through the trajectory's motion to that node (world_T_obs * n_T_obs^-1).
// TORO has no prior record: InvalidArgument when the graph has priors, as
// silently dropping them would change the problem.
StatusOr<std::string> FormatPoseGraph(const PoseGraph2d& graph,
                                      PoseGraphFormat format);

}  // namespace rfs::slam

#endif  // RFS_SLAM_POSE_GRAPH_GRAPH_IO_H_
