#ifndef RFS_SLAM_INTERNAL_CORRELATIVE_MATCHER_H_
#define RFS_SLAM_INTERNAL_CORRELATIVE_MATCHER_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/rigid.h"
#include "slam/internal/probability_grid.h"

namespace rfs::slam::internal {

// Correlative scan matching on a probability grid (Olson, "Real-time
// correlative scan matching", ICRA 2009): the score of a pose is the mean
// occupancy probability of the grid cells the scan's points fall in at that
// pose (unknown cells count as kUnknownProbability); a search evaluates every
// pose of a discretised window around an initial guess. Points are in the
// base frame; poses are grid_T_base.

// The angular step at which the farthest point moves by at most one cell:
// acos(1 - r^2 / (2 d_max^2)) (Hess et al., ICRA 2016, eq. 7), slightly
// reduced; for points all within a cell of the origin, the window itself.
double AngularStepRad(const std::vector<Eigen::Vector2d>& points,
                      double resolution_m);

struct CorrelativeResult {
  Rigid2d grid_T_base;
  double score = 0;       // Mean probability at the result (in [0.1, 0.9]).
  double raw_score = 0;   // The same before the motion prior's factor.
  int64_t evaluated = 0;  // Poses scored (at any resolution).
};

// The exhaustive real-time search (Olson 2009, section 3; Cartographer's
// RealTimeCorrelativeScanMatcher2D): every angle of the window at the
// angular step, every cell offset within the linear window, scored, and the
// score weighted by the motion prior exp(-(|dxy| w_t + |dtheta| w_r)^2)
// (Cartographer's translation/rotation_delta_cost_weight) so that among
// equally good fits the one nearest the prediction wins.
struct RealTimeSearchOptions {
  double linear_window_m = 0.1;
  double angular_window_rad = 0.35;
  double translation_cost_weight = 0.1;  // Per metre.
  double rotation_cost_weight = 0.1;     // Per radian.
};
CorrelativeResult RealTimeCorrelativeMatch(
    const ProbabilityGrid& grid,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial_grid_T_base,
    const RealTimeSearchOptions& options);

// The precomputed grids of the branch-and-bound search (Hess et al. 2016,
// section V-C): level h holds at cell c the maximum probability over the
// 2^h x 2^h cells from c, so that the score of a set of 2^h x 2^h offsets is
// bounded by the score of its corner offset on level h. Values are stored as
// bytes (0 for kMinProbability, 255 for kMaxProbability).
class PrecomputedGridStack {
 public:
  PrecomputedGridStack(const ProbabilityGrid& grid, int depth);

  int depth() const { return static_cast<int>(levels_.size()); }
  double resolution_m() const { return resolution_m_; }
  uint8_t Value(int level, int ix, int iy) const {
    const Level& l = levels_[static_cast<size_t>(level)];
    const int x = ix - l.x0;
    const int y = iy - l.y0;
    if (x < 0 || y < 0 || x >= l.width || y >= l.height) return 0;
    return l.values[static_cast<size_t>(y) * l.width + x];
  }
  int64_t bytes() const;

 private:
  struct Level {
    int x0 = 0, y0 = 0, width = 0, height = 0;
    std::vector<uint8_t> values;
  };
  double resolution_m_;
  std::vector<Level> levels_;
};

// The branch-and-bound correlative search over a large window (Hess et al.
// 2016, Algorithm 3; Cartographer's FastCorrelativeScanMatcher2D): depth-
// first over the levels, best-scoring branches first, pruning every branch
// whose bound is not above the best leaf found so far (or min_score). The
// result is the exact best pose of the window at the grid's resolution and
// the angular step, or nullopt when none scores above min_score.
struct BranchAndBoundOptions {
  double linear_window_m = 7.0;
  double angular_window_rad = 0.5236;
  double min_score = 0.55;
};
std::optional<CorrelativeResult> BranchAndBoundMatch(
    const PrecomputedGridStack& stack,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial_grid_T_base,
    const BranchAndBoundOptions& options);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_CORRELATIVE_MATCHER_H_
