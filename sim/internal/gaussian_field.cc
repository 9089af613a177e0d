#include "sim/internal/gaussian_field.h"

#include <algorithm>
#include <cmath>

#include "sim/internal/random.h"

namespace rfs::sim::internal {

std::vector<float> GaussianField(int nx,
                                 int ny,
                                 double sigma_cells,
                                 uint64_t seed) {
  const int radius = std::max(1, static_cast<int>(std::ceil(3 * sigma_cells)));
  std::vector<double> kernel(static_cast<size_t>(2 * radius + 1));
  double norm2 = 0;
  for (int i = -radius; i <= radius; ++i) {
    const double w = std::exp(-0.5 * i * i / (sigma_cells * sigma_cells));
    kernel[static_cast<size_t>(i + radius)] = w;
    norm2 += w * w;
  }
  for (double& w : kernel) w /= std::sqrt(norm2);
  const int px = nx + 2 * radius;
  const int py = ny + 2 * radius;
  internal::Rng rng(seed);
  std::vector<double> white(static_cast<size_t>(px) * py);
  for (double& v : white) v = rng.Normal();
  // Along x (keeping the padded rows), then along y.
  std::vector<double> rows(static_cast<size_t>(nx) * py, 0.0);
  for (int y = 0; y < py; ++y) {
    for (int x = 0; x < nx; ++x) {
      double acc = 0;
      for (int k = 0; k <= 2 * radius; ++k)
        acc += kernel[static_cast<size_t>(k)] *
               white[static_cast<size_t>(y) * px + x + k];
      rows[static_cast<size_t>(y) * nx + x] = acc;
    }
  }
  std::vector<float> out(static_cast<size_t>(nx) * ny);
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      double acc = 0;
      for (int k = 0; k <= 2 * radius; ++k)
        acc += kernel[static_cast<size_t>(k)] *
               rows[static_cast<size_t>(y + k) * nx + x];
      out[static_cast<size_t>(y) * nx + x] = static_cast<float>(acc);
    }
  }
  return out;
}

}  // namespace rfs::sim::internal
