// The closed-form rigid transform between point sets (Arun, Huang and
// Blostein 1987; Umeyama 1991) and RANSAC over minimal 3-point samples with
// it, then re-estimation on the inliers.
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "slam/internal/rgbd_motion.h"
#include "slam/rgbd_odometry.h"

namespace rfs::slam {

using internal::Finite;

namespace {

// Weighted Arun / Umeyama on raw arrays; false when the points are
// (nearly) collinear or the weights vanish.
bool SolveRigid(const Eigen::Vector3d* source,
                const Eigen::Vector3d* target,
                const double* weights,
                size_t n,
                Rigid3d& out) {
  double w_sum = 0;
  Eigen::Vector3d mu_s = Eigen::Vector3d::Zero();
  Eigen::Vector3d mu_t = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < n; ++i) {
    const double w = weights != nullptr ? weights[i] : 1.0;
    w_sum += w;
    mu_s += w * source[i];
    mu_t += w * target[i];
  }
  if (!(w_sum > 0)) return false;
  mu_s /= w_sum;
  mu_t /= w_sum;
  Eigen::Matrix3d sigma = Eigen::Matrix3d::Zero();
  double spread = 0;
  for (size_t i = 0; i < n; ++i) {
    const double w = weights != nullptr ? weights[i] : 1.0;
    const Eigen::Vector3d ds = source[i] - mu_s;
    sigma += w * (target[i] - mu_t) * ds.transpose();
    spread += w * ds.squaredNorm();
  }
  if (!(spread > 0)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d d = svd.singularValues();
  // Rank below 2: collinear (or coincident) points leave a rotation about
  // their line free.
  if (!(d(1) > 1e-9 * std::max(d(0), 1e-300))) return false;
  Eigen::Matrix3d s = Eigen::Matrix3d::Identity();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0)
    s(2, 2) = -1;
  const Eigen::Matrix3d r = svd.matrixU() * s * svd.matrixV().transpose();
  out = Rigid3d(mu_t - r * mu_s, Eigen::Quaterniond(r));
  return true;
}

// Pseudo-inverse of an information matrix: directions with (numerically)

// Whether the sample (a, b, c) can give a hypothesis: its sides are at
// least min_sample_side_m in the target and keep their lengths (within the
// pairs' thresholds) in the source, and it is not nearly collinear.
bool GoodSample(const std::array<size_t, 3>& idx,
                std::span<const Eigen::Vector3d> source,
                std::span<const Eigen::Vector3d> target,
                const std::vector<double>& threshold,
                const RansacOptions& options) {
  const double min_side_sq =
      options.min_sample_side_m * options.min_sample_side_m;
  for (int u = 0; u < 3; ++u) {
    const size_t i = idx[u];
    const size_t j = idx[(u + 1) % 3];
    const double dt_sq = (target[i] - target[j]).squaredNorm();
    if (dt_sq < min_side_sq) return false;
    const double ds = (source[i] - source[j]).norm();
    if (std::abs(ds - std::sqrt(dt_sq)) > threshold[i] + threshold[j])
      return false;
  }
  // Nearly collinear: the triangle's height over its longest side is
  // below the minimum side.
  const auto [a, b, c] = idx;
  const Eigen::Vector3d e1 = target[b] - target[a];
  const Eigen::Vector3d e2 = target[c] - target[a];
  const double area2 = e1.cross(e2).norm();
  const double longest =
      std::max({e1.norm(), e2.norm(), (target[c] - target[b]).norm()});
  return !(area2 / longest < 0.5 * options.min_sample_side_m);
}

// Re-estimation on the inliers (each weighted by its inverse squared
// threshold) and the inliers again, for up to refinement_rounds rounds or
// until they settle; `count_inliers(t, &out)` lists the inliers of t.
template <typename CountInliers>
void RefineOnInliers(std::span<const Eigen::Vector3d> source,
                     std::span<const Eigen::Vector3d> target,
                     const std::vector<double>& threshold_sq,
                     const RansacOptions& options,
                     const CountInliers& count_inliers,
                     RansacResult& result) {
  std::vector<Eigen::Vector3d> s, t;
  std::vector<double> w;
  for (int round = 0; round < options.refinement_rounds; ++round) {
    s.clear();
    t.clear();
    w.clear();
    for (int i : result.inliers) {
      s.push_back(source[i]);
      t.push_back(target[i]);
      w.push_back(1.0 / threshold_sq[i]);
    }
    Rigid3d refit;
    if (!SolveRigid(s.data(), t.data(), w.data(), s.size(), refit)) break;
    std::vector<int> inliers;
    count_inliers(refit, &inliers);
    if (static_cast<int>(inliers.size()) < options.min_inliers) break;
    result.target_T_source = refit;
    const bool same = inliers == result.inliers;
    result.inliers = std::move(inliers);
    if (same) break;
  }
}

}  // namespace

StatusOr<Rigid3d> EstimateRigidTransformSvd(
    std::span<const Eigen::Vector3d> source,
    std::span<const Eigen::Vector3d> target,
    std::span<const double> weights) {
  if (source.size() != target.size()) {
    return InvalidArgumentError("source has " + std::to_string(source.size()) +
                                " points, target " +
                                std::to_string(target.size()));
  }
  if (!weights.empty() && weights.size() != source.size()) {
    return InvalidArgumentError("there are " + std::to_string(weights.size()) +
                                " weights for " +
                                std::to_string(source.size()) + " points");
  }
  if (source.size() < 3) {
    return InvalidArgumentError("needs at least 3 point pairs, got " +
                                std::to_string(source.size()));
  }
  for (size_t i = 0; i < source.size(); ++i) {
    if (!source[i].allFinite() || !target[i].allFinite())
      return InvalidArgumentError("point pair " + std::to_string(i) +
                                  " is not finite");
    if (!weights.empty() && !(weights[i] >= 0 && Finite(weights[i])))
      return InvalidArgumentError("weight " + std::to_string(i) +
                                  " is negative or not finite");
  }
  Rigid3d out;
  if (!SolveRigid(source.data(),
                  target.data(),
                  weights.empty() ? nullptr : weights.data(),
                  source.size(),
                  out)) {
    return InvalidArgumentError(
        "the points are collinear (or their weights vanish): the rotation "
        "about their line is undetermined");
  }
  return out;
}

StatusOr<RansacResult> RansacRigidTransform(
    std::span<const Eigen::Vector3d> source,
    std::span<const Eigen::Vector3d> target,
    const RansacOptions& options,
    uint64_t seed) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (source.size() != target.size()) {
    return InvalidArgumentError("source has " + std::to_string(source.size()) +
                                " points, target " +
                                std::to_string(target.size()));
  }
  const size_t n = source.size();
  if (n < static_cast<size_t>(options.min_inliers) || n < 3) {
    return FailedPreconditionError(
        "too few inliers: " + std::to_string(n) + " pairs (need " +
        std::to_string(std::max(options.min_inliers, 3)) + ")");
  }
  std::vector<double> threshold(n);
  std::vector<double> threshold_sq(n);
  for (size_t i = 0; i < n; ++i) {
    const double z = std::max(source[i].z(), target[i].z());
    threshold[i] =
        options.inlier_threshold_m + options.inlier_threshold_per_m2 * z * z;
    threshold_sq[i] = threshold[i] * threshold[i];
  }
  auto count_inliers = [&](const Rigid3d& t, std::vector<int>* inliers) {
    const Eigen::Matrix3d r = t.rotation().toRotationMatrix();
    const Eigen::Vector3d tr = t.translation();
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      if ((r * source[i] + tr - target[i]).squaredNorm() < threshold_sq[i]) {
        ++count;
        if (inliers != nullptr) inliers->push_back(static_cast<int>(i));
      }
    }
    return count;
  };

  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<size_t> pick(0, n - 1);
  int best_count = 0;
  Rigid3d best;
  int needed = options.max_iterations;
  int iterations = 0;
  while (iterations < needed) {
    ++iterations;
    const size_t a = pick(rng);
    const size_t b = pick(rng);
    const size_t c = pick(rng);
    if (a == b || b == c || a == c) continue;
    if (!GoodSample({a, b, c}, source, target, threshold, options)) continue;
    const Eigen::Vector3d s3[3] = {source[a], source[b], source[c]};
    const Eigen::Vector3d t3[3] = {target[a], target[b], target[c]};
    Rigid3d hypothesis;
    if (!SolveRigid(s3, t3, nullptr, 3, hypothesis)) continue;
    const int count = count_inliers(hypothesis, nullptr);
    if (count > best_count) {
      best_count = count;
      best = hypothesis;
      const double w = static_cast<double>(count) / static_cast<double>(n);
      const double p_good = w * w * w;
      if (p_good >= 1.0) {
        needed = iterations;
      } else if (p_good > 0) {
        const double k =
            std::log(1.0 - options.confidence) / std::log(1.0 - p_good);
        needed = static_cast<int>(
            std::min<double>(options.max_iterations, std::ceil(k)));
      }
    }
  }
  if (best_count < options.min_inliers) {
    return FailedPreconditionError(
        "too few inliers: the best of " + std::to_string(iterations) +
        " samples has " + std::to_string(best_count) + " of " +
        std::to_string(n) + " pairs (need " +
        std::to_string(options.min_inliers) + ")");
  }
  RansacResult result;
  result.iterations = iterations;
  result.target_T_source = best;
  count_inliers(best, &result.inliers);
  RefineOnInliers(source, target, threshold_sq, options, count_inliers, result);
  double sum_sq = 0;
  for (int i : result.inliers) {
    sum_sq += (result.target_T_source * source[i] - target[i]).squaredNorm();
  }
  result.inlier_rms_m =
      std::sqrt(sum_sq / static_cast<double>(result.inliers.size()));
  return result;
}

}  // namespace rfs::slam
