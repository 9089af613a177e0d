#include "slam/internal/ceres_scan_matcher.h"

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <cmath>

namespace rfs::slam::internal {
namespace {

// The grid as Ceres's interpolators read it: 1 - probability (the
// correspondence cost), unknown and outside cells at 1 - kUnknownProbability.
// Row r, column c is cell (c + x0, r + y0), sampled at the cell's centre.
class CostGrid {
 public:
  enum { DATA_DIMENSION = 1 };
  explicit CostGrid(const ProbabilityGrid& grid) : grid_(grid) {}
  void GetValue(int row, int col, double* f) const {
    *f = 1.0 - grid_.Probability(col, row);
  }

 private:
  const ProbabilityGrid& grid_;
};

class OccupiedSpaceCost {
 public:
  OccupiedSpaceCost(const ceres::BiCubicInterpolator<CostGrid>& interpolator,
                    const std::vector<Eigen::Vector2d>& points,
                    double scale,
                    double inv_resolution)
      : interpolator_(interpolator),
        points_(points),
        scale_(scale),
        inv_resolution_(inv_resolution) {}

  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    using std::cos;
    using std::sin;
    const T c = cos(pose[2]), s = sin(pose[2]);
    for (size_t k = 0; k < points_.size(); ++k) {
      const Eigen::Vector2d& p = points_[k];
      const T x = c * p.x() - s * p.y() + pose[0];
      const T y = s * p.x() + c * p.y() + pose[1];
      // Cell centres sit half a cell into each cell.
      T value;
      interpolator_.Evaluate(
          y * inv_resolution_ - 0.5, x * inv_resolution_ - 0.5, &value);
      residual[k] = scale_ * value;
    }
    return true;
  }

 private:
  const ceres::BiCubicInterpolator<CostGrid>& interpolator_;
  const std::vector<Eigen::Vector2d>& points_;
  double scale_;
  double inv_resolution_;
};

struct PriorCost {
  template <typename T>
  bool operator()(const T* const pose, T* residual) const {
    residual[0] = translation_weight * (pose[0] - x0);
    residual[1] = translation_weight * (pose[1] - y0);
    residual[2] = rotation_weight * (pose[2] - theta0);
    return true;
  }
  double x0, y0, theta0, translation_weight, rotation_weight;
};

}  // namespace

StatusOr<CeresMatchResult> CeresRefine(
    const ProbabilityGrid& grid,
    const std::vector<Eigen::Vector2d>& points,
    const Rigid2d& initial,
    const Rigid2d& prior,
    const CeresMatchOptions& options) {
  CeresMatchResult result;
  result.grid_T_base = initial;
  if (points.empty()) return result;
  const CostGrid cost_grid(grid);
  const ceres::BiCubicInterpolator<CostGrid> interpolator(cost_grid);
  // The prior's angle unwrapped next to the start's, so that the residual
  // does not jump at +-pi.
  double pose[3] = {initial.x(), initial.y(), initial.theta()};
  const double theta0 =
      initial.theta() + NormalizeAngle(prior.theta() - initial.theta());
  ceres::Problem problem;
  problem.AddResidualBlock(
      new ceres::AutoDiffCostFunction<OccupiedSpaceCost, ceres::DYNAMIC, 3>(
          new OccupiedSpaceCost(
              interpolator,
              points,
              options.occupied_space_weight /
                  std::sqrt(static_cast<double>(points.size())),
              1.0 / grid.resolution_m()),
          static_cast<int>(points.size())),
      nullptr,
      pose);
  problem.AddResidualBlock(new ceres::AutoDiffCostFunction<PriorCost, 3, 3>(
                               new PriorCost{prior.x(),
                                             prior.y(),
                                             theta0,
                                             options.translation_weight,
                                             options.rotation_weight}),
                           nullptr,
                           pose);
  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::DENSE_QR;
  solver.max_num_iterations = options.max_iterations;
  solver.num_threads = 1;
  solver.logging_type = ceres::SILENT;
  solver.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, &problem, &summary);
  if (!summary.IsSolutionUsable()) {
    return InternalError("scan matching failed: " + summary.message);
  }
  result.grid_T_base = Rigid2d(pose[0], pose[1], pose[2]);
  result.initial_cost = summary.initial_cost;
  result.final_cost = summary.final_cost;
  result.iterations =
      summary.num_successful_steps + summary.num_unsuccessful_steps;
  return result;
}

}  // namespace rfs::slam::internal
