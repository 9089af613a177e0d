// DP-SLAM's proposal and resampling: the motion models, the improved
// (scan-matched) proposal, the samples each particle spawns and the draw of
// the next generation.
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "slam/dpslam.h"
#include "slam/internal/dpslam_impl.h"

namespace rfs::slam {
namespace {

using internal::dpslam::Random;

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

// One draw from the distribution whose running sums are `cum`.
size_t Pick(const std::vector<double>& cum, Random& random) {
  const double u = random.Uniform() * cum.back();
  const size_t k = std::upper_bound(cum.begin(), cum.end(), u) - cum.begin();
  return std::min(k, cum.size() - 1);
}

// kAdaptive: systematic resampling when the effective sample size falls
// below resample_threshold, else every sample carries on with its weight.
void ResampleAdaptive(const DpSlamOptions& options,
                      const std::vector<double>& weight,
                      const std::vector<double>& cumulative,
                      Random& random,
                      std::vector<int>& drawn,
                      std::vector<double>& next_weight,
                      DpSlamStep& step) {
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
    for (size_t i = 0; i < weight.size(); ++i) {
      next_weight[i] = static_cast<double>(drawn[i]) / n;
    }
  } else {
    // Every sample carries on with its weight; culled ones leave places
    // that the others fill by weight (their weight is then shared).
    int places = n;
    for (size_t i = 0; i < weight.size(); ++i) {
      if (weight[i] > 0) {
        drawn[i] = 1;
        --places;
      }
    }
    for (; places > 0; --places) {
      size_t k = Pick(cumulative, random);
      while (weight[k] <= 0 && k > 0) --k;
      ++drawn[k];
    }
  }
}

// Resampling (Localize): draw the next step's samples from the weights;
// each distinct sample drawn becomes a particle, until `particles` of
// them are; the remaining draws go to those particles by their weights.
void ResampleLocalize(const DpSlamOptions& options,
                      const std::vector<double>& weight,
                      const std::vector<double>& cumulative,
                      Random& random,
                      std::vector<int>& drawn,
                      std::vector<size_t>& kept) {
  const int total_samples = options.particles * options.samples_per_particle;
  int draws = 0, distinct = 0;
  const int survivor_draws = std::min(
      total_samples, options.survivor_draws_per_particle * options.particles);
  while (draws < survivor_draws && distinct < options.particles) {
    size_t k = Pick(cumulative, random);
    while (weight[k] <= 0 && k > 0) --k;  // Never a culled sample.
    if (drawn[k]++ == 0) ++distinct;
    ++draws;
  }
  for (size_t i = 0; i < weight.size(); ++i) {
    if (drawn[i] > 0) kept.push_back(i);
  }
  if (draws < total_samples) {
    std::vector<double> kept_cum(kept.size());
    double acc = 0;
    for (size_t j = 0; j < kept.size(); ++j) {
      acc += weight[kept[j]];
      kept_cum[j] = acc;
    }
    for (; draws < total_samples; ++draws) {
      ++drawn[kept[Pick(kept_cum, random)]];
    }
  }
}

}  // namespace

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

// Grisetti et al. 2007, section IV: match, kernel, Gaussian, weight.
DpSlam::Impl::Proposal DpSlam::Impl::ProposeByMatching(
    const Rigid2d& from,
    int ordinal,
    const Rigid2d& odom_step,
    double scale,
    double floor_scale,
    const std::vector<Beam>& beams) {
  const DpSlamScanMatchOptions& o = options.scan_match;
  const Rigid2d predicted = from * odom_step;
  const Rigid2d best = HillClimb(predicted, ordinal, beams);
  const Rigid2d correction = predicted.inverse() * best;
  if (correction.translation().norm() > o.max_correction_m ||
      std::abs(correction.theta()) > o.max_correction_rad) {
    return Proposal();
  }
  std::vector<KernelPoint> kernel = KernelAround(best, ordinal, beams);
  for (KernelPoint& p : kernel) {
    const std::optional<double> motion =
        MotionLogDensity(from, odom_step, p.pose, scale, floor_scale);
    if (!motion) return Proposal();
    p.log_w += *motion;
  }
  return FitProposal(kernel);
}

// Hill climbing on GMapping's score, coarse to fine: the first level
// searches the walls in a wider kernel (2 cells, GMapping's kernelSize 1
// after it) for a basin that reaches them from a poor prediction.
Rigid2d DpSlam::Impl::HillClimb(const Rigid2d& predicted,
                                int ordinal,
                                const std::vector<Beam>& beams) {
  const DpSlamScanMatchOptions& o = options.scan_match;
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
  return best;
}

// The kernel around the match: the full trace's likelihood at the match,
// the QuickScore's shape around it (ProposeByMatching adds the motion
// model's density).
std::vector<DpSlam::Impl::KernelPoint> DpSlam::Impl::KernelAround(
    const Rigid2d& match, int ordinal, const std::vector<Beam>& beams) {
  const DpSlamScanMatchOptions& o = options.scan_match;
  const double full_at_best = FullScore(match, ordinal, beams);
  const double quick_at_best = QuickScore(match, ordinal, beams);
  std::vector<KernelPoint> kernel;
  kernel.reserve(27);
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      for (int k = -1; k <= 1; ++k) {
        const Rigid2d x(match.x() + i * o.kernel_xy_m,
                        match.y() + j * o.kernel_xy_m,
                        match.theta() + k * o.kernel_theta_rad);
        const double quick = i == 0 && j == 0 && k == 0
                                 ? quick_at_best
                                 : QuickScore(x, ordinal, beams);
        kernel.push_back(
            {x,
             Eigen::Vector3d(x.x(),
                             match.y() + j * o.kernel_xy_m,
                             match.theta() + k * o.kernel_theta_rad),
             full_at_best + (quick - quick_at_best)});
      }
    }
  }
  return kernel;
}

// The kernel's weighted mean and covariance (floored by min_std_*), and
// the samples' log weight.
DpSlam::Impl::Proposal DpSlam::Impl::FitProposal(
    const std::vector<KernelPoint>& kernel) const {
  const DpSlamScanMatchOptions& o = options.scan_match;
  Proposal out;
  double max_log = -std::numeric_limits<double>::infinity();
  for (const KernelPoint& p : kernel) max_log = std::max(max_log, p.log_w);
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

// After a blind stretch the noise widens, but only when this scan sees
// the map made before the stretch (DpSlamOptions::min_overlap_returns);
// otherwise the stretch's odometry is taken as it is.
DpSlam::Impl::Noise DpSlam::Impl::ScheduleNoise(const std::vector<Beam>& beams,
                                                const Rigid2d& odom_step,
                                                DpSlamStep& step) {
  step.blind_scans = blind_scans;
  bool widen = false;
  if (blind_scans > 0) {
    step.overlap_returns = ReturnsOnMap(
        beams, particles[best].map_T_base * odom_step, particles[best].node);
    widen = step.overlap_returns >= options.min_overlap_returns;
  }
  Noise noise;
  noise.as_odometry = blind_scans > 0 && !widen;
  noise.scale =
      options.motion.noise_scale *
      (widen ? std::min(options.max_blind_noise_scale,
                        1.0 + options.blind_noise_growth * blind_scans)
             : 1.0);
  // The floors stand for per-step slip the odometry does not report: over
  // a blind stretch they add up like a random walk.
  noise.floor_scale = widen ? std::sqrt(1.0 + blind_scans) : 1.0;
  step.noise_scale = noise.scale;
  step.floor_scale = noise.floor_scale;
  blind_scans = 0;
  return noise;
}

// Proposal: each particle spawns its share of samples, through the motion
// model or (kScanMatch) from its improved proposal.
void DpSlam::Impl::DrawSamples(const std::vector<Beam>& beams,
                               const Rigid2d& odom_step,
                               const std::vector<int>& ordinals,
                               const Noise& noise,
                               Random& random,
                               DpSlamStep& step) {
  const bool adaptive = options.resampling == DpSlamResampling::kAdaptive;
  const bool match = options.proposal == DpSlamProposal::kScanMatch &&
                     !noise.as_odometry && noise.scale > 0;
  samples.clear();
  for (size_t i = 0; i < particles.size(); ++i) {
    const Particle& particle = particles[i];
    if (particle.children <= 0) continue;
    Proposal proposal;
    if (match) {
      proposal = ProposeByMatching(particle.map_T_base,
                                   ordinals[i],
                                   odom_step,
                                   noise.scale,
                                   noise.floor_scale,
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
        s.log_w = log_prior + options.likelihood_exponent * proposal.log_eta;
      } else {
        // Taken as odometry: the stretch's motion applied as it is, then
        // one ordinary step's floors of noise around it.
        s.map_T_base =
            SampleMotion(noise.as_odometry ? particle.map_T_base * odom_step
                                           : particle.map_T_base,
                         noise.as_odometry ? Rigid2d() : odom_step,
                         noise.scale,
                         noise.floor_scale,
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
}

DpSlam::Impl::Draws DpSlam::Impl::Resample(const std::vector<double>& weight,
                                           Random& random,
                                           DpSlamStep& step) const {
  std::vector<double> cumulative(samples.size());
  double run = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    run += weight[i];
    cumulative[i] = run;
  }
  Draws draws;
  draws.drawn.assign(samples.size(), 0);
  draws.next_weight = weight;
  if (options.resampling == DpSlamResampling::kAdaptive) {
    ResampleAdaptive(options,
                     weight,
                     cumulative,
                     random,
                     draws.drawn,
                     draws.next_weight,
                     step);
    for (size_t i = 0; i < samples.size(); ++i) {
      if (draws.drawn[i] > 0) draws.kept.push_back(i);
    }
  } else {
    ResampleLocalize(
        options, weight, cumulative, random, draws.drawn, draws.kept);
    step.resampled = true;
  }
  return draws;
}

}  // namespace rfs::slam
