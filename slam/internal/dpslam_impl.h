// DP-SLAM's filter state (DpSlam::Impl) and the helpers its parts share:
// dpslam.cc (scan intake and the step), dpslam_map.cc (the ancestry map),
// dpslam_scoring.cc (the likelihood), dpslam_proposal.cc (proposal and
// resampling). Private to slam/.
#ifndef RFS_SLAM_INTERNAL_DPSLAM_IMPL_H_
#define RFS_SLAM_INTERNAL_DPSLAM_IMPL_H_

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

#include "core/rigid.h"
#include "core/status.h"
#include "slam/dpslam.h"
#include "slam/internal/ancestry_map.h"

namespace rfs::slam::internal::dpslam {

inline double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - start)
      .count();
}

// Uniform and Gaussian draws that are the same on every standard library
// (std::mt19937_64's output is fixed by the standard; the distributions are
// not). Box-Muller, both halves used.
class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}
  // [0, 1), 53 random bits.
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1p-53; }
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = static_cast<double>((engine_() >> 11) + 1) * 0x1p-53;
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * std::numbers::pi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

// exp(x) for x <= 0, to about 2e-7 relative error: 2^(x log2 e) split into
// the nearest integer power (ldexp) and 2^f, |f| <= 1/2, by its Taylor
// series to degree 6 (remainder below (ln 2 / 2)^7 / 7! = 1.2e-7). The
// likelihood spends much of its time in exp; the map's probabilities need
// nothing like double precision, and the result is the same on every
// machine.
inline double ExpNonPositive(double x) {
  if (x < -700.0) return 0.0;
  const double t = x * 1.4426950408889634;  // log2(e)
  const double n = std::nearbyint(t);
  const double y = (t - n) * 0.6931471805599453;
  // 2^n built in the exponent bits (n in [-1010, 0]: a normal double).
  const double two_n = std::bit_cast<double>(
      static_cast<uint64_t>(static_cast<int64_t>(n) + 1023) << 52);
  const double p =
      1.0 +
      y * (1.0 +
           y * (0.5 + y * (1.0 / 6 + y * (1.0 / 24 +
                                          y * (1.0 / 120 + y * (1.0 / 720))))));
  return p * two_n;
}

// One beam as the filter uses it, in the laser frame; ranges in cells.
struct Beam {
  double cos_b = 0;
  double sin_b = 0;
  double range = 0;
  bool hit = false;
};

// Visits the cells a ray crosses between distances s0 and s1 from its origin
// (grid units; (c, s) a unit direction), in order: f(ix, iy, t_in, t_out)
// with the ray's distances at entering and leaving the cell, returning false
// to stop (Amanatides and Woo's traversal).
template <typename F>
inline void Traverse(
    double ox, double oy, double c, double s, double s0, double s1, F&& f) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const double x = ox + c * s0;
  const double y = oy + s * s0;
  int ix = static_cast<int>(std::floor(x));
  int iy = static_cast<int>(std::floor(y));
  const int step_x = c > 0 ? 1 : -1;
  const int step_y = s > 0 ? 1 : -1;
  const double delta_x = c != 0 ? 1.0 / std::abs(c) : kInf;
  const double delta_y = s != 0 ? 1.0 / std::abs(s) : kInf;
  double next_x = c > 0   ? s0 + (ix + 1 - x) * delta_x
                  : c < 0 ? s0 + (x - ix) * delta_x
                          : kInf;
  double next_y = s > 0   ? s0 + (iy + 1 - y) * delta_y
                  : s < 0 ? s0 + (y - iy) * delta_y
                          : kInf;
  double t = s0;
  while (true) {
    const double exit = std::min(std::min(next_x, next_y), s1);
    if (!f(ix, iy, t, exit)) return;
    if (exit >= s1) return;
    t = exit;
    if (next_x < next_y) {
      ix += step_x;
      next_x += delta_x;
    } else {
      iy += step_y;
      next_y += delta_y;
    }
  }
}

// A cell "has stopped rays" above this density per cell of traversed
// length: one stop over the first observation's prior_distance_m (4 cells)
// gives about 0.2; the prior is 0.0036, free space 0.
constexpr float kWallDensityPerCell = 0.1f;

}  // namespace rfs::slam::internal::dpslam

namespace rfs::slam {

struct DpSlam::Impl {
  using Beam = internal::dpslam::Beam;
  using Random = internal::dpslam::Random;

  struct Particle {
    Rigid2d map_T_base;
    int node = -1;
    double weight = 1;
    int children = 0;  // Samples it spawns at the next step.
  };
  struct Sample {
    Rigid2d map_T_base;
    int parent = 0;         // Particle index.
    int ordinal = 0;        // The parent's leaf ordinal this step.
    double lx = 0, ly = 0;  // Laser origin, grid units.
    double cos_l = 1, sin_l = 0;
    double log_w = 0;
    // kAdaptive: log of the parent's weight share; log_w starts here.
    double log_prior = 0;
    bool alive = true;
    // Its weight is final (an improved-proposal sample): not scored.
    bool weighted = false;
  };
  // The improved proposal of one particle: the Gaussian to draw from and
  // the samples' log weight.
  struct Proposal {
    bool ok = false;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // x, y, theta.
    Eigen::Matrix3d chol = Eigen::Matrix3d::Zero();  // Lower Cholesky.
    double log_eta = 0;
  };
  // What AddScan saw, for the trajectory.
  struct Record {
    Time t;
    int step = 0;         // The integrated step at or before this scan.
    Rigid2d step_T_here;  // Odometry motion since that step.
  };

  Impl(const DpSlamOptions& o, const Rigid2d& b_T_l)
      : options(o),
        base_T_laser(b_T_l),
        cells_per_m(1.0 / o.cell_size_m),
        map(MapOptions(o)) {}

  static internal::AncestryMap::Options MapOptions(const DpSlamOptions& o) {
    internal::AncestryMap::Options m;
    m.cell_size_m = o.cell_size_m;
    m.prior_density_per_cell = o.prior_stops_per_m * o.cell_size_m;
    m.prior_distance_cells = o.prior_distance_m / o.cell_size_m;
    m.window_half_cells = static_cast<int>(
        std::ceil((o.max_range_m + o.trace_past_range_m + o.window_margin_m) /
                  o.cell_size_m));
    m.max_abs_cell =
        static_cast<int64_t>(std::ceil(o.max_map_extent_m / o.cell_size_m));
    return m;
  }

  // The scan's beams in the laser frame at the scan's time stamp (its first
  // beam's); `motion` is the base's velocity for the sweep correction.
  std::vector<Beam> PrepareBeams(const Scan2d& scan,
                                 int& returns,
                                 const Rigid2d& base_velocity_per_s = {}) const;
  Rigid2d SampleMotion(const Rigid2d& from,
                       const Rigid2d& odom_step,
                       double scale,
                       double floor_scale,
                       Random& random) const;
  // log p(to | from, u) of the motion model SampleMotion draws from;
  // nullopt when a std is 0 (the proposal is then the odometry itself).
  std::optional<double> MotionLogDensity(const Rigid2d& from,
                                         const Rigid2d& u,
                                         const Rigid2d& to,
                                         double scale,
                                         double floor_scale) const;
  // The sum over beams of QuickLog / FullLog of a pose in the map of the
  // particle with this ordinal.
  Sample At(const Rigid2d& map_T_base, int ordinal) const;
  double QuickScore(const Rigid2d& map_T_base,
                    int ordinal,
                    const std::vector<Beam>& beams,
                    double widen = 1.0);
  double FullScore(const Rigid2d& map_T_base,
                   int ordinal,
                   const std::vector<Beam>& beams);
  // GMapping's matching score (ScanMatcher::score): each return's end
  // point scores exp(-d^2 / (2 range_std^2)), d its distance to the nearest
  // cell within kernel_cells that has stopped rays and has free space on
  // the beam's side (so that a wall is matched from the side it was seen
  // from); 0 when there is none.
  double EndpointScore(const Rigid2d& map_T_base,
                       int ordinal,
                       const std::vector<Beam>& beams,
                       int kernel_cells);
  Proposal ProposeByMatching(const Rigid2d& from,
                             int ordinal,
                             const Rigid2d& odom_step,
                             double scale,
                             double floor_scale,
                             const std::vector<Beam>& beams);
  // The steps of ProposeByMatching: the match, the kernel around it
  // (its log weights without the motion model's density), the Gaussian.
  struct KernelPoint {
    Rigid2d pose;
    Eigen::Vector3d x;  // pose, its angle not normalised.
    double log_w;
  };
  Rigid2d HillClimb(const Rigid2d& predicted,
                    int ordinal,
                    const std::vector<Beam>& beams);
  std::vector<KernelPoint> KernelAround(const Rigid2d& match,
                                        int ordinal,
                                        const std::vector<Beam>& beams);
  Proposal FitProposal(const std::vector<KernelPoint>& kernel) const;
  // `widen` scales the stretch and the range std (the scan matcher's
  // coarse levels: a wider basin).
  double QuickLog(const Sample& s, const Beam& b, double widen = 1.0);
  template <typename Lookup>
  double FullLog(const Sample& s, const Beam& b, Lookup&& density);
  Status DrawIntoMap(int node,
                     int parent_ordinal,
                     const Rigid2d& map_T_base,
                     const std::vector<Beam>& beams);
  // How many returns land within blind_overlap_radius_m of a cell that
  // has stopped rays in the map of `leaf`'s lineage, the scan taken at
  // map_T_base.
  int ReturnsOnMap(const std::vector<Beam>& beams,
                   const Rigid2d& map_T_base,
                   int leaf) const;
  Status Initialize(const std::vector<Beam>& beams, DpSlamStep& step);
  // One filter step: propose, score, resample, grow the ancestry (the
  // steps below, in this order).
  Status Integrate(const std::vector<Beam>& beams,
                   const Rigid2d& odom_step,
                   DpSlamStep& step);

  // The motion noise of an integrated step after `blind_scans` skipped ones.
  struct Noise {
    bool as_odometry = false;  // The stretch's odometry taken as it is.
    double scale = 1;
    double floor_scale = 1;
  };
  // The resampled generation: each sample's children at the next step
  // (drawn), its weight as a particle (next_weight), the samples that
  // become particles (kept, in sample order).
  struct Draws {
    std::vector<int> drawn;
    std::vector<double> next_weight;
    std::vector<size_t> kept;
  };
  // Numbers the lineages and centres the map cache on the predicted laser;
  // the particles' ordinals.
  StatusOr<std::vector<int>> NumberLineages(const Rigid2d& odom_step);
  Noise ScheduleNoise(const std::vector<Beam>& beams,
                      const Rigid2d& odom_step,
                      DpSlamStep& step);
  // Fills `samples`: each particle's share, by the motion model or its
  // improved proposal.
  void DrawSamples(const std::vector<Beam>& beams,
                   const Rigid2d& odom_step,
                   const std::vector<int>& ordinals,
                   const Noise& noise,
                   Random& random,
                   DpSlamStep& step);
  // Scores and culls the samples; their normalised weights (0 when culled).
  std::vector<double> ScoreSamples(const std::vector<Beam>& beams,
                                   DpSlamStep& step);
  void CullingPasses(const std::vector<Beam>& beams, bool quick);
  Draws Resample(const std::vector<double>& weight,
                 Random& random,
                 DpSlamStep& step) const;
  // The next generation's particles, their maps drawn; sets `best`.
  StatusOr<std::vector<Particle>> SpawnParticles(const std::vector<Beam>& beams,
                                                 const Draws& draws,
                                                 DpSlamStep& step);
  // Single-child chains merge into their top node.
  void MergeChains(std::vector<Particle>& next);

  DpSlamOptions options;
  Rigid2d base_T_laser;
  double cells_per_m;
  internal::AncestryMap map;
  std::vector<Particle> particles;
  std::vector<Sample> samples;
  std::vector<Record> records;
  int best = 0;
  int generation = 0;
  int blind_scans = 0;
  bool initialized = false;
  bool has_time = false;
  Time last_time;
  Rigid2d last_odom;     // Odometry at the previous scan.
  Rigid2d odom_at_step;  // Odometry at the last integrated step.
};

// LowLineTrace: the whole ray from the sensor, each cell's stopping
// probability (given the ray got there) weighted by the Gaussian of its
// distance from the measured range; normalised by the probability that the
// ray stops at all within the trace for a return, plus the probability of
// passing everything for a beam without one.
template <typename Lookup>
double DpSlam::Impl::FullLog(const Sample& s, const Beam& b, Lookup&& density) {
  const double c = s.cos_l * b.cos_b - s.sin_l * b.sin_b;
  const double sn = s.sin_l * b.cos_b + s.cos_l * b.sin_b;
  const double max_range = options.max_range_m * cells_per_m;
  const double cutoff = options.trace_past_range_m * cells_per_m;
  const double end = b.hit ? std::min(b.range + cutoff, max_range) : b.range;
  const double inv_two_var = 0.5 / (options.range_std_m * options.range_std_m *
                                    cells_per_m * cells_per_m);
  double remaining = 1.0, eval = 0.0;
  bool first = true;
  internal::dpslam::Traverse(
      s.lx, s.ly, c, sn, 0.0, end, [&](int ix, int iy, double t0, double t1) {
        if (first) {  // The sensor's own cell (LowLineTrace skips it).
          first = false;
          return true;
        }
        const double d = t1 - t0;
        if (d <= 0) return true;
        const float rho = density(ix, iy);
        if (rho <= 0) return true;
        const double p =
            remaining * (1.0 - internal::dpslam::ExpNonPositive(-rho * d));
        const double err = 0.5 * (t0 + t1) - b.range;
        if (std::abs(err) < cutoff) {
          eval +=
              p * internal::dpslam::ExpNonPositive(-err * err * inv_two_var);
        }
        remaining -= p;
        return remaining > 1e-12;
      });
  double value;
  if (!b.hit) {
    value = eval + remaining;
  } else {
    value = remaining >= 1.0 ? 0.0 : eval / (1.0 - remaining);
  }
  return std::log(std::max(value, options.min_beam_likelihood));
}

}  // namespace rfs::slam

#endif  // RFS_SLAM_INTERNAL_DPSLAM_IMPL_H_
