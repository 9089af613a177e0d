#ifndef RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_
#define RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_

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

}  // namespace rfs::sim::internal

#endif  // RFS_SIM_INTERNAL_GAUSSIAN_FIELD_H_
