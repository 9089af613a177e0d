#ifndef RFS_SLAM_INTERNAL_CERES_SCAN_MATCHER_H_
#define RFS_SLAM_INTERNAL_CERES_SCAN_MATCHER_H_

#include <Eigen/Core>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "slam/internal/probability_grid.h"

namespace rfs::slam::internal {

// Scan-to-map refinement by non-linear least squares (Hess et al., "Real-Time
// Loop Closure in 2D LIDAR SLAM", ICRA 2016, section IV-B, eq. (CS)): over
// the pose xi = (x, y, theta) of the scan in the grid, minimise
//   sum_k (w_o / sqrt(K) (1 - M_smooth(T_xi h_k)))^2
//     + (w_t (x - x0))^2 + (w_t (y - y0))^2 + (w_r (theta - theta0))^2,
// M_smooth the grid's probability interpolated bicubically (the smoothing
// that makes the objective differentiable and widens its basin), h_k the
// scan's points in the base frame, (x0, y0, theta0) the prior pose (the
// correlative match or the odometry's prediction). Cartographer's
// CeresScanMatcher2D with its OccupiedSpace, Translation and Rotation
// residuals, solved with Ceres (dense QR, Levenberg-Marquardt).
struct CeresMatchOptions {
  // Raising occupied_space_weight trusts the map over the prior.
  double occupied_space_weight = 1.0;
  double translation_weight = 10.0;  // Per metre.
  double rotation_weight = 40.0;     // Per radian.
  int max_iterations = 20;
};

struct CeresMatchResult {
  Rigid2d grid_T_base;
  double initial_cost = 0;
  double final_cost = 0;
  int iterations = 0;
};

// Errors: Internal when Ceres reports an unusable solution.
StatusOr<CeresMatchResult> CeresRefine(
    const ProbabilityGrid& grid,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial_grid_T_base,
    const Rigid2d& prior_grid_T_base,
    const CeresMatchOptions& options);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_CERES_SCAN_MATCHER_H_
