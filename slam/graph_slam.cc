#include "slam/graph_slam.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numbers>
#include <optional>
#include <unordered_set>

#include "slam/internal/ceres_scan_matcher.h"
#include "slam/internal/correlative_matcher.h"
#include "slam/internal/probability_grid.h"
#include "slam/pose_graph/optimizer.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

using internal::ProbabilityGrid;
using Points = std::vector<Eigen::Vector2d>;

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

// One point per voxel (the first in scan order; Cartographer's VoxelFilter).
Points VoxelFilter(const Points& points, double voxel_m) {
  if (voxel_m <= 0) return points;
  std::unordered_set<uint64_t> seen;
  seen.reserve(points.size() * 2);
  Points out;
  out.reserve(points.size());
  const double inv = 1.0 / voxel_m;
  for (const Eigen::Vector2d& p : points) {
    const auto ix = static_cast<int64_t>(std::floor(p.x() * inv));
    const auto iy = static_cast<int64_t>(std::floor(p.y() * inv));
    const uint64_t key = (static_cast<uint64_t>(ix) << 32) ^
                         (static_cast<uint64_t>(iy) & 0xffffffffull);
    if (seen.insert(key).second) out.push_back(p);
  }
  return out;
}

// Cartographer's AdaptiveVoxelFilter: the largest voxel up to max_voxel_m
// that keeps at least min_points (binary search to 10 %).
Points AdaptiveVoxelFilter(const Points& points,
                           double max_voxel_m,
                           int min_points) {
  if (static_cast<int>(points.size()) <= min_points) return points;
  Points result = VoxelFilter(points, max_voxel_m);
  if (static_cast<int>(result.size()) >= min_points) return result;
  for (double high = max_voxel_m; high > 1e-2 * max_voxel_m; high /= 2) {
    double low = high / 2;
    result = VoxelFilter(points, low);
    if (static_cast<int>(result.size()) >= min_points) {
      while (high / low > 1.1) {
        const double mid = 0.5 * (low + high);
        Points candidate = VoxelFilter(points, mid);
        if (static_cast<int>(candidate.size()) >= min_points) {
          low = mid;
          result = std::move(candidate);
        } else {
          high = mid;
        }
      }
      return result;
    }
  }
  return result;
}

Points Transform(const Rigid2d& a_T_b, const Points& points) {
  Points out;
  out.reserve(points.size());
  for (const Eigen::Vector2d& p : points) out.push_back(a_T_b * p);
  return out;
}

// Cartographer's FixedRatioSampler: of the pulses so far, a share `ratio`
// are sampled, evenly.
class FixedRatioSampler {
 public:
  explicit FixedRatioSampler(double ratio) : ratio_(ratio) {}
  bool Pulse() {
    ++pulses_;
    if (static_cast<double>(samples_) / pulses_ < ratio_) {
      ++samples_;
      return true;
    }
    return false;
  }

 private:
  double ratio_;
  int64_t pulses_ = 0;
  int64_t samples_ = 0;
};

struct Submap {
  Submap(const Rigid2d& pose, double resolution, double ratio)
      : local_pose(pose), grid(resolution), sampler(ratio) {}
  Rigid2d local_pose;  // local_T_submap: its origin, no rotation.
  Rigid2d global_pose;
  ProbabilityGrid grid;  // In the local frame.
  int insertions = 0;
  bool finished = false;
  // The path length at the last node searched against this submap.
  double last_search_travel_m = -std::numeric_limits<double>::infinity();
  std::unique_ptr<internal::PrecomputedGridStack> stack;
  FixedRatioSampler sampler;
};

struct Node {
  Time t;
  Rigid2d local_pose;
  Rigid2d global_pose;
  Rigid2d odom;
  double travel_m = 0;  // Path length of the local poses up to this node.
  Points hits;          // Base frame.
  Points misses;
  Points loop_points;
  std::vector<int> submaps;  // Inserted into.
};

struct Constraint {
  int submap = 0;
  int node = 0;
  Rigid2d submap_T_node;
  bool loop = false;
};

// A scan's pose as local SLAM found it, and the node before it.
struct ScanRecord {
  Time t;
  Rigid2d local_pose;
  int node = -1;
};

Eigen::Matrix3d Information(double translation_weight, double rotation_weight) {
  return Eigen::Vector3d(translation_weight * translation_weight,
                         translation_weight * translation_weight,
                         rotation_weight * rotation_weight)
      .asDiagonal();
}

class GraphSlamBuilder {
 public:
  GraphSlamBuilder(const GraphSlamOptions& options, const Rigid2d& base_T_laser)
      : o_(options), base_T_laser_(base_T_laser) {
    insert_.hit_probability = o_.local.hit_probability;
    insert_.miss_probability = o_.local.miss_probability;
    insert_.max_cells = static_cast<int>(
        std::min<int64_t>(o_.max_grid_cells, std::numeric_limits<int>::max()));
  }

  Status AddScan(const Scan2d& scan, const Rigid2d& odom_T_base);
  Status Finish();
  GraphSlamRun TakeRun();
  GraphSlamSummary& summary() { return summary_; }
  const std::vector<Node>& nodes() const { return nodes_; }

 private:
  void PrepareScan(const Scan2d& scan, Points& hits, Points& misses) const;
  StatusOr<Rigid2d> MatchLocal(const Points& points,
                               const Rigid2d& predicted) const;
  Status InsertNode(Time t,
                    const Rigid2d& local_pose,
                    const Rigid2d& odom,
                    Points hits,
                    Points misses);
  Status InsertIntoSubmap(int submap, int node);
  Rigid2d LocalToGlobal() const;
  Status SearchLoop(int node, int submap);
  // Whether the scan fits nearly as well beside the match (see
  // GraphSlamLoopOptions::ambiguity_ratio).
  bool IsAmbiguous(const ProbabilityGrid& grid,
                   const Points& points,
                   const Rigid2d& grid_T_base) const;
  Status Optimize(int iterations);
  PoseGraph2d BuildGraph() const;
  Status CheckExtent(const Rigid2d& pose) const;

  GraphSlamOptions o_;
  Rigid2d base_T_laser_;
  ProbabilityGrid::InsertOptions insert_;
  std::vector<Node> nodes_;
  std::vector<std::unique_ptr<Submap>> submaps_;
  std::vector<int> active_;  // Oldest first.
  std::vector<Constraint> constraints_;
  std::vector<ScanRecord> records_;
  bool has_pose_ = false;
  Rigid2d local_pose_;
  Rigid2d last_odom_;
  Time last_time_;
  int nodes_since_solve_ = 0;
  int64_t grid_bytes_ = 0;
  GraphSlamSummary summary_;
};

void GraphSlamBuilder::PrepareScan(const Scan2d& scan,
                                   Points& hits,
                                   Points& misses) const {
  double max_range = o_.local.max_range_m;
  if (scan.max_range_m > 0) max_range = std::min(max_range, scan.max_range_m);
  hits.clear();
  misses.clear();
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double r = scan.ranges_m[i];
    const double bearing = scan.angle_min_rad + i * scan.angle_increment_rad;
    const Eigen::Vector2d dir(std::cos(bearing), std::sin(bearing));
    const bool no_return = !std::isfinite(r) || r >= max_range;
    if (!no_return) {
      if (!(r > 0) || r < o_.local.min_range_m) continue;
      hits.push_back(base_T_laser_ * (r * dir));
    } else if (o_.local.missing_ray_m > 0) {
      misses.push_back(base_T_laser_ * (o_.local.missing_ray_m * dir));
    }
  }
  hits = VoxelFilter(hits, o_.local.voxel_m);
}

StatusOr<Rigid2d> GraphSlamBuilder::MatchLocal(const Points& points,
                                               const Rigid2d& predicted) const {
  const Submap& submap = *submaps_[static_cast<size_t>(active_.front())];
  Rigid2d start = predicted;
  if (o_.local.real_time_search) {
    internal::RealTimeSearchOptions search;
    search.linear_window_m = o_.local.search_linear_window_m;
    search.angular_window_rad = o_.local.search_angular_window_rad;
    search.translation_cost_weight = o_.local.search_translation_weight;
    search.rotation_cost_weight = o_.local.search_rotation_weight;
    start = internal::RealTimeCorrelativeMatch(
                submap.grid, points, predicted, search)
                .grid_T_base;
  }
  internal::CeresMatchOptions ceres;
  ceres.occupied_space_weight = o_.local.occupied_space_weight;
  ceres.translation_weight = o_.local.translation_weight;
  ceres.rotation_weight = o_.local.rotation_weight;
  ceres.max_iterations = o_.local.max_iterations;
  // Held to the prediction (Cartographer holds the rotation to the
  // correlative match instead): along a corridor the scan cannot tell the
  // position and a narrow depth scan barely the heading, the motion input
  // can; the weights set how much.
  RFS_ASSIGN_OR_RETURN(
      internal::CeresMatchResult r,
      internal::CeresRefine(submap.grid, points, start, predicted, ceres));
  return r.grid_T_base;
}

Status GraphSlamBuilder::CheckExtent(const Rigid2d& pose) const {
  if (!(std::abs(pose.x()) <= o_.max_map_extent_m) ||
      !(std::abs(pose.y()) <= o_.max_map_extent_m)) {
    return ResourceExhaustedError(
        "the pose lies beyond GraphSlamOptions.max_map_extent_m of the map "
        "origin");
  }
  return Status::Ok();
}

Rigid2d GraphSlamBuilder::LocalToGlobal() const {
  if (submaps_.empty()) return Rigid2d();
  const Submap& last = *submaps_.back();
  return last.global_pose * last.local_pose.inverse();
}

Status GraphSlamBuilder::InsertIntoSubmap(int s, int n) {
  Submap& submap = *submaps_[static_cast<size_t>(s)];
  Node& node = nodes_[static_cast<size_t>(n)];
  const int64_t before = submap.grid.bytes();
  RFS_RETURN_IF_ERROR(
      submap.grid.Insert(node.local_pose * base_T_laser_.translation(),
                         Transform(node.local_pose, node.hits),
                         Transform(node.local_pose, node.misses),
                         insert_));
  grid_bytes_ += submap.grid.bytes() - before;
  ++submap.insertions;
  node.submaps.push_back(s);
  constraints_.push_back(
      {s, n, submap.local_pose.inverse() * node.local_pose, false});
  return Status::Ok();
}

Status GraphSlamBuilder::SearchLoop(int n, int s) {
  Submap& submap = *submaps_[static_cast<size_t>(s)];
  const Node& node = nodes_[static_cast<size_t>(n)];
  if (std::find(node.submaps.begin(), node.submaps.end(), s) !=
      node.submaps.end()) {
    return Status::Ok();
  }
  const Rigid2d submap_T_node = submap.global_pose.inverse() * node.global_pose;
  if (submap_T_node.translation().norm() > o_.loop.max_distance_m) {
    return Status::Ok();
  }
  // Dense nodes (a scanner at many scans a metre) are spaced out, sparse
  // ones all searched: the spacing in travel, then the fixed ratio.
  if (node.travel_m - submap.last_search_travel_m <
      o_.loop.min_search_spacing_m) {
    return Status::Ok();
  }
  if (!submap.sampler.Pulse()) return Status::Ok();
  submap.last_search_travel_m = node.travel_m;
  if (!submap.stack) {
    submap.stack = std::make_unique<internal::PrecomputedGridStack>(
        submap.grid, o_.loop.branch_and_bound_depth);
    grid_bytes_ += submap.stack->bytes();
  }
  ++summary_.loop_searches;
  // Searched in the grid's (local) frame.
  const Rigid2d initial = submap.local_pose * submap_T_node;
  internal::BranchAndBoundOptions bb;
  bb.linear_window_m = o_.loop.linear_window_m;
  bb.angular_window_rad = o_.loop.angular_window_rad;
  bb.min_score = o_.loop.min_score;
  const std::optional<internal::CorrelativeResult> found =
      internal::BranchAndBoundMatch(
          *submap.stack, node.loop_points, initial, bb);
  if (!found) return Status::Ok();
  internal::CeresMatchOptions ceres;
  ceres.occupied_space_weight = o_.loop.occupied_space_weight;
  ceres.translation_weight = o_.loop.translation_weight;
  ceres.rotation_weight = o_.loop.rotation_weight;
  ceres.max_iterations = 10;
  RFS_ASSIGN_OR_RETURN(internal::CeresMatchResult refined,
                       internal::CeresRefine(submap.grid,
                                             node.loop_points,
                                             found->grid_T_base,
                                             found->grid_T_base,
                                             ceres));
  ++summary_.loop_matches;
  if (IsAmbiguous(submap.grid, node.loop_points, refined.grid_T_base)) {
    ++summary_.loop_ambiguous;
    return Status::Ok();
  }
  constraints_.push_back(
      {s, n, submap.local_pose.inverse() * refined.grid_T_base, true});
  return Status::Ok();
}

bool GraphSlamBuilder::IsAmbiguous(const ProbabilityGrid& grid,
                                   const Points& points,
                                   const Rigid2d& grid_T_base) const {
  if (!(o_.loop.ambiguity_ratio < 1)) return false;
  const auto score = [&](const Rigid2d& pose) {
    double sum = 0;
    for (const Eigen::Vector2d& p : points) {
      const Eigen::Vector2i c = grid.CellOf(pose * p);
      sum += grid.Probability(c.x(), c.y());
    }
    return sum / static_cast<double>(std::max<size_t>(1, points.size()));
  };
  const double best = score(grid_T_base);
  const double d = o_.loop.ambiguity_shift_m;
  const double a = o_.loop.ambiguity_turn_rad;
  for (const Rigid2d& shift : {Rigid2d(d, 0, 0),
                               Rigid2d(-d, 0, 0),
                               Rigid2d(0, d, 0),
                               Rigid2d(0, -d, 0)}) {
    // Shifted in the submap's axes, turned about the scan's origin.
    const Rigid2d shifted(grid_T_base.translation() + shift.translation(),
                          grid_T_base.theta());
    if (score(shifted) >= o_.loop.ambiguity_ratio * best) return true;
  }
  for (double turn : {a, -a}) {
    if (score(grid_T_base * Rigid2d(0, 0, turn)) >=
        o_.loop.ambiguity_ratio * best) {
      return true;
    }
  }
  return false;
}

Status GraphSlamBuilder::InsertNode(Time t,
                                    const Rigid2d& local_pose,
                                    const Rigid2d& odom,
                                    Points hits,
                                    Points misses) {
  Node node;
  node.t = t;
  node.local_pose = local_pose;
  node.odom = odom;
  node.loop_points =
      AdaptiveVoxelFilter(hits, o_.loop.max_voxel_m, o_.loop.min_points);
  node.hits = std::move(hits);
  node.misses = std::move(misses);
  node.global_pose = LocalToGlobal() * local_pose;
  if (!nodes_.empty()) {
    node.travel_m =
        nodes_.back().travel_m +
        (nodes_.back().local_pose.inverse() * local_pose).translation().norm();
  }
  const int n = static_cast<int>(nodes_.size());
  nodes_.push_back(std::move(node));
  ++summary_.nodes;
  // The first node opens the first submap; later ones a new submap when the
  // newest has its share.
  std::vector<int> finished;
  if (active_.empty() ||
      submaps_[static_cast<size_t>(active_.back())]->insertions >=
          o_.local.scans_per_submap) {
    const Rigid2d origin(local_pose.translation(), 0.0);
    auto submap = std::make_unique<Submap>(
        origin, o_.local.resolution_m, o_.loop.sampling_ratio);
    submap->global_pose = LocalToGlobal() * origin;
    submaps_.push_back(std::move(submap));
    ++summary_.submaps;
    active_.push_back(static_cast<int>(submaps_.size()) - 1);
    if (active_.size() > 2) {
      const int done = active_.front();
      active_.erase(active_.begin());
      const int64_t before = submaps_[static_cast<size_t>(done)]->grid.bytes();
      submaps_[static_cast<size_t>(done)]->finished = true;
      submaps_[static_cast<size_t>(done)]->grid.Finish();
      grid_bytes_ += submaps_[static_cast<size_t>(done)]->grid.bytes() - before;
      finished.push_back(done);
    }
  }
  for (int s : active_) RFS_RETURN_IF_ERROR(InsertIntoSubmap(s, n));
  summary_.peak_bytes = std::max(summary_.peak_bytes, grid_bytes_);

  // Loop closure: the new node against the finished submaps near it, and
  // the nodes so far against a submap that just finished.
  const auto loop_start = std::chrono::steady_clock::now();
  for (size_t s = 0; s < submaps_.size(); ++s) {
    if (submaps_[s]->finished &&
        std::find(finished.begin(), finished.end(), static_cast<int>(s)) ==
            finished.end()) {
      RFS_RETURN_IF_ERROR(SearchLoop(n, static_cast<int>(s)));
    }
  }
  for (int s : finished) {
    for (int k = 0; k <= n; ++k) RFS_RETURN_IF_ERROR(SearchLoop(k, s));
  }
  summary_.peak_bytes = std::max(summary_.peak_bytes, grid_bytes_);
  summary_.loop_s += SecondsSince(loop_start);
  if (++nodes_since_solve_ >= o_.optimize_every_nodes) {
    nodes_since_solve_ = 0;
    RFS_RETURN_IF_ERROR(Optimize(o_.max_iterations));
  }
  return Status::Ok();
}

Status GraphSlamBuilder::AddScan(const Scan2d& scan,
                                 const Rigid2d& odom_T_base) {
  const std::string where = "scan at " + std::to_string(scan.t.seconds());
  if (scan.ranges_m.empty()) {
    return InvalidArgumentError("the scan has no beams", where);
  }
  if (!(scan.angle_increment_rad > 0) ||
      !std::isfinite(scan.angle_increment_rad) ||
      !std::isfinite(scan.angle_min_rad)) {
    return InvalidArgumentError(
        "angle_increment_rad must be positive and finite", where);
  }
  if (has_pose_ && !(last_time_ < scan.t)) {
    return InvalidArgumentError("the scan is not after the previous one",
                                where);
  }
  if (!std::isfinite(odom_T_base.x()) || !std::isfinite(odom_T_base.y()) ||
      !std::isfinite(odom_T_base.theta())) {
    return InvalidArgumentError("the odometry pose is not finite", where);
  }
  const auto start = std::chrono::steady_clock::now();
  Points hits, misses;
  PrepareScan(scan, hits, misses);
  Rigid2d pose;
  if (!has_pose_) {
    pose = o_.initial_map_T_base;
  } else {
    pose = local_pose_ * (last_odom_.inverse() * odom_T_base);
    if (static_cast<int>(hits.size()) >= o_.local.min_returns) {
      const Points match = AdaptiveVoxelFilter(
          hits, o_.local.match_max_voxel_m, o_.local.match_min_points);
      RFS_ASSIGN_OR_RETURN(pose, MatchLocal(match, pose));
      ++summary_.matched;
    }
  }
  RFS_RETURN_IF_ERROR(CheckExtent(pose).WithContext(where));
  const bool enough = static_cast<int>(hits.size()) >= o_.local.min_returns;
  if (!enough) ++summary_.skipped_sparse;
  bool insert = !has_pose_;
  if (has_pose_ && enough) {
    if (nodes_.empty()) {
      insert = true;
    } else {
      const Node& last = nodes_.back();
      const Rigid2d moved = last.local_pose.inverse() * pose;
      insert = moved.translation().norm() >= o_.local.min_travel_m ||
               std::abs(moved.theta()) >= o_.local.min_turn_rad ||
               (scan.t - last.t).seconds() >= o_.local.max_interval_s;
    }
  }
  has_pose_ = true;
  local_pose_ = pose;
  last_odom_ = odom_T_base;
  last_time_ = scan.t;
  summary_.local_s += SecondsSince(start);
  if (insert && (enough || nodes_.empty())) {
    RFS_RETURN_IF_ERROR(
        InsertNode(
            scan.t, pose, odom_T_base, std::move(hits), std::move(misses))
            .WithContext(where));
  }
  records_.push_back({scan.t, pose, static_cast<int>(nodes_.size()) - 1});
  return Status::Ok();
}

PoseGraph2d GraphSlamBuilder::BuildGraph() const {
  PoseGraph2d g;
  const int n = static_cast<int>(nodes_.size());
  g.nodes.reserve(nodes_.size() + submaps_.size());
  for (int i = 0; i < n; ++i) {
    PoseGraphNode node;
    node.id = i;
    node.world_T_node = nodes_[static_cast<size_t>(i)].global_pose;
    node.fixed = i == 0;
    g.nodes.push_back(node);
  }
  for (size_t s = 0; s < submaps_.size(); ++s) {
    PoseGraphNode node;
    node.id = n + static_cast<int64_t>(s);
    node.world_T_node = submaps_[s]->global_pose;
    g.nodes.push_back(node);
  }
  const Eigen::Matrix3d intra =
      Information(o_.intra_translation_weight, o_.intra_rotation_weight);
  const Eigen::Matrix3d loop =
      Information(o_.loop.constraint_translation_weight,
                  o_.loop.constraint_rotation_weight);
  for (const Constraint& c : constraints_) {
    PoseGraphEdge e;
    e.from = n + c.submap;
    e.to = c.node;
    e.from_T_to = c.submap_T_node;
    e.information = c.loop ? loop : intra;
    e.robust = c.loop;
    g.edges.push_back(e);
  }
  const Eigen::Matrix3d local =
      Information(o_.local_translation_weight, o_.local_rotation_weight);
  const Eigen::Matrix3d odometry =
      Information(o_.odometry_translation_weight, o_.odometry_rotation_weight);
  for (int i = 1; i < n; ++i) {
    const Node& a = nodes_[static_cast<size_t>(i - 1)];
    const Node& b = nodes_[static_cast<size_t>(i)];
    if (o_.local_translation_weight > 0 || o_.local_rotation_weight > 0) {
      g.edges.push_back(
          {i - 1, i, a.local_pose.inverse() * b.local_pose, local, false});
    }
    if (o_.odometry_translation_weight > 0 || o_.odometry_rotation_weight > 0) {
      g.edges.push_back({i - 1, i, a.odom.inverse() * b.odom, odometry, false});
    }
  }
  return g;
}

Status GraphSlamBuilder::Optimize(int iterations) {
  if (nodes_.size() < 2) return Status::Ok();
  const auto start = std::chrono::steady_clock::now();
  PoseGraphOptions po;
  po.initialization = PoseGraphInitialization::kGiven;
  po.robust_loss = RobustLoss::kHuber;
  po.robust_loss_scale = o_.loop.huber_scale;
  po.max_iterations = iterations;
  for (int round = 0; round < 2; ++round) {
    RFS_ASSIGN_OR_RETURN(PoseGraphResult r,
                         OptimizePoseGraph(BuildGraph(), po));
    ++summary_.optimizations;
    summary_.last_solve = r.summary.Summary();
    const int n = static_cast<int>(nodes_.size());
    for (int i = 0; i < n; ++i) {
      nodes_[static_cast<size_t>(i)].global_pose =
          r.graph.nodes[static_cast<size_t>(i)].world_T_node;
    }
    for (size_t s = 0; s < submaps_.size(); ++s) {
      submaps_[s]->global_pose =
          r.graph.nodes[static_cast<size_t>(n) + s].world_T_node;
    }
    // Verification: a closure the optimum cannot satisfy is a false match.
    if (!(o_.loop.max_residual_m > 0)) break;
    int removed = 0;
    std::erase_if(constraints_, [&](const Constraint& c) {
      if (!c.loop) return false;
      const Rigid2d at =
          submaps_[static_cast<size_t>(c.submap)]->global_pose.inverse() *
          nodes_[static_cast<size_t>(c.node)].global_pose;
      const Rigid2d error = c.submap_T_node.inverse() * at;
      const bool bad = error.translation().norm() > o_.loop.max_residual_m ||
                       std::abs(error.theta()) > o_.loop.max_residual_rad;
      removed += bad ? 1 : 0;
      return bad;
    });
    summary_.loop_rejected += removed;
    if (removed == 0) break;
  }
  summary_.optimize_s += SecondsSince(start);
  return Status::Ok();
}

Status GraphSlamBuilder::Finish() { return Optimize(o_.final_iterations); }

GraphSlamRun GraphSlamBuilder::TakeRun() {
  GraphSlamRun run;
  run.trajectory.reserve(records_.size());
  for (const ScanRecord& r : records_) {
    Rigid2d global = r.local_pose;
    if (r.node >= 0) {
      const Node& node = nodes_[static_cast<size_t>(r.node)];
      global = node.global_pose * node.local_pose.inverse() * r.local_pose;
    }
    run.trajectory.push_back({r.t, global});
  }
  for (const Constraint& c : constraints_) {
    summary_.loop_closures += c.loop ? 1 : 0;
  }
  run.graph = BuildGraph();
  run.summary = summary_;
  return run;
}

// Every node's scan at its optimised pose in one grid.
StatusOr<OccupancyGrid> RenderMap(const std::vector<Node>& nodes,
                                  const Rigid2d& base_T_laser,
                                  const GraphSlamOptions& o) {
  ProbabilityGrid grid(o.local.resolution_m);
  ProbabilityGrid::InsertOptions insert;
  insert.hit_probability = o.local.hit_probability;
  insert.miss_probability = o.local.miss_probability;
  insert.max_cells = static_cast<int>(
      std::min<int64_t>(o.max_grid_cells, std::numeric_limits<int>::max()));
  for (const Node& n : nodes) {
    RFS_RETURN_IF_ERROR(grid.Insert(n.global_pose * base_T_laser.translation(),
                                    Transform(n.global_pose, n.hits),
                                    Transform(n.global_pose, n.misses),
                                    insert));
  }
  OccupancyGrid out;
  out.resolution_m = o.local.resolution_m;
  out.width_cells = std::max(1, grid.width());
  out.height_cells = std::max(1, grid.height());
  out.origin_x_m = grid.x0() * o.local.resolution_m;
  out.origin_y_m = grid.y0() * o.local.resolution_m;
  out.occupancy.assign(static_cast<size_t>(out.width_cells) * out.height_cells,
                       OccupancyGrid::kUnknown);
  for (int j = 0; j < grid.height(); ++j) {
    for (int i = 0; i < grid.width(); ++i) {
      const int ix = grid.x0() + i, iy = grid.y0() + j;
      if (grid.Known(ix, iy)) {
        out.occupancy[static_cast<size_t>(j) * out.width_cells + i] =
            grid.Probability(ix, iy);
      }
    }
  }
  return out;
}

}  // namespace

GraphSlamOptions DepthSurveyGraphSlamOptions() {
  GraphSlamOptions o;
  o.local.translation_weight = 40;
  o.local.rotation_weight = 40;
  o.loop.linear_window_m = 1.5;
  o.loop.angular_window_rad = 10 * std::numbers::pi / 180;
  o.local.voxel_m = 0.025;
  o.loop.sampling_ratio = 0.3;
  o.loop.min_search_spacing_m = 0.0;
  o.loop.huber_scale = 3.0;
  return o;
}

std::string GraphSlamSummary::ToString() const {
  char buffer[640];
  std::snprintf(buffer,
                sizeof(buffer),
                "graph SLAM: %d scans (%d matched, %d sparse, %d without "
                "odometry), %d nodes, %d submaps, %d loop closures of %d "
                "searches (%d matches, %d ambiguous, %d rejected), %d solves; "
                "local %.1f s, loop %.1f s, optimisation %.1f s; %.3f s per s "
                "of data, peak grids %.1f MB",
                scans,
                matched,
                skipped_sparse,
                skipped_outside_odometry,
                nodes,
                submaps,
                loop_closures,
                loop_searches,
                loop_matches,
                loop_ambiguous,
                loop_rejected,
                optimizations,
                local_s,
                loop_s,
                optimize_s,
                data_s > 0 ? total_s / data_s : 0.0,
                static_cast<double>(peak_bytes) / 1e6);
  return buffer;
}

StatusOr<GraphSlamRun> RunGraphSlam(const std::vector<Scan2d>& scans,
                                    const std::vector<OdometryPose>& odometry,
                                    const Rigid2d& base_T_laser,
                                    const GraphSlamOptions& options,
                                    const RunHooks& hooks) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  if (!std::isfinite(base_T_laser.x()) || !std::isfinite(base_T_laser.y()) ||
      !std::isfinite(base_T_laser.theta())) {
    return InvalidArgumentError("must be finite", "base_T_laser");
  }
  GraphSlamBuilder builder(options, base_T_laser);
  GraphSlamSummary& summary = builder.summary();
  summary.scans = static_cast<int>(scans.size());
  std::optional<Time> first_t, last_t;
  for (size_t i = 0; i < scans.size(); ++i) {
    if (hooks.Cancelled()) {
      return CancelledError("graph SLAM cancelled at scan " +
                            std::to_string(i));
    }
    const std::optional<Rigid2d> odom = InterpolatePose(odometry, scans[i].t);
    if (!odom) {
      ++summary.skipped_outside_odometry;
    } else {
      RFS_RETURN_IF_ERROR(builder.AddScan(scans[i], *odom)
                              .WithContext("scan " + std::to_string(i)));
      if (!first_t) first_t = scans[i].t;
      last_t = scans[i].t;
    }
    hooks.Report(static_cast<double>(i + 1) / static_cast<double>(scans.size()),
                 "graph");
  }
  if (!first_t) {
    return InvalidArgumentError(
        "no scan lies inside the odometry's time span (" +
        std::to_string(scans.size()) + " scans, " +
        std::to_string(odometry.size()) + " odometry poses)");
  }
  RFS_RETURN_IF_ERROR(builder.Finish());
  GraphSlamRun run = builder.TakeRun();
  run.summary.data_s = (*last_t - *first_t).seconds();
  RFS_ASSIGN_OR_RETURN(run.map,
                       RenderMap(builder.nodes(), base_T_laser, options));
  run.summary.total_s = SecondsSince(start);
  return run;
}

}  // namespace rfs::slam
