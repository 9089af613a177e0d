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

double ShadowingField::At(const Eigen::Vector2d& p) const {
  const double gx = std::clamp((p.x() - origin_m.x()) / cell_m, 0.0, nx - 1.0);
  const double gy = std::clamp((p.y() - origin_m.y()) / cell_m, 0.0, ny - 1.0);
  const int x0 = std::min(static_cast<int>(gx), nx - 2);
  const int y0 = std::min(static_cast<int>(gy), ny - 2);
  const double ax = gx - x0;
  const double ay = gy - y0;
  auto at = [&](int x, int y) {
    return static_cast<double>(values_db[static_cast<size_t>(y) * nx + x]);
  };
  return (1 - ax) * (1 - ay) * at(x0, y0) + ax * (1 - ay) * at(x0 + 1, y0) +
         (1 - ax) * ay * at(x0, y0 + 1) + ax * ay * at(x0 + 1, y0 + 1);
}

ShadowingField MakeShadowingField(const Eigen::Vector2d& lo,
                                  const Eigen::Vector2d& hi,
                                  double cell,
                                  double correlation_m,
                                  double std_db,
                                  uint64_t seed) {
  ShadowingField f;
  f.origin_m = lo;
  f.cell_m = cell;
  f.nx = static_cast<int>(std::ceil((hi.x() - lo.x()) / cell)) + 1;
  f.ny = static_cast<int>(std::ceil((hi.y() - lo.y()) / cell)) + 1;
  f.values_db = GaussianField(f.nx, f.ny, correlation_m / (2 * cell), seed);
  for (float& v : f.values_db) v = static_cast<float>(v * std_db);
  return f;
}

}  // namespace rfs::sim::internal
