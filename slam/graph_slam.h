#ifndef RFS_SLAM_GRAPH_SLAM_H_
#define RFS_SLAM_GRAPH_SLAM_H_

#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/progress.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/occupancy_grid.h"
#include "slam/pose_graph/pose_graph.h"

namespace rfs::slam {

// Submap graph SLAM for 2D range scans, the way Cartographer works (Hess,
// Kohler, Rapp, Andor, "Real-Time Loop Closure in 2D LIDAR SLAM", ICRA 2016):
//  - local SLAM: every scan is matched against the current submap, first by
//    the real-time correlative search around the odometry's prediction
//    (Olson, "Real-time correlative scan matching", ICRA 2009), then refined
//    by Ceres against the submap's bicubically smoothed probability grid; a
//    scan that moved enough since the last one kept (the motion filter)
//    becomes a node and is inserted into the two active submaps (hits and
//    the free space of their rays, odds updates); a submap is finished after
//    2 x scans_per_submap insertions;
//  - loop closure: nodes are matched against finished submaps near their
//    current global estimate (a fixed share of the pairs, sampling_ratio,
//    spaced min_search_spacing_m apart in travel) by
//    the branch-and-bound correlative search over a large window on the
//    submap's precomputed grids, refined by Ceres; a match above min_score
//    becomes a constraint;
//  - a sparse pose graph over nodes and submaps (intra-submap constraints
//    from local SLAM, the local poses and the odometry between consecutive
//    nodes, the loop closures under a Huber loss) optimised with Ceres every
//    optimize_every_nodes nodes and at the end; loop closures the optimum
//    leaves far from their measurement are removed and the graph solved
//    again (the optimisation's verification of a match's score).
// The defaults are Cartographer's 2D defaults (trajectory_builder_2d.lua,
// pose_graph.lua) except where docs/algorithms.md says they were chosen by
// measurement on the shared logs.

struct GraphSlamLocalOptions {
  // Submap grid cell (Cartographer: 5 cm). Finer cells sharpen the match and
  // cost memory and time in every search.
  double resolution_m = 0.05;
  // Nodes inserted into a submap while it is the newest (Cartographer's
  // num_range_data: 90); it receives as many again as the older active one
  // and is then finished. Fewer keep a submap's drift small when nodes are
  // far apart (the corrected logs' scans are 0.1-0.5 m apart), more give
  // loop closure richer maps to match.
  int scans_per_submap = 20;
  // Returns nearer than min_range_m are ignored (the robot's body); at or
  // beyond max_range_m (or the scan's own maximum) a beam has no return and
  // frees space for missing_ray_m (Cartographer: 0, 30, 5 m); 0 inserts no
  // free space for such beams.
  double min_range_m = 0.0;
  double max_range_m = 30.0;
  double missing_ray_m = 5.0;
  // Returns are thinned to one per voxel_m square before insertion
  // (Cartographer's voxel_filter_size: 2.5 cm; 0 keeps every return: a
  // 180-beam scan has few enough, and on Intel all of them took the mean
  // relative error from 0.0408 to 0.0386 m, docs/algorithms.md).
  double voxel_m = 0.0;
  // Matching uses fewer points: the adaptive voxel filter grows its voxel up
  // to max_voxel_m while at least min_points remain (Cartographer: 0.5 m,
  // 200 points). More points cost time linearly.
  double match_max_voxel_m = 0.5;
  int match_min_points = 200;
  // A scan with fewer returns than this is not matched (its pose is the
  // odometry's prediction) nor inserted (open space before a depth camera).
  int min_returns = 10;
  // The motion filter (Cartographer: 0.2 m, 1 degree, 5 s): a scan becomes a
  // node after this much motion or time since the last node. Raising them
  // gives fewer nodes (faster loop closure and optimisation, coarser maps).
  // 5 degrees rather than 1: Freiburg 079's robot turns 3 degrees a scan,
  // and 1 degree made nearly every scan a node (3480 of 4791) for no gain
  // in accuracy.
  double min_travel_m = 0.2;
  double min_turn_rad = 0.0873;
  double max_interval_s = 5.0;
  // The real-time correlative search before Ceres (off: Ceres starts at the
  // prediction): a window of linear_window_m and angular_window_rad, scores
  // weighted by exp(-(|dxy| w_t + |dtheta| w_r)^2) with these weights per
  // metre and per radian (Cartographer: 0.1 m, 20 degrees, 0.1, 0.1). A
  // wider window recovers larger odometry errors at a cost linear in its
  // area times its angles.
  bool real_time_search = true;
  double search_linear_window_m = 0.1;
  double search_angular_window_rad = 0.349;
  double search_translation_weight = 0.1;
  double search_rotation_weight = 0.1;
  // The Ceres refinement's weights (Cartographer: occupied space 1,
  // translation 10, rotation 40): raising the prior weights trusts the
  // correlative match (or prediction) over the grid's fine structure.
  double occupied_space_weight = 1.0;
  double translation_weight = 5.0;
  double rotation_weight = 1.0;
  int max_iterations = 20;
  // Odds updates of the probability grids (Cartographer: 0.55, 0.49, for
  // dozens of scans a second; the shared logs' few scans a second need
  // walls to stand out after fewer: 0.7, 0.4). Raising the hit probability
  // makes a wall count after fewer hits and a moved object linger.
  double hit_probability = 0.7;
  double miss_probability = 0.4;

  // The options with their ranges (graph_slam_options.cc); max_iterations
  // is offered as match_max_iterations, beside the pose graph's own.
  static const OptionSchema<GraphSlamLocalOptions>& Schema();
  // InvalidArgument naming the field ("GraphSlamOptions.local.voxel_m").
  Status Validate() const;
};

struct GraphSlamLoopOptions {
  // Share of the (node, finished submap) pairs within max_distance_m that
  // are searched (Cartographer's sampling_ratio 0.3 and
  // max_constraint_distance 15 m). Raising either finds more closures at a
  // cost linear in the searches. 1 with min_search_spacing_m below: the
  // shared logs' scans are sparse (Intel's 0.55 m apart), and a third of
  // them left Intel's loops loosely tied (0.0429 against 0.0369 m).
  double sampling_ratio = 1.0;
  double max_distance_m = 15.0;
  // A submap is searched with a node only when the node lies at least this
  // much travel after the last node searched against it (0: every node the
  // ratio samples). It spaces the searches by distance rather than by
  // count, so a log of sparse scans has each searched and a dense one does
  // not pay for near-duplicates; raising it searches fewer.
  // 0.5 m: Intel's every node, Freiburg 079's 2700 nodes (many 0.2 m apart)
  // in 55,600 searches instead of the ratio's 67,500.
  double min_search_spacing_m = 0.5;
  // The branch-and-bound window around the current estimate and its depth
  // (Cartographer: 7 m, 30 degrees, 7 levels); a match must score at least
  // min_score (mean probability of the scan's points, Cartographer 0.55).
  // 3 m: the estimate is solved every optimize_every_nodes nodes and stays
  // within a metre or so of where a closure puts it; 7 m cost twice the
  // search time on Freiburg 079 for the same closures.
  double linear_window_m = 3.0;
  double angular_window_rad = 0.5236;
  int branch_and_bound_depth = 7;
  double min_score = 0.55;
  // The scan's points for loop closure (Cartographer's
  // loop_closure_adaptive_voxel_filter: 0.9 m, 100 points), those within
  // max_range_m of the robot (Cartographer: 50 m; 15 m here). The search's
  // angular step is set by the farthest point (one cell of motion there):
  // nearer points make fewer, coarser angles, a faster search.
  double max_voxel_m = 0.9;
  int min_points = 100;
  double max_range_m = 15.0;
  // The refinement of a match (Cartographer: 20, 10, 1).
  double occupied_space_weight = 20.0;
  double translation_weight = 10.0;
  double rotation_weight = 1.0;
  // The constraint's weights (1 / std: per metre, per radian) and the Huber
  // scale of its loss in whitened units. Cartographer's 1.1e4 and 1e5 (and
  // 10) go with its 1e5 for consecutive nodes; these are the stds a match
  // of the shared logs' scans has (2 cm, 0.6 degree), chosen with the
  // weights below by measurement (docs/algorithms.md).
  double constraint_translation_weight = 50.0;
  double constraint_rotation_weight = 100.0;
  // Huber 1 rather than 3: on Intel, with every node searched, 0.0359 ->
  // 0.0334 m; on Freiburg 079 no change.
  double huber_scale = 1.0;
  // A match is ambiguous, and not used, when the scan placed
  // ambiguity_shift_m to either side along x or y of the submap (or turned
  // by ambiguity_turn_rad) still scores at least ambiguity_ratio of the
  // match's score: a corridor's walls fit anywhere along it, and a narrow
  // depth scan's few walls fit in many places. 1 turns the check off;
  // lowering it rejects more.
  double ambiguity_shift_m = 0.25;
  double ambiguity_turn_rad = 0.05;
  double ambiguity_ratio = 0.95;
  // After a solve, a loop closure whose measured pose the optimum misses by
  // more than this is removed and the graph solved again (0: keep all).
  double max_residual_m = 0.5;
  double max_residual_rad = 0.1;

  static const OptionSchema<GraphSlamLoopOptions>& Schema();
  // InvalidArgument naming the field ("GraphSlamOptions.loop.min_score").
  Status Validate() const;
};

struct GraphSlamOptions {
  GraphSlamLocalOptions local;
  GraphSlamLoopOptions loop;
  // Weights (1 / std, per metre and per radian) of the intra-submap
  // constraints (Cartographer's matcher_translation/rotation_weight: 500,
  // 1600), of the local SLAM's relative pose between consecutive nodes and
  // of the odometry's (Cartographer: 1e5 each). Cartographer's make the
  // consecutive poses rigid, right for its dozens of scans a second with an
  // IMU; on the shared logs a scan's local match is good to about 3 cm and
  // 0.6 degree, and these weights (chosen by measurement) let loop closures
  // correct it. The odometry's edge is off (0): the local match already
  // starts from it, and the perturbed odometry's 5 % errors pulled the
  // poses off. Raising the consecutive weights keeps the trajectory locally
  // rigid; loop closures then bend it over many nodes.
  double intra_translation_weight = 10.0;
  double intra_rotation_weight = 25.0;
  double local_translation_weight = 40.0;
  double local_rotation_weight = 100.0;
  double odometry_translation_weight = 0.0;
  double odometry_rotation_weight = 0.0;
  // The graph is optimised after every this many new nodes (Cartographer:
  // 90) and once more at the end with final_iterations (200). Lower
  // optimises more often: loop closures correct the estimate sooner (the
  // search windows can stay small) at more solver time.
  int optimize_every_nodes = 90;
  int max_iterations = 50;
  int final_iterations = 200;
  // Cells beyond this from the origin, or grids larger than max_grid_cells,
  // are refused (ResourceExhausted), against runaway odometry.
  double max_map_extent_m = 5000.0;
  int64_t max_grid_cells = int64_t{1} << 26;
  // Where the first pose sits in the run's map frame.
  Rigid2d initial_map_T_base;
  // The algorithm is deterministic (the sampling of loop-closure pairs is
  // Cartographer's fixed-ratio sampler); the seed is kept with the run's
  // options like every variant's and does not change the result.
  uint64_t seed = 1;

  // Every option but the start pose and the seed: the local options by
  // their names, the loop options under "loop.".
  static const OptionSchema<GraphSlamOptions>& Schema();
  // InvalidArgument naming the field ("GraphSlamOptions.local.resolution_m").
  Status Validate() const;
};

// The options for depth horizon scans with odometry+bearing as the motion
// input (variant `graph`, docs/algorithms.md): the local match is held to
// the prediction 40 per metre and per radian (odometry+bearing's heading is
// good, and a 57-degree scan barely fixes one: with the laser defaults the
// simulated survey's ATE is 0.75 m instead of 0.09 m without loop closure),
// and loop closure searches 1.5 m and 10 degrees around the estimate (a
// narrow scan of a corridor fits in many places: with 7 m and 30 degrees
// false closures brought it to 0.67 m). The voxel filter, the loop sampling
// and the Huber scale keep the values they were measured with on the
// simulator's surveys (2.5 cm, 0.3 of the pairs unspaced, 3), not the laser
// logs' defaults.
GraphSlamOptions DepthSurveyGraphSlamOptions();

struct GraphSlamSummary {
  int scans = 0;
  int matched = 0;  // Scans matched against a submap.
  int skipped_sparse = 0;
  int skipped_outside_odometry = 0;
  int nodes = 0;
  int submaps = 0;
  int loop_searches = 0;   // Branch-and-bound searches run.
  int loop_matches = 0;    // Searches that found a match above min_score.
  int loop_ambiguous = 0;  // Matches refused as ambiguous.
  int loop_closures = 0;   // Constraints kept at the end.
  int loop_rejected = 0;   // Removed after a solve (max_residual_*).
  int optimizations = 0;
  double data_s = 0;
  double local_s = 0;     // Matching and insertion (wall time).
  double loop_s = 0;      // Loop-closure searches.
  double optimize_s = 0;  // Pose-graph solves.
  double total_s = 0;
  int64_t peak_bytes = 0;  // Grids and precomputed grids at their largest.
  std::string last_solve;  // The final solve's PoseGraphSummary::Summary().

  // "graph SLAM: 4791 scans, 1840 nodes, 41 submaps, 512 loop closures of
  // 3980 searches (3 rejected), 22 solves; local 31.2 s, loop 20.1 s,
  // optimisation 5.3 s; 0.054 s per s of data".
  std::string ToString() const;
};

struct GraphSlamRun {
  // map_T_base at every scan with odometry (OdometryPose's field name; the
  // frame is the run's `map`).
  std::vector<OdometryPose> trajectory;
  // All scans drawn at their optimised poses into one probability grid.
  OccupancyGrid map;
  // The final pose graph: node ids 0.. are the nodes in time order, then
  // the submaps; the loop closures are the edges marked robust.
  PoseGraph2d graph;
  GraphSlamSummary summary;
};

// Runs the graph SLAM over a log: the motion input is an odometry pose
// stream interpolated at each scan's time (scans outside its span are
// skipped and counted); base_T_laser places the scanner on the base
// (identity for depth horizon scans). Errors: InvalidArgument for bad
// options, a scan without beams or out of time order, or when no scan lies
// inside the odometry's time span; ResourceExhausted when a grid would
// exceed the limits; Cancelled when hooks.cancelled returns true; Internal when
// a solve fails.
StatusOr<GraphSlamRun> RunGraphSlam(const std::vector<Scan2d>& scans,
                                    const std::vector<OdometryPose>& odometry,
                                    const Rigid2d& base_T_laser,
                                    const GraphSlamOptions& options = {},
                                    const RunHooks& hooks = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_GRAPH_SLAM_H_
