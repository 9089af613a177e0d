#include "slam/dpslam.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <utility>

#include "slam/internal/ancestry_map.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

constexpr double kPi = std::numbers::pi;
// DP-SLAM 0.1.1 counts its motion model in grid cells of 1/35 m.
constexpr double kDpSlamCellsPerM = 35.0;

double MsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now() - start)
      .count();
}

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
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
    spare_ = r * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

Status Positive(double value, const char* field) {
  if (!(value > 0) || !std::isfinite(value)) {
    return InvalidArgumentError("must be positive and finite", field);
  }
  return Status::Ok();
}
Status NonNegative(double value, const char* field) {
  if (!(value >= 0) || !std::isfinite(value)) {
    return InvalidArgumentError("must be non-negative and finite", field);
  }
  return Status::Ok();
}
Status FiniteAxis(const CdtAxis& a, const char* field) {
  if (!std::isfinite(a.mean_per_m) || !std::isfinite(a.mean_per_rad) ||
      !(a.std_per_m >= 0) || !(a.std_per_rad >= 0) || !(a.min_std >= 0) ||
      !std::isfinite(a.std_per_m) || !std::isfinite(a.std_per_rad) ||
      !std::isfinite(a.min_std)) {
    return InvalidArgumentError(
        "means must be finite and stds non-negative and finite", field);
  }
  return Status::Ok();
}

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

// The odometry-noise model's standard deviations (translation m, rotation
// rad) for a step of `dist` metres and `dtheta` radians: each grows with
// the motion and is floored, the floors scaled by floor_scale.
std::pair<double, double> OdometryNoiseStds(const DpSlamMotionOptions& m,
                                            double dist,
                                            double dtheta,
                                            double scale,
                                            double floor_scale) {
  return {scale * std::max(m.alpha3_m_per_m * dist +
                               m.alpha4_m_per_rad * std::abs(dtheta),
                           floor_scale * m.min_translation_std_m),
          scale * std::max(m.alpha1_rad_per_rad * std::abs(dtheta) +
                               m.alpha2_rad_per_m * dist,
                           floor_scale * m.min_rotation_std_rad)};
}

}  // namespace

std::string_view DpSlamMotionModelName(DpSlamMotionModelKind kind) {
  return kind == DpSlamMotionModelKind::kLearnedCdt ? "learned-cdt"
                                                    : "odometry-noise";
}

std::string_view DpSlamStepKindName(DpSlamStepKind kind) {
  switch (kind) {
    case DpSlamStepKind::kInitialized:
      return "initialized";
    case DpSlamStepKind::kIntegrated:
      return "integrated";
    case DpSlamStepKind::kSkippedSmallMotion:
      return "skipped-small-motion";
    case DpSlamStepKind::kSkippedSparse:
      return "skipped-sparse";
  }
  return "?";
}

std::string_view DpSlamProposalName(DpSlamProposal proposal) {
  return proposal == DpSlamProposal::kScanMatch ? "scan-match" : "odometry";
}

StatusOr<DpSlamProposal> ParseDpSlamProposal(std::string_view text) {
  if (text == "odometry") return DpSlamProposal::kOdometry;
  if (text == "scan-match") return DpSlamProposal::kScanMatch;
  return InvalidArgumentError(
      "'" + std::string(text) + "' is not odometry or scan-match", "proposal");
}

std::string_view DpSlamResamplingName(DpSlamResampling resampling) {
  return resampling == DpSlamResampling::kAdaptive ? "adaptive" : "every-step";
}

StatusOr<DpSlamResampling> ParseDpSlamResampling(std::string_view text) {
  if (text == "every-step") return DpSlamResampling::kEveryStep;
  if (text == "adaptive") return DpSlamResampling::kAdaptive;
  return InvalidArgumentError(
      "'" + std::string(text) + "' is not every-step or adaptive",
      "resampling");
}

Status DpSlamScanMatchOptions::Validate() const {
  RFS_RETURN_IF_ERROR(
      Positive(start_step_m, "DpSlamScanMatchOptions.start_step_m"));
  RFS_RETURN_IF_ERROR(
      Positive(start_step_rad, "DpSlamScanMatchOptions.start_step_rad"));
  if (refinements < 0 || refinements > 20) {
    return InvalidArgumentError("must be within [0, 20]",
                                "DpSlamScanMatchOptions.refinements");
  }
  if (max_evaluations < 1 || max_evaluations > 100000) {
    return InvalidArgumentError("must be within [1, 100000]",
                                "DpSlamScanMatchOptions.max_evaluations");
  }
  if (match_beam_stride < 1 || match_beam_stride > 100) {
    return InvalidArgumentError("must be within [1, 100]",
                                "DpSlamScanMatchOptions.match_beam_stride");
  }
  RFS_RETURN_IF_ERROR(
      Positive(max_correction_m, "DpSlamScanMatchOptions.max_correction_m"));
  RFS_RETURN_IF_ERROR(Positive(max_correction_rad,
                               "DpSlamScanMatchOptions.max_correction_rad"));
  RFS_RETURN_IF_ERROR(
      Positive(kernel_xy_m, "DpSlamScanMatchOptions.kernel_xy_m"));
  RFS_RETURN_IF_ERROR(
      Positive(kernel_theta_rad, "DpSlamScanMatchOptions.kernel_theta_rad"));
  RFS_RETURN_IF_ERROR(
      NonNegative(min_std_m, "DpSlamScanMatchOptions.min_std_m"));
  RFS_RETURN_IF_ERROR(
      NonNegative(min_std_rad, "DpSlamScanMatchOptions.min_std_rad"));
  return Status::Ok();
}

DpSlamMotionOptions AtrvJrMotion() {
  DpSlamMotionOptions m;
  m.kind = DpSlamMotionModelKind::kLearnedCdt;
  const double k = kDpSlamCellsPerM;
  // low.c's coefficients: X_D multiplies cells (m per m after conversion),
  // X_T radians (cells per rad: divided by 35 for metres), T_D rad per cell
  // (times 35 for rad per m).
  m.c = {-0.0107, 0.0061 / k, 0.0630, 2.2992 / k, 0.8 / k};
  m.d = {0.9577, -0.1731 / k, 0.1560, 1.9924 / k, 0.8 / k};
  m.t = {-0.0003 * k, 0.9437, 0.0008 * k, 0.1405, 0.10};
  return m;
}

Status DpSlamMotionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(NonNegative(alpha1_rad_per_rad,
                                  "DpSlamMotionOptions.alpha1_rad_per_rad"));
  RFS_RETURN_IF_ERROR(
      NonNegative(alpha2_rad_per_m, "DpSlamMotionOptions.alpha2_rad_per_m"));
  RFS_RETURN_IF_ERROR(
      NonNegative(alpha3_m_per_m, "DpSlamMotionOptions.alpha3_m_per_m"));
  RFS_RETURN_IF_ERROR(
      NonNegative(alpha4_m_per_rad, "DpSlamMotionOptions.alpha4_m_per_rad"));
  RFS_RETURN_IF_ERROR(NonNegative(min_translation_std_m,
                                  "DpSlamMotionOptions.min_translation_std_m"));
  RFS_RETURN_IF_ERROR(NonNegative(min_rotation_std_rad,
                                  "DpSlamMotionOptions.min_rotation_std_rad"));
  RFS_RETURN_IF_ERROR(FiniteAxis(c, "DpSlamMotionOptions.c"));
  RFS_RETURN_IF_ERROR(FiniteAxis(d, "DpSlamMotionOptions.d"));
  RFS_RETURN_IF_ERROR(FiniteAxis(t, "DpSlamMotionOptions.t"));
  RFS_RETURN_IF_ERROR(
      NonNegative(noise_scale, "DpSlamMotionOptions.noise_scale"));
  return Status::Ok();
}

Status DpSlamOptions::Validate() const {
  if (particles < 1 || particles > 10000) {
    return InvalidArgumentError("must be within [1, 10000]",
                                "DpSlamOptions.particles");
  }
  if (samples_per_particle < 1 || samples_per_particle > 1000) {
    return InvalidArgumentError("must be within [1, 1000]",
                                "DpSlamOptions.samples_per_particle");
  }
  if (survivor_draws_per_particle < 1) {
    return InvalidArgumentError("must be at least 1",
                                "DpSlamOptions.survivor_draws_per_particle");
  }
  RFS_RETURN_IF_ERROR(Positive(cell_size_m, "DpSlamOptions.cell_size_m"));
  if (cell_size_m < 0.005 || cell_size_m > 1.0) {
    return InvalidArgumentError("must be within [0.005, 1] m",
                                "DpSlamOptions.cell_size_m");
  }
  RFS_RETURN_IF_ERROR(Positive(max_range_m, "DpSlamOptions.max_range_m"));
  if (max_range_m / cell_size_m > 20000) {
    return InvalidArgumentError("spans more than 20000 cells",
                                "DpSlamOptions.max_range_m");
  }
  RFS_RETURN_IF_ERROR(NonNegative(min_range_m, "DpSlamOptions.min_range_m"));
  if (min_range_m >= max_range_m) {
    return InvalidArgumentError("must be below max_range_m",
                                "DpSlamOptions.min_range_m");
  }
  if (margin_beams < 0) {
    return InvalidArgumentError("must not be negative",
                                "DpSlamOptions.margin_beams");
  }
  if (!(sweep_time_s_per_rad >= 0) || !(sweep_time_s_per_rad < 1)) {
    return InvalidArgumentError("must be within [0, 1) s/rad",
                                "DpSlamOptions.sweep_time_s_per_rad");
  }
  if (beam_stride < 1) {
    return InvalidArgumentError("must be at least 1",
                                "DpSlamOptions.beam_stride");
  }
  if (!(min_beam_spacing_rad >= 0) || !(min_beam_spacing_rad < 1)) {
    return InvalidArgumentError("must be within [0, 1) rad",
                                "DpSlamOptions.min_beam_spacing_rad");
  }
  RFS_RETURN_IF_ERROR(Positive(range_std_m, "DpSlamOptions.range_std_m"));
  if (!(min_beam_likelihood > 0) || !(min_beam_likelihood < 1)) {
    return InvalidArgumentError("must be within (0, 1)",
                                "DpSlamOptions.min_beam_likelihood");
  }
  RFS_RETURN_IF_ERROR(
      Positive(trace_past_range_m, "DpSlamOptions.trace_past_range_m"));
  RFS_RETURN_IF_ERROR(
      NonNegative(quick_before_m, "DpSlamOptions.quick_before_m"));
  RFS_RETURN_IF_ERROR(Positive(quick_after_m, "DpSlamOptions.quick_after_m"));
  if (culling_passes < 1 || culling_passes > 64) {
    return InvalidArgumentError("must be within [1, 64]",
                                "DpSlamOptions.culling_passes");
  }
  RFS_RETURN_IF_ERROR(
      Positive(culling_log_threshold, "DpSlamOptions.culling_log_threshold"));
  RFS_RETURN_IF_ERROR(
      NonNegative(prior_stops_per_m, "DpSlamOptions.prior_stops_per_m"));
  RFS_RETURN_IF_ERROR(
      Positive(prior_distance_m, "DpSlamOptions.prior_distance_m"));
  RFS_RETURN_IF_ERROR(NonNegative(min_travel_m, "DpSlamOptions.min_travel_m"));
  RFS_RETURN_IF_ERROR(NonNegative(min_turn_rad, "DpSlamOptions.min_turn_rad"));
  if (min_returns < 0) {
    return InvalidArgumentError("must not be negative",
                                "DpSlamOptions.min_returns");
  }
  RFS_RETURN_IF_ERROR(
      NonNegative(blind_noise_growth, "DpSlamOptions.blind_noise_growth"));
  if (!(max_blind_noise_scale >= 1) || !std::isfinite(max_blind_noise_scale)) {
    return InvalidArgumentError("must be at least 1 and finite",
                                "DpSlamOptions.max_blind_noise_scale");
  }
  RFS_RETURN_IF_ERROR(NonNegative(blind_overlap_radius_m,
                                  "DpSlamOptions.blind_overlap_radius_m"));
  if (blind_overlap_radius_m / cell_size_m > 64) {
    return InvalidArgumentError("spans more than 64 cells",
                                "DpSlamOptions.blind_overlap_radius_m");
  }
  if (sparse_min_returns_on_map < 0) {
    return InvalidArgumentError("must not be negative",
                                "DpSlamOptions.sparse_min_returns_on_map");
  }
  if (min_overlap_returns < 0) {
    return InvalidArgumentError("must not be negative",
                                "DpSlamOptions.min_overlap_returns");
  }
  RFS_RETURN_IF_ERROR(motion.Validate());
  RFS_RETURN_IF_ERROR(scan_match.Validate());
  if (!(resample_threshold > 0) || !(resample_threshold <= 1)) {
    return InvalidArgumentError("must be within (0, 1]",
                                "DpSlamOptions.resample_threshold");
  }
  RFS_RETURN_IF_ERROR(
      NonNegative(window_margin_m, "DpSlamOptions.window_margin_m"));
  if ((max_range_m + trace_past_range_m + window_margin_m) / cell_size_m >
      4096) {
    return InvalidArgumentError(
        "max_range_m + trace_past_range_m + window_margin_m spans more than "
        "4096 cells",
        "DpSlamOptions.window_margin_m");
  }
  RFS_RETURN_IF_ERROR(
      Positive(max_map_extent_m, "DpSlamOptions.max_map_extent_m"));
  if (max_map_extent_m / cell_size_m > 1e8) {
    return InvalidArgumentError("spans more than 1e8 cells",
                                "DpSlamOptions.max_map_extent_m");
  }
  if (!std::isfinite(initial_map_T_base.x()) ||
      !std::isfinite(initial_map_T_base.y()) ||
      !std::isfinite(initial_map_T_base.theta())) {
    return InvalidArgumentError("must be finite",
                                "DpSlamOptions.initial_map_T_base");
  }
  return Status::Ok();
}

// ---------------------------------------------------------------- filter

struct DpSlam::Impl {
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
  Status Integrate(const std::vector<Beam>& beams,
                   const Rigid2d& odom_step,
                   DpSlamStep& step);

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

std::vector<Beam> DpSlam::Impl::PrepareBeams(
    const Scan2d& scan,
    int& returns,
    const Rigid2d& base_velocity_per_s) const {
  std::vector<Beam> beams;
  returns = 0;
  double max_range = options.max_range_m;
  if (scan.max_range_m > 0) max_range = std::min(max_range, scan.max_range_m);
  const int n = static_cast<int>(scan.ranges_m.size());
  beams.reserve(static_cast<size_t>(n / options.beam_stride + 1));
  const bool sweep = options.sweep_time_s_per_rad > 0;
  const Rigid2d laser_T_base = base_T_laser.inverse();
  double last_bearing = -std::numeric_limits<double>::infinity();
  for (int i = options.margin_beams; i < n - options.margin_beams;
       i += options.beam_stride) {
    double bearing = scan.angle_min_rad + i * scan.angle_increment_rad;
    // A small tolerance, so that 0.5-degree beams at 1-degree spacing keep
    // every second one despite rounding.
    if (bearing - last_bearing < options.min_beam_spacing_rad - 1e-9) continue;
    double r = scan.ranges_m[static_cast<size_t>(i)];
    if (!std::isfinite(r) || r <= 0 || r < options.min_range_m) continue;
    last_bearing = bearing;
    Beam b;
    b.hit = r < max_range;
    if (!b.hit) r = max_range;
    if (sweep && b.hit) {
      // Where the beam's return lies in the laser frame of the first beam:
      // the base moved for tau along its velocity (a straight step and a
      // turn, second-order accurate over the 0.1 s of a sweep).
      const double tau =
          (bearing - scan.angle_min_rad) * options.sweep_time_s_per_rad;
      const Rigid2d moved(base_velocity_per_s.x() * tau,
                          base_velocity_per_s.y() * tau,
                          base_velocity_per_s.theta() * tau);
      const Eigen::Vector2d p =
          laser_T_base * moved * base_T_laser *
          Eigen::Vector2d(r * std::cos(bearing), r * std::sin(bearing));
      bearing = std::atan2(p.y(), p.x());
      r = std::min(p.norm(), max_range);
    }
    b.cos_b = std::cos(bearing);
    b.sin_b = std::sin(bearing);
    b.range = r * cells_per_m;
    returns += b.hit ? 1 : 0;
    beams.push_back(b);
  }
  return beams;
}

Rigid2d DpSlam::Impl::SampleMotion(const Rigid2d& from,
                                   const Rigid2d& u,
                                   double scale,
                                   double floor_scale,
                                   Random& random) const {
  const DpSlamMotionOptions& m = options.motion;
  const double dtheta = u.theta();
  const double dist = u.translation().norm();
  if (m.kind == DpSlamMotionModelKind::kOdometryNoise) {
    const auto [sigma_trans, sigma_rot] =
        OdometryNoiseStds(m, dist, dtheta, scale, floor_scale);
    const double nx = random.Gaussian();
    const double ny = random.Gaussian();
    const double nt = random.Gaussian();
    return from * Rigid2d(u.x() + sigma_trans * nx,
                          u.y() + sigma_trans * ny,
                          dtheta + sigma_rot * nt);
  }
  // Learned C/D/T: the travelled distance is signed by the direction of
  // travel (DP-SLAM's robot only drives forward; a backward step is a
  // negative D_o here).
  const double d_o = u.x() >= 0 ? dist : -dist;
  auto draw = [&](const CdtAxis& a) {
    const double mean = a.mean_per_m * d_o + a.mean_per_rad * dtheta;
    const double sd =
        std::max(a.std_per_m * std::abs(d_o) + a.std_per_rad * std::abs(dtheta),
                 floor_scale * a.min_std);
    return mean + scale * sd * random.Gaussian();
  };
  const double c = draw(m.c);
  const double d = draw(m.d);
  const double t = draw(m.t);
  const double mid = from.theta() + 0.5 * t;
  const double cm = std::cos(mid), sm = std::sin(mid);
  return Rigid2d(
      from.x() + d * cm - c * sm, from.y() + d * sm + c * cm, from.theta() + t);
}

std::optional<double> DpSlam::Impl::MotionLogDensity(const Rigid2d& from,
                                                     const Rigid2d& u,
                                                     const Rigid2d& to,
                                                     double scale,
                                                     double floor_scale) const {
  const DpSlamMotionOptions& m = options.motion;
  const auto log_normal = [](double x, double sd) {
    return -0.5 * x * x / (sd * sd) - std::log(sd) - 0.9189385332046727;
  };
  const double dtheta = u.theta();
  const double dist = u.translation().norm();
  if (m.kind == DpSlamMotionModelKind::kOdometryNoise) {
    const auto [sigma_trans, sigma_rot] =
        OdometryNoiseStds(m, dist, dtheta, scale, floor_scale);
    if (!(sigma_rot > 0) || !(sigma_trans > 0)) return std::nullopt;
    const Rigid2d noisy = from.inverse() * to;
    return log_normal(noisy.x() - u.x(), sigma_trans) +
           log_normal(noisy.y() - u.y(), sigma_trans) +
           log_normal(NormalizeAngle(noisy.theta() - dtheta), sigma_rot);
  }
  // The learned model's C, D, T of the motion from `from` to `to`.
  const double d_o = u.x() >= 0 ? dist : -dist;
  const double t = NormalizeAngle(to.theta() - from.theta());
  const double mid = from.theta() + 0.5 * t;
  const double dx = to.x() - from.x(), dy = to.y() - from.y();
  const double d = dx * std::cos(mid) + dy * std::sin(mid);
  const double c = -dx * std::sin(mid) + dy * std::cos(mid);
  double total = 0;
  for (const auto& [value, a] :
       {std::pair{c, m.c}, std::pair{d, m.d}, std::pair{t, m.t}}) {
    const double mean = a.mean_per_m * d_o + a.mean_per_rad * dtheta;
    const double sd = scale * std::max(a.std_per_m * std::abs(d_o) +
                                           a.std_per_rad * std::abs(dtheta),
                                       floor_scale * a.min_std);
    if (!(sd > 0)) return std::nullopt;
    total += log_normal(value - mean, sd);
  }
  return total;
}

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

// A cell "has stopped rays" above this density per cell of traversed
// length: one stop over the first observation's prior_distance_m (4 cells)
// gives about 0.2; the prior is 0.0036, free space 0.
constexpr float kWallDensityPerCell = 0.1f;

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

// Grisetti et al. 2007, section IV: match, kernel, Gaussian, weight.
DpSlam::Impl::Proposal DpSlam::Impl::ProposeByMatching(
    const Rigid2d& from,
    int ordinal,
    const Rigid2d& odom_step,
    double scale,
    double floor_scale,
    const std::vector<Beam>& beams) {
  const DpSlamScanMatchOptions& o = options.scan_match;
  Proposal out;
  const Rigid2d predicted = from * odom_step;
  // Hill climbing on GMapping's score, coarse to fine: the first level
  // searches the walls in a wider kernel (2 cells, GMapping's kernelSize 1
  // after it) for a basin that reaches them from a poor prediction.
  Rigid2d best = predicted;
  double best_score = 0;
  int evaluations = 0;
  double step_m = o.start_step_m, step_rad = o.start_step_rad;
  for (int level = 0; level <= o.refinements; ++level) {
    const int kernel = level == 0 ? 2 : 1;
    best_score = EndpointScore(best, ordinal, beams, kernel);
    ++evaluations;
    bool improved = true;
    while (improved && evaluations < o.max_evaluations) {
      improved = false;
      const Rigid2d center = best;
      for (int move = 0; move < 6 && evaluations < o.max_evaluations; ++move) {
        const double sign = move % 2 == 0 ? 1.0 : -1.0;
        const int axis = move / 2;
        // Moves along the robot's own axes, as GMapping's.
        const Rigid2d delta(axis == 0 ? sign * step_m : 0.0,
                            axis == 1 ? sign * step_m : 0.0,
                            axis == 2 ? sign * step_rad : 0.0);
        const Rigid2d candidate = center * delta;
        const double score = EndpointScore(candidate, ordinal, beams, kernel);
        ++evaluations;
        if (score > best_score) {
          best_score = score;
          best = candidate;
          improved = true;
        }
      }
    }
    step_m *= 0.5;
    step_rad *= 0.5;
  }
  const Rigid2d correction = predicted.inverse() * best;
  if (correction.translation().norm() > o.max_correction_m ||
      std::abs(correction.theta()) > o.max_correction_rad) {
    return out;
  }
  // The kernel around the match: the full trace's likelihood at the match,
  // the QuickScore's shape around it, the motion model's density.
  const double full_at_best = FullScore(best, ordinal, beams);
  const double quick_at_best = QuickScore(best, ordinal, beams);
  struct KernelPoint {
    Eigen::Vector3d x;
    double log_w;
  };
  std::vector<KernelPoint> kernel;
  kernel.reserve(27);
  double max_log = -std::numeric_limits<double>::infinity();
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      for (int k = -1; k <= 1; ++k) {
        const Rigid2d x(best.x() + i * o.kernel_xy_m,
                        best.y() + j * o.kernel_xy_m,
                        best.theta() + k * o.kernel_theta_rad);
        const double quick = i == 0 && j == 0 && k == 0
                                 ? quick_at_best
                                 : QuickScore(x, ordinal, beams);
        const std::optional<double> motion =
            MotionLogDensity(from, odom_step, x, scale, floor_scale);
        if (!motion) return out;
        const double lw = full_at_best + (quick - quick_at_best) + *motion;
        kernel.push_back(
            {Eigen::Vector3d(x.x(),
                             best.y() + j * o.kernel_xy_m,
                             best.theta() + k * o.kernel_theta_rad),
             lw});
        max_log = std::max(max_log, lw);
      }
    }
  }
  double eta = 0;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const KernelPoint& p : kernel) {
    const double w = std::exp(p.log_w - max_log);
    eta += w;
    mean += w * p.x;
  }
  mean /= eta;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const KernelPoint& p : kernel) {
    const double w = std::exp(p.log_w - max_log) / eta;
    const Eigen::Vector3d d = p.x - mean;
    cov += w * d * d.transpose();
  }
  cov(0, 0) += o.min_std_m * o.min_std_m;
  cov(1, 1) += o.min_std_m * o.min_std_m;
  cov(2, 2) += o.min_std_rad * o.min_std_rad;
  const Eigen::LLT<Eigen::Matrix3d> llt(cov);
  if (llt.info() != Eigen::Success) return out;
  out.ok = true;
  out.mean = mean;
  out.chol = llt.matrixL();
  // eta times the kernel's cell volume: the Riemann sum of the integral of
  // p(z | x) p(x | x_{t-1}, u), comparable with a motion-model sample's
  // likelihood (its one-sample estimate).
  out.log_eta = max_log + std::log(eta) +
                std::log(o.kernel_xy_m * o.kernel_xy_m * o.kernel_theta_rad);
  return out;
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
  Traverse(
      s.lx, s.ly, c, sn, 0.0, end, [&](int ix, int iy, double t0, double t1) {
        if (first) {  // The sensor's own cell (LowLineTrace skips it).
          first = false;
          return true;
        }
        const double d = t1 - t0;
        if (d <= 0) return true;
        const float rho = density(ix, iy);
        if (rho <= 0) return true;
        const double p = remaining * (1.0 - ExpNonPositive(-rho * d));
        const double err = 0.5 * (t0 + t1) - b.range;
        if (std::abs(err) < cutoff) {
          eval += p * ExpNonPositive(-err * err * inv_two_var);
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

Status DpSlam::Impl::DrawIntoMap(int node,
                                 int parent_ordinal,
                                 const Rigid2d& map_T_base,
                                 const std::vector<Beam>& beams) {
  const Rigid2d map_T_laser = map_T_base * base_T_laser;
  const double lx = map_T_laser.x() * cells_per_m;
  const double ly = map_T_laser.y() * cells_per_m;
  const double cl = std::cos(map_T_laser.theta());
  const double sl = std::sin(map_T_laser.theta());
  map.BeginParticleUpdate(node, parent_ordinal);
  Status status = Status::Ok();
  for (const Beam& b : beams) {
    const double c = cl * b.cos_b - sl * b.sin_b;
    const double s = sl * b.cos_b + cl * b.sin_b;
    Traverse(
        lx, ly, c, s, 0.0, b.range, [&](int ix, int iy, double t0, double t1) {
          const bool last = t1 >= b.range;
          const float d = static_cast<float>(t1 - t0);
          if (d <= 0 && !(last && b.hit)) return true;
          status = map.AddObservation(ix, iy, std::max(d, 0.0f), last && b.hit);
          return status.ok();
        });
    RFS_RETURN_IF_ERROR(status);
  }
  return map.EndParticleUpdate();
}

int DpSlam::Impl::ReturnsOnMap(const std::vector<Beam>& beams,
                               const Rigid2d& map_T_base,
                               int leaf) const {
  const Rigid2d laser = map_T_base * base_T_laser;
  const double lx = laser.x() * cells_per_m;
  const double ly = laser.y() * cells_per_m;
  const double cl = std::cos(laser.theta());
  const double sl = std::sin(laser.theta());
  const int k =
      static_cast<int>(std::ceil(options.blind_overlap_radius_m * cells_per_m));
  int on_map = 0;
  for (const Beam& b : beams) {
    if (!b.hit) continue;
    const double c = cl * b.cos_b - sl * b.sin_b;
    const double s = sl * b.cos_b + cl * b.sin_b;
    const int cx = static_cast<int>(std::floor(lx + b.range * c));
    const int cy = static_cast<int>(std::floor(ly + b.range * s));
    bool found = false;
    for (int dy = -k; dy <= k && !found; ++dy) {
      for (int dx = -k; dx <= k && !found; ++dx) {
        if (dx * dx + dy * dy > k * k) continue;
        found = map.LeafDensity(cx + dx, cy + dy, leaf) >= kWallDensityPerCell;
      }
    }
    on_map += found ? 1 : 0;
  }
  return on_map;
}

Status DpSlam::Impl::Initialize(const std::vector<Beam>& beams,
                                DpSlamStep& step) {
  const int root = map.CreateRoot();
  Particle p;
  p.map_T_base = options.initial_map_T_base;
  p.node = root;
  p.weight = 1.0;
  p.children = options.resampling == DpSlamResampling::kAdaptive
                   ? options.particles
                   : options.particles * options.samples_per_particle;
  particles = {p};
  best = 0;
  const Rigid2d laser = p.map_T_base * base_T_laser;
  const auto numbered =
      map.BeginStep({root},
                    static_cast<int>(std::floor(laser.x() * cells_per_m)),
                    static_cast<int>(std::floor(laser.y() * cells_per_m)));
  if (!numbered.ok()) return numbered.status();
  RFS_RETURN_IF_ERROR(DrawIntoMap(root, 0, p.map_T_base, beams));
  map.AppendPath(root, 0, p.map_T_base);
  map.EndStep();
  step.kind = DpSlamStepKind::kInitialized;
  step.particles = 1;
  step.samples = 0;
  step.effective_particles = 1;
  return Status::Ok();
}

Status DpSlam::Impl::Integrate(const std::vector<Beam>& beams,
                               const Rigid2d& odom_step,
                               DpSlamStep& step) {
  const auto start = std::chrono::steady_clock::now();
  ++generation;
  Random random(
      SplitMix64(options.seed ^ SplitMix64(static_cast<uint64_t>(generation))));
  // Number the lineages and centre the map cache on the predicted laser.
  std::vector<int> leaves;
  leaves.reserve(particles.size());
  for (const Particle& p : particles) leaves.push_back(p.node);
  const Rigid2d predicted =
      particles[best].map_T_base * odom_step * base_T_laser;
  RFS_ASSIGN_OR_RETURN(
      std::vector<int> ordinals,
      map.BeginStep(leaves,
                    static_cast<int>(std::floor(predicted.x() * cells_per_m)),
                    static_cast<int>(std::floor(predicted.y() * cells_per_m))));

  // After a blind stretch the noise widens, but only when this scan sees
  // the map made before the stretch (DpSlamOptions::min_overlap_returns);
  // otherwise the stretch's odometry is taken as it is.
  step.blind_scans = blind_scans;
  bool widen = false;
  if (blind_scans > 0) {
    step.overlap_returns = ReturnsOnMap(
        beams, particles[best].map_T_base * odom_step, particles[best].node);
    widen = step.overlap_returns >= options.min_overlap_returns;
  }
  const bool as_odometry = blind_scans > 0 && !widen;
  const double scale =
      options.motion.noise_scale *
      (widen ? std::min(options.max_blind_noise_scale,
                        1.0 + options.blind_noise_growth * blind_scans)
             : 1.0);
  // The floors stand for per-step slip the odometry does not report: over
  // a blind stretch they add up like a random walk.
  const double floor_scale = widen ? std::sqrt(1.0 + blind_scans) : 1.0;
  step.noise_scale = scale;
  step.floor_scale = floor_scale;
  blind_scans = 0;

  // Proposal: each particle spawns its share of samples, through the motion
  // model or (kScanMatch) from its improved proposal.
  const bool adaptive = options.resampling == DpSlamResampling::kAdaptive;
  const bool match = options.proposal == DpSlamProposal::kScanMatch &&
                     !as_odometry && scale > 0;
  samples.clear();
  for (size_t i = 0; i < particles.size(); ++i) {
    const Particle& particle = particles[i];
    if (particle.children <= 0) continue;
    Proposal proposal;
    if (match) {
      proposal = ProposeByMatching(particle.map_T_base,
                                   ordinals[i],
                                   odom_step,
                                   scale,
                                   floor_scale,
                                   beams);
      ++(proposal.ok ? step.matched : step.match_failures);
    }
    const double log_prior =
        adaptive ? std::log(particle.weight / particle.children) : 0.0;
    for (int k = 0; k < particle.children; ++k) {
      Sample s;
      if (proposal.ok) {
        const Eigen::Vector3d z(
            random.Gaussian(), random.Gaussian(), random.Gaussian());
        const Eigen::Vector3d x = proposal.mean + proposal.chol * z;
        s.map_T_base = Rigid2d(x.x(), x.y(), x.z());
        s.weighted = true;
        s.log_w = log_prior + proposal.log_eta;
      } else {
        // Taken as odometry: the stretch's motion applied as it is, then
        // one ordinary step's floors of noise around it.
        s.map_T_base = SampleMotion(
            as_odometry ? particle.map_T_base * odom_step : particle.map_T_base,
            as_odometry ? Rigid2d() : odom_step,
            scale,
            floor_scale,
            random);
        s.log_w = log_prior;
      }
      s.log_prior = log_prior;
      s.parent = static_cast<int>(i);
      s.ordinal = ordinals[i];
      const Rigid2d laser = s.map_T_base * base_T_laser;
      s.lx = laser.x() * cells_per_m;
      s.ly = laser.y() * cells_per_m;
      s.cos_l = std::cos(laser.theta());
      s.sin_l = std::sin(laser.theta());
      samples.push_back(s);
    }
  }
  step.samples = static_cast<int>(samples.size());

  // Scoring in interleaved passes over the beams, culling after each pass
  // the samples more than culling_log_threshold below the best: first on the
  // stretch around each measured range (QuickScore), then the survivors on
  // whole rays (CheckScore).
  const int passes = options.culling_passes;
  const int nbeams = static_cast<int>(beams.size());
  auto run_passes = [&](bool quick) {
    for (int p = 0; p < passes; ++p) {
      double best_log = -std::numeric_limits<double>::infinity();
      for (Sample& s : samples) {
        if (!s.alive || s.weighted) continue;
        for (int k = p; k < nbeams; k += passes) {
          s.log_w += quick ? QuickLog(s, beams[static_cast<size_t>(k)])
                           : FullLog(s,
                                     beams[static_cast<size_t>(k)],
                                     [&](int ix, int iy) {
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
  };
  run_passes(true);
  int alive = 0;
  for (Sample& s : samples) {
    if (!s.weighted) s.log_w = s.log_prior;
    alive += s.alive ? 1 : 0;
  }
  step.quick_survivors = alive;
  run_passes(false);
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
  step.scoring_ms = MsSince(start);

  const auto update_start = std::chrono::steady_clock::now();
  std::vector<double> cumulative(samples.size());
  double run = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    run += weight[i];
    cumulative[i] = run;
  }
  auto pick = [&](const std::vector<double>& cum) {
    const double u = random.Uniform() * cum.back();
    const size_t k = std::upper_bound(cum.begin(), cum.end(), u) - cum.begin();
    return std::min(k, cum.size() - 1);
  };
  // drawn: each sample's children at the next step; next_weight: its weight
  // as a particle.
  std::vector<int> drawn(samples.size(), 0);
  std::vector<double> next_weight(weight);
  std::vector<size_t> kept;
  if (adaptive) {
    const int n = options.particles;
    step.resampled = step.effective_particles < options.resample_threshold * n;
    if (step.resampled) {
      // Systematic resampling: n evenly spaced draws from one uniform.
      const double u0 = random.Uniform();
      size_t k = 0;
      for (int j = 0; j < n; ++j) {
        const double u = (u0 + j) / n * cumulative.back();
        while (k + 1 < cumulative.size() &&
               (cumulative[k] <= u || weight[k] <= 0)) {
          ++k;
        }
        ++drawn[k];
      }
      for (size_t i = 0; i < samples.size(); ++i) {
        next_weight[i] = static_cast<double>(drawn[i]) / n;
      }
    } else {
      // Every sample carries on with its weight; culled ones leave places
      // that the others fill by weight (their weight is then shared).
      int places = n;
      for (size_t i = 0; i < samples.size(); ++i) {
        if (weight[i] > 0) {
          drawn[i] = 1;
          --places;
        }
      }
      for (; places > 0; --places) {
        size_t k = pick(cumulative);
        while (weight[k] <= 0 && k > 0) --k;
        ++drawn[k];
      }
    }
    for (size_t i = 0; i < samples.size(); ++i) {
      if (drawn[i] > 0) kept.push_back(i);
    }
  } else {
    // Resampling (Localize): draw the next step's samples from the weights;
    // each distinct sample drawn becomes a particle, until `particles` of
    // them are; the remaining draws go to those particles by their weights.
    const int total_samples = options.particles * options.samples_per_particle;
    int draws = 0, distinct = 0;
    const int survivor_draws = std::min(
        total_samples, options.survivor_draws_per_particle * options.particles);
    while (draws < survivor_draws && distinct < options.particles) {
      size_t k = pick(cumulative);
      while (weight[k] <= 0 && k > 0) --k;  // Never a culled sample.
      if (drawn[k]++ == 0) ++distinct;
      ++draws;
    }
    for (size_t i = 0; i < samples.size(); ++i) {
      if (drawn[i] > 0) kept.push_back(i);
    }
    if (draws < total_samples) {
      std::vector<double> kept_cum(kept.size());
      double acc = 0;
      for (size_t j = 0; j < kept.size(); ++j) {
        acc += weight[kept[j]];
        kept_cum[j] = acc;
      }
      for (; draws < total_samples; ++draws) ++drawn[kept[pick(kept_cum)]];
    }
    step.resampled = true;
  }
  step.particles = static_cast<int>(kept.size());

  // Ancestry: a particle with one surviving child continues in its own node;
  // with several, each child gets a new node under it.
  std::vector<int> child_count(particles.size(), 0);
  for (size_t k : kept) ++child_count[static_cast<size_t>(samples[k].parent)];
  // Lineages without surviving children go, with their entries, before the
  // children draw theirs: the map never holds two generations of leaves, which
  // would set the peak memory.
  const auto prune_start = std::chrono::steady_clock::now();
  for (size_t i = 0; i < particles.size(); ++i) {
    if (child_count[i] == 0) map.RemoveDeadLeaf(particles[i].node);
  }
  map.ForgetLookups();
  step.prune_ms = MsSince(prune_start);
  std::vector<Particle> next;
  next.reserve(kept.size());
  double kept_total = 0;
  for (size_t k : kept) kept_total += next_weight[k];
  best = 0;
  for (size_t j = 0; j < kept.size(); ++j) {
    const Sample& s = samples[kept[j]];
    const Particle& parent = particles[static_cast<size_t>(s.parent)];
    Particle p;
    p.map_T_base = s.map_T_base;
    p.node = child_count[static_cast<size_t>(s.parent)] == 1
                 ? parent.node
                 : map.CreateChild(parent.node, generation);
    p.weight = next_weight[kept[j]] / kept_total;
    p.children = drawn[kept[j]];
    next.push_back(p);
    if (next[j].weight > next[static_cast<size_t>(best)].weight) {
      best = static_cast<int>(j);
    }
    RFS_RETURN_IF_ERROR(DrawIntoMap(p.node, s.ordinal, p.map_T_base, beams));
    map.AppendPath(p.node, generation, p.map_T_base);
  }
  step.update_ms = MsSince(update_start) - step.prune_ms;

  // Single-child chains merge into their top node.
  const auto merge_start = std::chrono::steady_clock::now();
  const std::vector<int> home = map.MergeSingleChildChains();
  for (Particle& p : next) {
    while (home[static_cast<size_t>(p.node)] != p.node) {
      p.node = home[static_cast<size_t>(p.node)];
    }
  }
  map.EndStep();
  particles = std::move(next);
  step.prune_ms += MsSince(merge_start);
  step.kind = DpSlamStepKind::kIntegrated;
  return Status::Ok();
}

DpSlam::DpSlam(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DpSlam::DpSlam(DpSlam&&) noexcept = default;
DpSlam& DpSlam::operator=(DpSlam&&) noexcept = default;
DpSlam::~DpSlam() = default;

StatusOr<DpSlam> DpSlam::Create(const DpSlamOptions& options,
                                const Rigid2d& base_T_laser) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (!std::isfinite(base_T_laser.x()) || !std::isfinite(base_T_laser.y()) ||
      !std::isfinite(base_T_laser.theta())) {
    return InvalidArgumentError("must be finite", "base_T_laser");
  }
  return DpSlam(std::make_unique<Impl>(options, base_T_laser));
}

StatusOr<DpSlamStep> DpSlam::AddScan(const Scan2d& scan,
                                     const Rigid2d& odom_T_base) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  if (scan.ranges_m.empty()) {
    return InvalidArgumentError("the scan has no beams",
                                "scan at " + std::to_string(scan.t.seconds()));
  }
  if (!(scan.angle_increment_rad > 0) ||
      !std::isfinite(scan.angle_increment_rad) ||
      !std::isfinite(scan.angle_min_rad)) {
    return InvalidArgumentError(
        "angle_increment_rad must be positive and finite",
        "scan at " + std::to_string(scan.t.seconds()));
  }
  if (m.has_time && !(m.last_time < scan.t)) {
    return InvalidArgumentError("the scan is not after the previous one",
                                "scan at " + std::to_string(scan.t.seconds()));
  }
  if (!std::isfinite(odom_T_base.x()) || !std::isfinite(odom_T_base.y()) ||
      !std::isfinite(odom_T_base.theta())) {
    return InvalidArgumentError("the odometry pose is not finite",
                                "scan at " + std::to_string(scan.t.seconds()));
  }
  // The base's velocity over the last scan interval, for the sweep
  // correction.
  Rigid2d velocity;
  if (m.has_time && m.options.sweep_time_s_per_rad > 0) {
    const double dt = (scan.t - m.last_time).seconds();
    const Rigid2d step_motion = m.last_odom.inverse() * odom_T_base;
    if (dt > 0 && dt < 1.0) {
      velocity = Rigid2d(
          step_motion.x() / dt, step_motion.y() / dt, step_motion.theta() / dt);
    }
  }
  m.has_time = true;
  m.last_time = scan.t;
  m.last_odom = odom_T_base;
  DpSlamStep step;
  step.t = scan.t;
  int returns = 0;
  const std::vector<Beam> beams = m.PrepareBeams(scan, returns, velocity);
  step.returns = returns;
  step.beams_used = static_cast<int>(beams.size());
  if (!m.initialized) {
    RFS_RETURN_IF_ERROR(m.Initialize(beams, step));
    m.initialized = true;
    m.odom_at_step = odom_T_base;
  } else {
    const Rigid2d odom_step = m.odom_at_step.inverse() * odom_T_base;
    const bool small =
        odom_step.translation().norm() < m.options.min_travel_m &&
        std::abs(odom_step.theta()) < m.options.min_turn_rad;
    if (small) {
      step.kind = DpSlamStepKind::kSkippedSmallMotion;
    } else if (returns < m.options.min_returns &&
               (returns < m.options.sparse_min_returns_on_map ||
                m.ReturnsOnMap(
                    beams,
                    m.particles[static_cast<size_t>(m.best)].map_T_base *
                        odom_step,
                    m.particles[static_cast<size_t>(m.best)].node) <
                    m.options.sparse_min_returns_on_map)) {
      step.kind = DpSlamStepKind::kSkippedSparse;
      ++m.blind_scans;
    } else {
      RFS_RETURN_IF_ERROR(m.Integrate(beams, odom_step, step));
      m.odom_at_step = odom_T_base;
    }
  }
  Impl::Record record;
  record.t = scan.t;
  record.step = m.generation;
  record.step_T_here = m.odom_at_step.inverse() * odom_T_base;
  m.records.push_back(record);
  step.map_T_base =
      m.particles[static_cast<size_t>(m.best)].map_T_base * record.step_T_here;
  step.memory = Memory();
  step.elapsed_ms = MsSince(start);
  return step;
}

Rigid2d DpSlam::BestPose() const {
  if (impl_->particles.empty()) return impl_->options.initial_map_T_base;
  return impl_->particles[static_cast<size_t>(impl_->best)].map_T_base;
}

std::vector<OdometryPose> DpSlam::BestTrajectory() const {
  const Impl& m = *impl_;
  std::vector<OdometryPose> out;
  if (m.particles.empty()) return out;
  const auto path = m.map.Path(m.particles[static_cast<size_t>(m.best)].node);
  std::vector<Rigid2d> at_step(static_cast<size_t>(m.generation) + 1);
  for (const auto& [step, pose] : path) {
    if (step >= 0 && step <= m.generation)
      at_step[static_cast<size_t>(step)] = pose;
  }
  out.reserve(m.records.size());
  for (const Impl::Record& r : m.records) {
    out.push_back({r.t, at_step[static_cast<size_t>(r.step)] * r.step_T_here});
  }
  return out;
}

StatusOr<OccupancyGrid> DpSlam::BestMap(const DpSlamMapOptions& options) const {
  const Impl& m = *impl_;
  if (m.particles.empty()) {
    return FailedPreconditionError("DP-SLAM has no scan yet");
  }
  if (!(options.crossing_cells > 0) || options.margin_cells < 0) {
    return InvalidArgumentError(
        "crossing_cells must be positive and margin_cells non-negative",
        "DpSlamMapOptions");
  }
  struct CellValue {
    int ix, iy;
    float p;
  };
  std::vector<CellValue> cells;
  m.map.ForEachCellOf(
      m.particles[static_cast<size_t>(m.best)].node,
      [&](int ix, int iy, float hits, float distance) {
        const double rho = hits > 0 ? hits / distance : 0.0;
        cells.push_back({ix,
                         iy,
                         static_cast<float>(
                             1.0 - std::exp(-rho * options.crossing_cells))});
      });
  OccupancyGrid grid;
  grid.resolution_m = m.options.cell_size_m;
  if (cells.empty()) {
    grid.width_cells = grid.height_cells = 1;
    grid.occupancy = {OccupancyGrid::kUnknown};
    return grid;
  }
  int min_x = cells[0].ix, max_x = cells[0].ix;
  int min_y = cells[0].iy, max_y = cells[0].iy;
  for (const CellValue& c : cells) {
    min_x = std::min(min_x, c.ix);
    max_x = std::max(max_x, c.ix);
    min_y = std::min(min_y, c.iy);
    max_y = std::max(max_y, c.iy);
  }
  min_x -= options.margin_cells;
  min_y -= options.margin_cells;
  max_x += options.margin_cells;
  max_y += options.margin_cells;
  grid.width_cells = max_x - min_x + 1;
  grid.height_cells = max_y - min_y + 1;
  grid.origin_x_m = min_x * m.options.cell_size_m;
  grid.origin_y_m = min_y * m.options.cell_size_m;
  grid.occupancy.assign(static_cast<size_t>(grid.width_cells) *
                            static_cast<size_t>(grid.height_cells),
                        OccupancyGrid::kUnknown);
  for (const CellValue& c : cells) {
    grid.occupancy[static_cast<size_t>(c.iy - min_y) *
                       static_cast<size_t>(grid.width_cells) +
                   static_cast<size_t>(c.ix - min_x)] = c.p;
  }
  return grid;
}

DpSlamMemory DpSlam::Memory() const {
  const internal::AncestryMap::Memory mem = impl_->map.MemoryUse();
  DpSlamMemory out;
  out.ancestry_nodes = mem.nodes;
  out.map_entries = mem.entries;
  out.observed_cells = mem.observed_cells;
  out.bytes =
      mem.bytes + static_cast<int64_t>(
                      impl_->samples.capacity() * sizeof(Impl::Sample) +
                      impl_->particles.capacity() * sizeof(Impl::Particle) +
                      impl_->records.capacity() * sizeof(Impl::Record));
  return out;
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

int DpSlam::particle_count() const {
  return static_cast<int>(impl_->particles.size());
}

const DpSlamOptions& DpSlam::options() const { return impl_->options; }

// ---------------------------------------------------------------- runs

std::string DpSlamSummary::ToString() const {
  char buffer[768];
  std::snprintf(
      buffer,
      sizeof(buffer),
      "DP-SLAM: %d scans (%d integrated, %d small motion, %d sparse, %d "
      "without odometry), %d particles x %d samples, %.1f ms per integrated "
      "scan (max %.1f), %.3f s per s of data, effective particles mean %.1f "
      "(min %.1f), %d resamplings, %.1f %% of matches fell back, peak "
      "memory %.1f MB (%lld nodes, %lld entries, %lld cells)",
      scans,
      integrated,
      skipped_small_motion,
      skipped_sparse,
      skipped_outside_odometry,
      particles,
      samples,
      ms_per_integrated_scan,
      max_ms_per_scan,
      data_s > 0 ? total_s / data_s : 0.0,
      mean_effective_particles,
      min_effective_particles,
      resamplings,
      100.0 * match_failure_share,
      static_cast<double>(peak_memory.bytes) / 1e6,
      static_cast<long long>(peak_memory.ancestry_nodes),
      static_cast<long long>(peak_memory.map_entries),
      static_cast<long long>(peak_memory.observed_cells));
  return buffer;
}

DpSlamOptions DepthSurveyDpSlamOptions() {
  DpSlamOptions o;
  o.particles = 50;
  o.range_std_m = 0.05;
  o.beam_stride = 4;
  o.motion.alpha1_rad_per_rad = 0.05;
  o.motion.alpha2_rad_per_m = 0.01;
  o.motion.alpha3_m_per_m = 0.03;
  return o;
}

DpSlamOptions LaserLogDpSlamOptions() {
  DpSlamOptions o = DepthSurveyDpSlamOptions();
  o.samples_per_particle = 5;
  o.survivor_draws_per_particle = 5;
  o.culling_log_threshold = 8;
  o.min_travel_m = 0.1;
  o.min_turn_rad = 0.05;
  return o;
}

DpSlamOptions ScanMatchDpSlamOptions() {
  DpSlamOptions o = DepthSurveyDpSlamOptions();
  o.particles = 100;
  o.proposal = DpSlamProposal::kScanMatch;
  o.resampling = DpSlamResampling::kAdaptive;
  o.beam_stride = 1;
  o.min_beam_spacing_rad = std::numbers::pi / 180;
  // Integrated after 0.5 m or 0.25 rad (GMapping: 1 m, 0.5 rad): each
  // step matches every particle, and the Freiburg log's 4.5 scans a second
  // at walking speed would make 4218 steps. Measured against 0.3 m / 0.15
  // rad: Freiburg 079 0.0319 m mean at 6.1x real time (0.0299 m at 4.0x),
  // Intel unchanged (0.0435 m, its scans are 0.55 m apart).
  o.min_travel_m = 0.5;
  o.min_turn_rad = 0.25;
  return o;
}

StatusOr<DpSlamRun> RunDpSlam(const std::vector<Scan2d>& scans,
                              const std::vector<OdometryPose>& odometry,
                              const Rigid2d& base_T_laser,
                              const DpSlamOptions& options,
                              const DpSlamMapOptions& map_options,
                              const RunHooks& hooks) {
  const auto start = std::chrono::steady_clock::now();
  RFS_ASSIGN_OR_RETURN(DpSlam slam, DpSlam::Create(options, base_T_laser));
  DpSlamRun run;
  DpSlamSummary& summary = run.summary;
  summary.particles = options.particles;
  summary.samples = options.resampling == DpSlamResampling::kAdaptive
                        ? options.particles
                        : options.particles * options.samples_per_particle;
  summary.scans = static_cast<int>(scans.size());
  std::optional<Time> first_t, last_t;
  double ms_sum = 0, neff_sum = 0;
  int64_t matched = 0, match_failures = 0;
  summary.min_effective_particles = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < scans.size(); ++i) {
    if (hooks.Cancelled()) {
      return CancelledError("DP-SLAM cancelled at scan " + std::to_string(i));
    }
    const std::optional<Rigid2d> odom = InterpolatePose(odometry, scans[i].t);
    if (!odom.has_value()) {
      ++summary.skipped_outside_odometry;
    } else {
      auto step = slam.AddScan(scans[i], *odom);
      if (!step.ok()) {
        return step.status().WithContext("scan " + std::to_string(i));
      }
      if (!first_t) first_t = scans[i].t;
      last_t = scans[i].t;
      switch (step->kind) {
        case DpSlamStepKind::kIntegrated:
          ++summary.integrated;
          summary.resamplings += step->resampled ? 1 : 0;
          matched += step->matched;
          match_failures += step->match_failures;
          ms_sum += step->elapsed_ms;
          neff_sum += step->effective_particles;
          summary.min_effective_particles = std::min(
              summary.min_effective_particles, step->effective_particles);
          break;
        case DpSlamStepKind::kSkippedSmallMotion:
          ++summary.skipped_small_motion;
          break;
        case DpSlamStepKind::kSkippedSparse:
          ++summary.skipped_sparse;
          break;
        case DpSlamStepKind::kInitialized:
          break;
      }
      summary.max_ms_per_scan =
          std::max(summary.max_ms_per_scan, step->elapsed_ms);
      if (step->memory.bytes > summary.peak_memory.bytes) {
        summary.peak_memory = step->memory;
      }
      run.steps.push_back(*step);
    }
    hooks.Report(static_cast<double>(i + 1) / static_cast<double>(scans.size()),
                 "dpslam");
  }
  if (run.steps.empty()) {
    return InvalidArgumentError(
        "no scan lies inside the odometry's time span (" +
        std::to_string(scans.size()) + " scans, " +
        std::to_string(odometry.size()) + " odometry poses)");
  }
  run.trajectory = slam.BestTrajectory();
  RFS_ASSIGN_OR_RETURN(run.map, slam.BestMap(map_options));
  summary.final_memory = slam.Memory();
  if (matched + match_failures > 0) {
    summary.match_failure_share = static_cast<double>(match_failures) /
                                  static_cast<double>(matched + match_failures);
  }
  summary.data_s = (*last_t - *first_t).seconds();
  summary.total_s = MsSince(start) / 1000.0;
  if (summary.integrated > 0) {
    summary.ms_per_integrated_scan = ms_sum / summary.integrated;
    summary.mean_effective_particles = neff_sum / summary.integrated;
  } else {
    summary.min_effective_particles = 0;
  }
  return run;
}

}  // namespace rfs::slam
