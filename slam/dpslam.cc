#include "slam/dpslam.h"

#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "slam/internal/dpslam_impl.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

using internal::dpslam::Beam;
using internal::dpslam::MsSince;
using internal::dpslam::Random;

// DP-SLAM 0.1.1 counts its motion model in grid cells of 1/35 m.
constexpr double kDpSlamCellsPerM = 35.0;

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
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

std::string_view DpSlamResamplingName(DpSlamResampling resampling) {
  return resampling == DpSlamResampling::kAdaptive ? "adaptive" : "every-step";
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
  // The weights are not tempered (likelihood_exponent 1): at 0.1 Intel
  // seeds 2 and 3 kept every pair within 0.41 m where the likelihood itself
  // left pairs 1.10 and 0.67 m off, but seed 1 got worse (0.83 m against
  // 0.54) and the CPU grew 3-4x (Freiburg 079 at 1.75x real time;
  // docs/algorithms.md, "Tempered weights").
  return o;
}

// ---------------------------------------------------------------- filter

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

Status DpSlam::Impl::Integrate(const std::vector<Beam>& beams,
                               const Rigid2d& odom_step,
                               DpSlamStep& step) {
  const auto start = std::chrono::steady_clock::now();
  ++generation;
  Random random(
      SplitMix64(options.seed ^ SplitMix64(static_cast<uint64_t>(generation))));
  RFS_ASSIGN_OR_RETURN(std::vector<int> ordinals, NumberLineages(odom_step));
  const Noise noise = ScheduleNoise(beams, odom_step, step);
  DrawSamples(beams, odom_step, ordinals, noise, random, step);
  const std::vector<double> weight = ScoreSamples(beams, step);
  step.scoring_ms = MsSince(start);

  const auto update_start = std::chrono::steady_clock::now();
  const Draws draws = Resample(weight, random, step);
  step.particles = static_cast<int>(draws.kept.size());
  RFS_ASSIGN_OR_RETURN(std::vector<Particle> next,
                       SpawnParticles(beams, draws, step));
  step.update_ms = MsSince(update_start) - step.prune_ms;

  const auto merge_start = std::chrono::steady_clock::now();
  MergeChains(next);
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

int DpSlam::particle_count() const {
  return static_cast<int>(impl_->particles.size());
}

const DpSlamOptions& DpSlam::options() const { return impl_->options; }

}  // namespace rfs::slam
