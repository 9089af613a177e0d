#ifndef RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_
#define RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace rfs::sim::internal {

// A unit-variance Gaussian random field on an nx x ny grid (row-major, ny rows
// of nx): white noise convolved with a Gaussian kernel of std sigma_cells
// (separably), normalised by the kernel's L2 norm. Its correlation at
// distance d is exp(-d^2 / (4 sigma^2)). Deterministic in `seed`.
std::vector<float> GaussianField(int nx,
                                 int ny,
                                 double sigma_cells,
                                 uint64_t seed);

// A shadowing field: a Gaussian field scaled to std_db over a grid of
// cell_m cells from origin_m, read by bilinear interpolation (clamped at the
// edges).
struct ShadowingField {
  Eigen::Vector2d origin_m = Eigen::Vector2d::Zero();
  double cell_m = 1;
  int nx = 0, ny = 0;
  std::vector<float> values_db;  // Row-major, ny rows of nx.

  double At(const Eigen::Vector2d& p_m) const;
};

// A field covering lo_m .. hi_m whose correlation falls to 1/e at
// correlation_m.
ShadowingField MakeShadowingField(const Eigen::Vector2d& lo_m,
                                  const Eigen::Vector2d& hi_m,
                                  double cell_m,
                                  double correlation_m,
                                  double std_db,
                                  uint64_t seed);

}  // namespace rfs::sim::internal

#endif  // RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_
