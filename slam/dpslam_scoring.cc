// DP-SLAM's observation model: the quick and full beam likelihoods, the
// matcher's endpoint score, and the culling passes that weigh the samples.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "slam/dpslam.h"
#include "slam/internal/dpslam_impl.h"

namespace rfs::slam {

using internal::dpslam::Beam;
using internal::dpslam::ExpNonPositive;
using internal::dpslam::kWallDensityPerCell;
using internal::dpslam::Traverse;

DpSlam::Impl::Sample DpSlam::Impl::At(const Rigid2d& map_T_base,
                                      int ordinal) const {
  Sample s;
  s.map_T_base = map_T_base;
  s.ordinal = ordinal;
  const Rigid2d laser = map_T_base * base_T_laser;
  s.lx = laser.x() * cells_per_m;
  s.ly = laser.y() * cells_per_m;
  s.cos_l = std::cos(laser.theta());
  s.sin_l = std::sin(laser.theta());
  return s;
}

double DpSlam::Impl::QuickScore(const Rigid2d& map_T_base,
                                int ordinal,
                                const std::vector<Beam>& beams,
                                double widen) {
  const Sample s = At(map_T_base, ordinal);
  double total = 0;
  for (const Beam& b : beams) total += QuickLog(s, b, widen);
  return total;
}

double DpSlam::Impl::FullScore(const Rigid2d& map_T_base,
                               int ordinal,
                               const std::vector<Beam>& beams) {
  const Sample s = At(map_T_base, ordinal);
  double total = 0;
  for (const Beam& b : beams) {
    total += FullLog(
        s, b, [&](int ix, int iy) { return map.Density(ix, iy, ordinal); });
  }
  return total;
}

double DpSlam::Impl::EndpointScore(const Rigid2d& map_T_base,
                                   int ordinal,
                                   const std::vector<Beam>& beams,
                                   int kernel_cells) {
  const Sample s = At(map_T_base, ordinal);
  const double sigma = options.range_std_m * cells_per_m;
  const double inv_two_var = 0.5 / (sigma * sigma);
  double total = 0;
  const size_t stride =
      static_cast<size_t>(options.scan_match.match_beam_stride);
  for (size_t k = 0; k < beams.size(); k += stride) {
    const Beam& b = beams[k];
    if (!b.hit) continue;
    const double c = s.cos_l * b.cos_b - s.sin_l * b.sin_b;
    const double sn = s.sin_l * b.cos_b + s.cos_l * b.sin_b;
    const double ex = s.lx + b.range * c, ey = s.ly + b.range * sn;
    const int ix = static_cast<int>(std::floor(ex));
    const int iy = static_cast<int>(std::floor(ey));
    const int fx = static_cast<int>(std::floor(ex - c));
    const int fy = static_cast<int>(std::floor(ey - sn));
    double best = std::numeric_limits<double>::infinity();
    for (int dy = -kernel_cells; dy <= kernel_cells; ++dy) {
      for (int dx = -kernel_cells; dx <= kernel_cells; ++dx) {
        if (map.Density(ix + dx, iy + dy, ordinal) < kWallDensityPerCell ||
            map.Density(fx + dx, fy + dy, ordinal) >= kWallDensityPerCell) {
          continue;
        }
        const double ddx = ix + dx + 0.5 - ex, ddy = iy + dy + 0.5 - ey;
        best = std::min(best, ddx * ddx + ddy * ddy);
      }
    }
    if (std::isfinite(best)) total += ExpNonPositive(-best * inv_two_var);
  }
  return total;
}
// QuickScore: the beam's likelihood from just before to just past its
// measured range, as if the ray reached the start of that stretch.
double DpSlam::Impl::QuickLog(const Sample& s, const Beam& b, double widen) {
  if (!b.hit) return 0.0;
  const double c = s.cos_l * b.cos_b - s.sin_l * b.sin_b;
  const double sn = s.sin_l * b.cos_b + s.cos_l * b.sin_b;
  const double before = widen * options.quick_before_m * cells_per_m;
  const double after = widen * options.quick_after_m * cells_per_m;
  const double s0 = std::max(0.0, b.range - before);
  const double inv_two_var =
      0.5 / (widen * widen * options.range_std_m * options.range_std_m *
             cells_per_m * cells_per_m);
  double remaining = 1.0, eval = 0.0;
  Traverse(s.lx,
           s.ly,
           c,
           sn,
           s0,
           b.range + after,
           [&](int ix, int iy, double t0, double t1) {
             const double d = t1 - t0;
             if (d <= 0) return true;
             const float rho = map.Density(ix, iy, s.ordinal);
             if (rho <= 0) return true;
             const double p = remaining * (1.0 - ExpNonPositive(-rho * d));
             const double err = 0.5 * (t0 + t1) - b.range;
             eval += p * ExpNonPositive(-err * err * inv_two_var);
             remaining -= p;
             return remaining > 1e-12;
           });
  const double value = remaining >= 1.0 ? 0.0 : eval / (1.0 - remaining);
  return std::log(std::max(value, options.min_beam_likelihood));
}

// Scoring in interleaved passes over the beams, culling after each pass
// the samples more than culling_log_threshold below the best: first on the
// stretch around each measured range (QuickScore), then the survivors on
// whole rays (CheckScore).
std::vector<double> DpSlam::Impl::ScoreSamples(const std::vector<Beam>& beams,
                                               DpSlamStep& step) {
  CullingPasses(beams, true);
  int alive = 0;
  for (Sample& s : samples) {
    if (!s.weighted) s.log_w = s.log_prior;
    alive += s.alive ? 1 : 0;
  }
  step.quick_survivors = alive;
  CullingPasses(beams, false);
  if (options.likelihood_exponent != 1.0) {
    for (Sample& s : samples) {
      if (s.weighted) continue;  // Tempered when drawn.
      s.log_w =
          s.log_prior + options.likelihood_exponent * (s.log_w - s.log_prior);
    }
  }
  double best_log = -std::numeric_limits<double>::infinity();
  alive = 0;
  for (const Sample& s : samples) {
    if (!s.alive) continue;
    ++alive;
    best_log = std::max(best_log, s.log_w);
  }
  step.survivors = alive;
  std::vector<double> weight(samples.size(), 0.0);
  double total = 0, total_sq = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!samples[i].alive) continue;
    weight[i] = std::exp(samples[i].log_w - best_log);
    total += weight[i];
  }
  for (double& w : weight) {
    w /= total;
    total_sq += w * w;
  }
  step.effective_particles = total_sq > 0 ? 1.0 / total_sq : 0.0;
  return weight;
}

void DpSlam::Impl::CullingPasses(const std::vector<Beam>& beams, bool quick) {
  const int passes = options.culling_passes;
  const int nbeams = static_cast<int>(beams.size());
  for (int p = 0; p < passes; ++p) {
    double best_log = -std::numeric_limits<double>::infinity();
    for (Sample& s : samples) {
      if (!s.alive || s.weighted) continue;
      for (int k = p; k < nbeams; k += passes) {
        s.log_w +=
            quick ? QuickLog(s, beams[static_cast<size_t>(k)])
                  : FullLog(
                        s, beams[static_cast<size_t>(k)], [&](int ix, int iy) {
                          return map.Density(ix, iy, s.ordinal);
                        });
      }
      best_log = std::max(best_log, s.log_w);
    }
    for (Sample& s : samples) {
      if (s.alive && !s.weighted &&
          s.log_w < best_log - options.culling_log_threshold) {
        s.alive = false;
      }
    }
  }
}

StatusOr<double> DpSlam::ScanLogLikelihood(const Scan2d& scan,
                                           const Rigid2d& map_T_base) const {
  const Impl& m = *impl_;
  if (m.particles.empty()) {
    return FailedPreconditionError("DP-SLAM has no scan yet");
  }
  if (!(scan.angle_increment_rad > 0)) {
    return InvalidArgumentError("angle_increment_rad must be positive");
  }
  int returns = 0;
  const std::vector<Beam> beams = m.PrepareBeams(scan, returns);
  Impl::Sample s;
  const Rigid2d laser = map_T_base * m.base_T_laser;
  s.lx = laser.x() * m.cells_per_m;
  s.ly = laser.y() * m.cells_per_m;
  s.cos_l = std::cos(laser.theta());
  s.sin_l = std::sin(laser.theta());
  const int leaf = m.particles[static_cast<size_t>(m.best)].node;
  double total = 0;
  for (const Beam& b : beams) {
    total += const_cast<Impl&>(m).FullLog(
        s, b, [&](int ix, int iy) { return m.map.LeafDensity(ix, iy, leaf); });
  }
  return total;
}

}  // namespace rfs::slam
