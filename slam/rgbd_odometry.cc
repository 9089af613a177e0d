#include "slam/rgbd_odometry.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <utility>

#include "slam/internal/pcl_backend.h"

namespace rfs::slam {
namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Clock = std::chrono::steady_clock;

constexpr int kSiftDescriptorFloats = 128;
// A RANSAC inlier "agrees" with the ICP result when its residual is within
// this many times its inlier threshold: the two estimates legitimately
// differ by a few millimetres (features carry the colour image's timing and
// keypoint noise, ICP the depth image's), while a diverged ICP moves them
// by centimetres.
constexpr double kAgreementFactor = 3.0;
constexpr int kOrbDescriptorBytes = 32;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start)
      .count();
}

Status Check(bool ok,
             const char* options,
             const char* field,
             double value,
             const char* expected) {
  if (ok) return Status::Ok();
  return InvalidArgumentError(
      std::string("must be ") + expected + ", not " + std::to_string(value),
      std::string(options) + "." + field);
}

bool Finite(double v) { return std::isfinite(v); }

double RadToDeg(double r) { return r * 180.0 / std::numbers::pi; }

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
// no information get a variance of 1e6.
Matrix6d CovarianceOf(const Matrix6d& information) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(information);
  const Eigen::Matrix<double, 6, 1> values = eig.eigenvalues();
  const double floor = std::max(values.maxCoeff(), 0.0) * 1e-12;
  Eigen::Matrix<double, 6, 1> inverse;
  for (int i = 0; i < 6; ++i)
    inverse(i) = values(i) > floor ? 1.0 / values(i) : 1e6;
  return eig.eigenvectors() * inverse.asDiagonal() *
         eig.eigenvectors().transpose();
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

// Translation and rotation angle of a ^-1 b.
std::pair<double, double> Difference(const Rigid3d& a, const Rigid3d& b) {
  const Rigid3d d = a.inverse() * b;
  return {d.translation().norm(), d.angle_rad()};
}

// Rounds of noise-model re-estimation and inlier recomputation after
// RANSAC; the set settles in two or three.
constexpr int kNoiseRefinementRounds = 4;

// The covariance of a back-projected keypoint p = z (x_n, y_n, 1): depth
// noise along (x_n, y_n, 1), pixel noise scaled by z / f across.
Eigen::Matrix3d PointCovariance(const Eigen::Vector3d& p,
                                const PinholeCamera& camera,
                                const SensorNoiseModel& noise) {
  const double z = std::max(p.z(), 1e-3);
  const Eigen::Vector3d ray = p / z;
  const double sz = internal::DepthSigma(noise, z);
  const double sx = z * noise.pixel_noise_px / camera.fx;
  const double sy = z * noise.pixel_noise_px / camera.fy;
  Eigen::Matrix3d c = sz * sz * ray * ray.transpose();
  c(0, 0) += sx * sx;
  c(1, 1) += sy * sy;
  return c;
}

// Gauss-Newton on sum e_i^T (R S_s R^T + S_t)^-1 e_i, e_i = T s_i - t_i,
// from `start` (left perturbations; a few iterations from the SVD
// estimate).
Rigid3d RefineUnderNoise(const std::vector<internal::FeaturePair>& pairs,
                         const Rigid3d& start) {
  Rigid3d t = start;
  for (int it = 0; it < 10; ++it) {
    const Eigen::Matrix3d r = t.rotation().toRotationMatrix();
    Matrix6d h = Matrix6d::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (const internal::FeaturePair& p : pairs) {
      const Eigen::Vector3d moved = t * p.source;
      const Eigen::Matrix3d w =
          (r * p.source_covariance * r.transpose() + p.target_covariance)
              .inverse();
      Eigen::Matrix<double, 3, 6> j;
      j.leftCols<3>() = Eigen::Matrix3d::Identity();
      j.rightCols<3>() = -Skew(moved);
      h += j.transpose() * w * j;
      g += j.transpose() * w * (moved - p.target);
    }
    const Eigen::Matrix<double, 6, 1> step = -h.ldlt().solve(g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d w = step.tail<3>();
    const double angle = w.norm();
    const Eigen::Quaterniond q =
        angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                  : Eigen::Quaterniond::Identity();
    t = Rigid3d(step.head<3>(), q) * t;
    if (step.head<3>().norm() < 1e-7 && angle < 1e-8) break;
  }
  return t;
}

// The point-to-plane RMS in units of the depth noise.
double NormalizedRms(const internal::DenseFit& fit) {
  return fit.correspondences > 0 ? std::sqrt(fit.chi2 / fit.correspondences)
                                 : 0.0;
}

struct Match {
  int reference = 0;
  int current = 0;
};

// Brute-force distances (every current descriptor against every reference
// one, one OpenCV batchDistance), then Lowe's ratio test on each current
// row and, optionally, mutual consistency against each reference column.
StatusOr<std::vector<Match>> MatchFeatures(const FrameFeatures& reference,
                                           const FrameFeatures& current,
                                           const MatchingOptions& options) {
  const int nr = static_cast<int>(reference.keypoints.size());
  const int nc = static_cast<int>(current.keypoints.size());
  std::vector<Match> matches;
  if (nr < 2 || nc < 1) return matches;
  cv::Mat dist;
  try {
    if (reference.type == FeatureType::kSift) {
      const cv::Mat r(nr,
                      kSiftDescriptorFloats,
                      CV_32F,
                      const_cast<float*>(reference.sift_descriptors.data()));
      const cv::Mat c(nc,
                      kSiftDescriptorFloats,
                      CV_32F,
                      const_cast<float*>(current.sift_descriptors.data()));
      cv::batchDistance(c, r, dist, CV_32F, cv::noArray(), cv::NORM_L2SQR);
    } else {
      const cv::Mat r(nr,
                      kOrbDescriptorBytes,
                      CV_8U,
                      const_cast<uint8_t*>(reference.orb_descriptors.data()));
      const cv::Mat c(nc,
                      kOrbDescriptorBytes,
                      CV_8U,
                      const_cast<uint8_t*>(current.orb_descriptors.data()));
      cv::Mat hamming;
      cv::batchDistance(c, r, hamming, CV_32S, cv::noArray(), cv::NORM_HAMMING);
      hamming.convertTo(dist, CV_32F);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "matching");
  }
  // The ratio test on squared L2 compares squares; Hamming counts compare
  // as they are.
  const double ratio = reference.type == FeatureType::kSift
                           ? options.ratio * options.ratio
                           : options.ratio;
  std::vector<int> best_of_column(static_cast<size_t>(nr), -1);
  if (options.mutual) {
    std::vector<float> best(static_cast<size_t>(nr),
                            std::numeric_limits<float>::infinity());
    for (int i = 0; i < nc; ++i) {
      const float* row = dist.ptr<float>(i);
      for (int j = 0; j < nr; ++j) {
        if (row[j] < best[j]) {
          best[j] = row[j];
          best_of_column[j] = i;
        }
      }
    }
  }
  for (int i = 0; i < nc; ++i) {
    const float* row = dist.ptr<float>(i);
    int best = -1;
    float d1 = std::numeric_limits<float>::infinity();
    float d2 = d1;
    for (int j = 0; j < nr; ++j) {
      if (row[j] < d1) {
        d2 = d1;
        d1 = row[j];
        best = j;
      } else if (row[j] < d2) {
        d2 = row[j];
      }
    }
    if (best < 0 || !(d1 < ratio * d2)) continue;
    if (options.mutual && best_of_column[best] != i) continue;
    matches.push_back({best, i});
  }
  return matches;
}

}  // namespace

// ---------------------------------------------------------------- names

std::string_view FeatureTypeName(FeatureType type) {
  return type == FeatureType::kSift ? "sift" : "orb";
}

StatusOr<FeatureType> ParseFeatureType(std::string_view text) {
  if (text == "sift") return FeatureType::kSift;
  if (text == "orb") return FeatureType::kOrb;
  return InvalidArgumentError("unknown feature type '" + std::string(text) +
                              "' (known: sift, orb)");
}

std::string_view IcpMethodName(IcpMethod method) {
  switch (method) {
    case IcpMethod::kNone:
      return "none";
    case IcpMethod::kRgbdIcp:
      return "rgbd-icp";
    case IcpMethod::kPointToPlane:
      return "point-to-plane";
    case IcpMethod::kGeneralized:
      return "gicp";
  }
  return "none";
}

StatusOr<IcpMethod> ParseIcpMethod(std::string_view text) {
  for (IcpMethod m : {IcpMethod::kNone,
                      IcpMethod::kRgbdIcp,
                      IcpMethod::kPointToPlane,
                      IcpMethod::kGeneralized}) {
    if (text == IcpMethodName(m)) return m;
  }
  return InvalidArgumentError(
      "unknown ICP method '" + std::string(text) +
      "' (known: none, rgbd-icp, point-to-plane, gicp)");
}

std::string_view MotionFailureName(MotionFailure failure) {
  switch (failure) {
    case MotionFailure::kNone:
      return "none";
    case MotionFailure::kNoDepth:
      return "no-depth";
    case MotionFailure::kTooFewFeatures:
      return "too-few-features";
    case MotionFailure::kTooFewMatches:
      return "too-few-matches";
    case MotionFailure::kTooFewInliers:
      return "too-few-inliers";
    case MotionFailure::kDegenerateGeometry:
      return "degenerate-geometry";
    case MotionFailure::kIcpDiverged:
      return "icp-diverged";
    case MotionFailure::kImplausibleMotion:
      return "implausible-motion";
  }
  return "none";
}

std::string_view MotionSourceName(MotionSource source) {
  switch (source) {
    case MotionSource::kNone:
      return "none";
    case MotionSource::kFeaturesAndIcp:
      return "features+icp";
    case MotionSource::kFeatures:
      return "features";
    case MotionSource::kIcp:
      return "icp";
  }
  return "none";
}

std::string_view IcpOutcomeName(IcpOutcome outcome) {
  switch (outcome) {
    case IcpOutcome::kNotRun:
      return "not-run";
    case IcpOutcome::kAccepted:
      return "accepted";
    case IcpOutcome::kRejectedDegenerate:
      return "rejected-degenerate";
    case IcpOutcome::kRejectedDiverged:
      return "rejected-diverged";
  }
  return "not-run";
}

// ---------------------------------------------------------- validation

Status FeatureOptions::Validate() const {
  constexpr const char* k = "FeatureOptions";
  RFS_RETURN_IF_ERROR(Check(max_features >= 3 && max_features <= 100000,
                            k,
                            "max_features",
                            max_features,
                            "within [3, 100000]"));
  RFS_RETURN_IF_ERROR(Check(sift_octave_layers >= 1 && sift_octave_layers <= 10,
                            k,
                            "sift_octave_layers",
                            sift_octave_layers,
                            "within [1, 10]"));
  RFS_RETURN_IF_ERROR(
      Check(sift_contrast_threshold > 0 && Finite(sift_contrast_threshold),
            k,
            "sift_contrast_threshold",
            sift_contrast_threshold,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(sift_edge_threshold > 0 && Finite(sift_edge_threshold),
            k,
            "sift_edge_threshold",
            sift_edge_threshold,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(sift_sigma > 0 && Finite(sift_sigma),
                            k,
                            "sift_sigma",
                            sift_sigma,
                            "positive"));
  RFS_RETURN_IF_ERROR(Check(orb_scale_factor > 1 && orb_scale_factor <= 2,
                            k,
                            "orb_scale_factor",
                            orb_scale_factor,
                            "within (1, 2]"));
  RFS_RETURN_IF_ERROR(Check(orb_levels >= 1 && orb_levels <= 16,
                            k,
                            "orb_levels",
                            orb_levels,
                            "within [1, 16]"));
  RFS_RETURN_IF_ERROR(
      Check(orb_fast_threshold >= 1 && orb_fast_threshold <= 255,
            k,
            "orb_fast_threshold",
            orb_fast_threshold,
            "within [1, 255]"));
  RFS_RETURN_IF_ERROR(
      Check(max_depth_spread_fraction >= 0 && max_depth_spread_fraction <= 1,
            k,
            "max_depth_spread_fraction",
            max_depth_spread_fraction,
            "within [0, 1]"));
  return Status::Ok();
}

Status RansacOptions::Validate() const {
  constexpr const char* k = "RansacOptions";
  RFS_RETURN_IF_ERROR(Check(confidence > 0 && confidence < 1,
                            k,
                            "confidence",
                            confidence,
                            "within (0, 1)"));
  RFS_RETURN_IF_ERROR(Check(max_iterations >= 1 && max_iterations <= 1000000,
                            k,
                            "max_iterations",
                            max_iterations,
                            "within [1, 1e6]"));
  RFS_RETURN_IF_ERROR(
      Check(inlier_threshold_m > 0 && Finite(inlier_threshold_m),
            k,
            "inlier_threshold_m",
            inlier_threshold_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(inlier_threshold_per_m2 >= 0 && Finite(inlier_threshold_per_m2),
            k,
            "inlier_threshold_per_m2",
            inlier_threshold_per_m2,
            "non-negative"));
  RFS_RETURN_IF_ERROR(
      Check(min_inliers >= 3, k, "min_inliers", min_inliers, "at least 3"));
  RFS_RETURN_IF_ERROR(Check(refinement_rounds >= 0 && refinement_rounds <= 100,
                            k,
                            "refinement_rounds",
                            refinement_rounds,
                            "within [0, 100]"));
  RFS_RETURN_IF_ERROR(Check(min_sample_side_m >= 0 && Finite(min_sample_side_m),
                            k,
                            "min_sample_side_m",
                            min_sample_side_m,
                            "non-negative"));
  return Status::Ok();
}

Status MatchingOptions::Validate() const {
  return Check(ratio > 0 && ratio <= 1,
               "MatchingOptions",
               "ratio",
               ratio,
               "within (0, 1]");
}

Status IcpOptions::Validate() const {
  constexpr const char* k = "IcpOptions";
  RFS_RETURN_IF_ERROR(Check(pixel_stride >= 1 && pixel_stride <= 32,
                            k,
                            "pixel_stride",
                            pixel_stride,
                            "within [1, 32]"));
  RFS_RETURN_IF_ERROR(Check(voxel_size_m >= 0.001 && voxel_size_m <= 1,
                            k,
                            "voxel_size_m",
                            voxel_size_m,
                            "within [0.001, 1]"));
  RFS_RETURN_IF_ERROR(Check(max_source_points >= 10,
                            k,
                            "max_source_points",
                            max_source_points,
                            "at least 10"));
  RFS_RETURN_IF_ERROR(Check(normal_step_cells >= 1 && normal_step_cells <= 50,
                            k,
                            "normal_step_cells",
                            normal_step_cells,
                            "within [1, 50]"));
  RFS_RETURN_IF_ERROR(Check(min_correspondence_distance_m > 0 &&
                                Finite(min_correspondence_distance_m),
                            k,
                            "min_correspondence_distance_m",
                            min_correspondence_distance_m,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(max_correspondence_distance_m >= min_correspondence_distance_m &&
                Finite(max_correspondence_distance_m),
            k,
            "max_correspondence_distance_m",
            max_correspondence_distance_m,
            "finite and at least min_correspondence_distance_m"));
  RFS_RETURN_IF_ERROR(Check(max_iterations >= 1 && max_iterations <= 1000,
                            k,
                            "max_iterations",
                            max_iterations,
                            "within [1, 1000]"));
  RFS_RETURN_IF_ERROR(
      Check(convergence_translation_m > 0 && Finite(convergence_translation_m),
            k,
            "convergence_translation_m",
            convergence_translation_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(convergence_rotation_rad > 0 && Finite(convergence_rotation_rad),
            k,
            "convergence_rotation_rad",
            convergence_rotation_rad,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(feature_weight >= 0 && feature_weight <= 1,
                            k,
                            "feature_weight",
                            feature_weight,
                            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(Check(min_overlap >= 0 && min_overlap <= 1,
                            k,
                            "min_overlap",
                            min_overlap,
                            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(
      Check(max_normalized_rms > 0 && Finite(max_normalized_rms),
            k,
            "max_normalized_rms",
            max_normalized_rms,
            "positive"));
  RFS_RETURN_IF_ERROR(Check(
      max_correction_translation_m > 0 && Finite(max_correction_translation_m),
      k,
      "max_correction_translation_m",
      max_correction_translation_m,
      "positive"));
  RFS_RETURN_IF_ERROR(Check(max_correction_rotation_rad > 0 &&
                                max_correction_rotation_rad <= std::numbers::pi,
                            k,
                            "max_correction_rotation_rad",
                            max_correction_rotation_rad,
                            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(
      Check(min_feature_agreement >= 0 && min_feature_agreement <= 1,
            k,
            "min_feature_agreement",
            min_feature_agreement,
            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(
      Check(min_constraint_ratio >= 0 && min_constraint_ratio < 1,
            k,
            "min_constraint_ratio",
            min_constraint_ratio,
            "within [0, 1)"));
  return Status::Ok();
}

Status SensorNoiseModel::Validate() const {
  constexpr const char* k = "SensorNoiseModel";
  RFS_RETURN_IF_ERROR(Check(pixel_noise_px > 0 && Finite(pixel_noise_px),
                            k,
                            "pixel_noise_px",
                            pixel_noise_px,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(depth_noise_floor_m > 0 && Finite(depth_noise_floor_m),
            k,
            "depth_noise_floor_m",
            depth_noise_floor_m,
            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(depth_noise_per_m2 >= 0 && Finite(depth_noise_per_m2),
            k,
            "depth_noise_per_m2",
            depth_noise_per_m2,
            "non-negative"));
  return Status::Ok();
}

Status MotionOptions::Validate() const {
  RFS_RETURN_IF_ERROR(noise.Validate());
  RFS_RETURN_IF_ERROR(matching.Validate());
  RFS_RETURN_IF_ERROR(ransac.Validate());
  RFS_RETURN_IF_ERROR(icp.Validate());
  constexpr const char* k = "MotionOptions";
  RFS_RETURN_IF_ERROR(
      Check(icp_only_min_overlap >= 0 && icp_only_min_overlap <= 1,
            k,
            "icp_only_min_overlap",
            icp_only_min_overlap,
            "within [0, 1]"));
  RFS_RETURN_IF_ERROR(Check(
      icp_only_max_translation_m > 0 && Finite(icp_only_max_translation_m),
      k,
      "icp_only_max_translation_m",
      icp_only_max_translation_m,
      "positive"));
  RFS_RETURN_IF_ERROR(Check(icp_only_max_rotation_rad > 0 &&
                                icp_only_max_rotation_rad <= std::numbers::pi,
                            k,
                            "icp_only_max_rotation_rad",
                            icp_only_max_rotation_rad,
                            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(Check(max_translation_m > 0 && Finite(max_translation_m),
                            k,
                            "max_translation_m",
                            max_translation_m,
                            "positive"));
  RFS_RETURN_IF_ERROR(
      Check(max_rotation_rad > 0 && max_rotation_rad <= std::numbers::pi,
            k,
            "max_rotation_rad",
            max_rotation_rad,
            "within (0, pi]"));
  RFS_RETURN_IF_ERROR(
      Check(min_valid_depth_fraction >= 0 && min_valid_depth_fraction <= 1,
            k,
            "min_valid_depth_fraction",
            min_valid_depth_fraction,
            "within [0, 1]"));
  if (!use_features && icp.method == IcpMethod::kNone) {
    return InvalidArgumentError(
        "features off and ICP off leave nothing to estimate with",
        "MotionOptions.use_features");
  }
  return Status::Ok();
}

// ------------------------------------------------------------- features

struct FeatureExtractor::Impl {
  FeatureOptions options;
  cv::Ptr<cv::Feature2D> detector;
  cv::Mat grey;
  cv::Mat half;
};

FeatureExtractor::FeatureExtractor(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
FeatureExtractor::FeatureExtractor(FeatureExtractor&&) noexcept = default;
FeatureExtractor& FeatureExtractor::operator=(FeatureExtractor&&) noexcept =
    default;
FeatureExtractor::~FeatureExtractor() = default;

const FeatureOptions& FeatureExtractor::options() const {
  return impl_->options;
}

StatusOr<FeatureExtractor> FeatureExtractor::Create(
    const FeatureOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  try {
    if (options.type == FeatureType::kSift) {
      impl->detector = cv::SIFT::create(options.max_features,
                                        options.sift_octave_layers,
                                        options.sift_contrast_threshold,
                                        options.sift_edge_threshold,
                                        options.sift_sigma);
    } else {
      impl->detector =
          cv::ORB::create(options.max_features,
                          static_cast<float>(options.orb_scale_factor),
                          options.orb_levels,
                          31,
                          0,
                          2,
                          cv::ORB::HARRIS_SCORE,
                          31,
                          options.orb_fast_threshold);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "features");
  }
  return FeatureExtractor(std::move(impl));
}

StatusOr<FrameFeatures> FeatureExtractor::Extract(const RgbdFrame& frame) {
  const auto start = Clock::now();
  Impl& m = *impl_;
  const int w = frame.camera.width_px;
  const int h = frame.camera.height_px;
  if (frame.rgb.width_px != w || frame.rgb.height_px != h ||
      frame.rgb.bgr.size() != static_cast<size_t>(w) * h * 3 ||
      frame.depth_m.size() != static_cast<size_t>(w) * h) {
    return InvalidArgumentError(
        "the frame's images do not match its camera's size", "features");
  }
  FrameFeatures out;
  out.type = m.options.type;
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  try {
    const cv::Mat bgr(
        h, w, CV_8UC3, const_cast<uint8_t*>(frame.rgb.bgr.data()));
    cv::cvtColor(bgr, m.grey, cv::COLOR_BGR2GRAY);
    if (m.options.type == FeatureType::kSift && !m.options.sift_double_image) {
      cv::resize(m.grey, m.half, cv::Size(w / 2, h / 2), 0, 0, cv::INTER_AREA);
      m.detector->detectAndCompute(
          m.half, cv::noArray(), keypoints, descriptors);
      // Half-image pixel i averages full pixels 2i and 2i + 1.
      for (cv::KeyPoint& k : keypoints) {
        k.pt.x = 2 * k.pt.x + 0.5f;
        k.pt.y = 2 * k.pt.y + 0.5f;
        k.size *= 2;
      }
    } else {
      m.detector->detectAndCompute(
          m.grey, cv::noArray(), keypoints, descriptors);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "features");
  }
  out.detected = static_cast<int>(keypoints.size());
  // A canonical order (by position), so that the result does not depend on
  // how OpenCV's parallel loops happened to split the work.
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& ka = keypoints[a];
    const cv::KeyPoint& kb = keypoints[b];
    if (ka.pt.y != kb.pt.y) return ka.pt.y < kb.pt.y;
    if (ka.pt.x != kb.pt.x) return ka.pt.x < kb.pt.x;
    if (ka.size != kb.size) return ka.size < kb.size;
    if (ka.angle != kb.angle) return ka.angle < kb.angle;
    return ka.response > kb.response;
  });
  const float spread = static_cast<float>(m.options.max_depth_spread_fraction);
  for (int i : order) {
    const cv::KeyPoint& k = keypoints[i];
    const int x = static_cast<int>(std::lround(k.pt.x));
    const int y = static_cast<int>(std::lround(k.pt.y));
    if (x < 1 || y < 1 || x >= w - 1 || y >= h - 1) {
      ++out.without_depth;
      continue;
    }
    const float z = frame.depth_at(x, y);
    if (z <= 0) {
      ++out.without_depth;
      continue;
    }
    float lo = z, hi = z;
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const float d = frame.depth_at(x + dx, y + dy);
        if (d <= 0) continue;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
      }
    }
    if (hi - lo > spread * z) {
      ++out.on_depth_edge;
      continue;
    }
    Keypoint3d kp;
    kp.pixel = Eigen::Vector2f(k.pt.x, k.pt.y);
    kp.point_m = frame.PointAt(k.pt.x, k.pt.y, z);
    kp.size_px = k.size;
    out.keypoints.push_back(kp);
    if (m.options.type == FeatureType::kSift) {
      const float* row = descriptors.ptr<float>(i);
      out.sift_descriptors.insert(
          out.sift_descriptors.end(), row, row + kSiftDescriptorFloats);
    } else {
      const uint8_t* row = descriptors.ptr<uint8_t>(i);
      out.orb_descriptors.insert(
          out.orb_descriptors.end(), row, row + kOrbDescriptorBytes);
    }
  }
  out.elapsed_ms = MsSince(start);
  return out;
}

// ------------------------------------------------------- SVD and RANSAC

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
  const double min_side_sq =
      options.min_sample_side_m * options.min_sample_side_m;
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
    const size_t idx[3] = {a, b, c};
    bool good = true;
    for (int u = 0; u < 3 && good; ++u) {
      const size_t i = idx[u];
      const size_t j = idx[(u + 1) % 3];
      const double dt_sq = (target[i] - target[j]).squaredNorm();
      if (dt_sq < min_side_sq) good = false;
      const double ds = (source[i] - source[j]).norm();
      if (std::abs(ds - std::sqrt(dt_sq)) > threshold[i] + threshold[j])
        good = false;
    }
    if (!good) continue;
    // Nearly collinear: the triangle's height over its longest side is
    // below the minimum side.
    const Eigen::Vector3d e1 = target[b] - target[a];
    const Eigen::Vector3d e2 = target[c] - target[a];
    const double area2 = e1.cross(e2).norm();
    const double longest =
        std::max({e1.norm(), e2.norm(), (target[c] - target[b]).norm()});
    if (area2 / longest < 0.5 * options.min_sample_side_m) continue;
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
  double sum_sq = 0;
  for (int i : result.inliers) {
    sum_sq += (result.target_T_source * source[i] - target[i]).squaredNorm();
  }
  result.inlier_rms_m =
      std::sqrt(sum_sq / static_cast<double>(result.inliers.size()));
  return result;
}

// --------------------------------------------------------- OdometryFrame

struct OdometryFrame::Impl {
  RgbdFrame frame;
  FrameFeatures features;
  internal::IcpCloud cloud;
  IcpOptions icp;
  PinholeCamera camera;
  int valid_depth_pixels = 0;
};

OdometryFrame::OdometryFrame(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
OdometryFrame::OdometryFrame(OdometryFrame&&) noexcept = default;
OdometryFrame& OdometryFrame::operator=(OdometryFrame&&) noexcept = default;
OdometryFrame::~OdometryFrame() = default;

const RgbdFrame& OdometryFrame::frame() const { return impl_->frame; }
const FrameFeatures& OdometryFrame::features() const { return impl_->features; }
Time OdometryFrame::t() const { return impl_->frame.t; }
int OdometryFrame::cloud_points() const {
  return static_cast<int>(impl_->cloud.points().size());
}

StatusOr<OdometryFrame> OdometryFrame::Create(RgbdFrame frame,
                                              FrameFeatures features,
                                              const IcpOptions& icp) {
  RFS_RETURN_IF_ERROR(icp.Validate());
  const size_t pixels = static_cast<size_t>(frame.camera.width_px) *
                        static_cast<size_t>(frame.camera.height_px);
  if (frame.depth_m.size() != pixels) {
    return InvalidArgumentError(
        "the frame's depth does not match its camera's size", "odometry frame");
  }
  const size_t n = features.keypoints.size();
  const bool sift = features.type == FeatureType::kSift;
  const size_t want = n * (sift ? kSiftDescriptorFloats : kOrbDescriptorBytes);
  if ((sift ? features.sift_descriptors.size()
            : features.orb_descriptors.size()) != want) {
    return InvalidArgumentError("the descriptors do not match the keypoints",
                                "odometry frame");
  }
  RFS_ASSIGN_OR_RETURN(internal::IcpCloud cloud,
                       internal::IcpCloud::FromFrame(frame, icp));
  auto impl = std::make_unique<Impl>(Impl{
      std::move(frame), std::move(features), std::move(cloud), icp, {}, 0});
  impl->camera = impl->frame.camera;
  impl->valid_depth_pixels = impl->frame.valid_depth_pixels;
  return OdometryFrame(std::move(impl));
}

Status OdometryFrame::PrepareAsReference() {
  return impl_->cloud.BuildReference(impl_->frame, impl_->icp);
}

void OdometryFrame::ReleaseImages() {
  impl_->frame.rgb = RgbImage{};
  impl_->frame.depth_m = std::vector<float>{};
}

// ---------------------------------------------------------------- motion

std::string MotionEstimate::Summary() const {
  char buffer[512];
  if (!ok()) {
    std::snprintf(buffer,
                  sizeof(buffer),
                  "failed (%s): %s; %d/%d features, %d matches, %d inliers; "
                  "%.1f ms",
                  std::string(MotionFailureName(failure)).c_str(),
                  failure_detail.c_str(),
                  reference_features,
                  current_features,
                  matches,
                  ransac_inliers,
                  elapsed_ms);
    return buffer;
  }
  std::snprintf(buffer,
                sizeof(buffer),
                "%s: t %.4f m, r %.3f deg; %d matches, %d inliers (rms %.1f "
                "mm); icp %s%s%s%s, %d it, overlap %.2f, rms %.1f mm, "
                "constraint %.3f; %.1f ms",
                std::string(MotionSourceName(source)).c_str(),
                reference_T_current.translation().norm(),
                RadToDeg(reference_T_current.angle_rad()),
                matches,
                ransac_inliers,
                feature_rms_m * 1000,
                std::string(IcpOutcomeName(icp)).c_str(),
                icp_detail.empty() ? "" : " (",
                icp_detail.c_str(),
                icp_detail.empty() ? "" : ")",
                icp_iterations,
                icp_overlap,
                icp_rms_m * 1000,
                geometric_constraint,
                elapsed_ms);
  return buffer;
}

StatusOr<MotionEstimate> EstimateMotion(OdometryFrame& reference,
                                        const OdometryFrame& current,
                                        const MotionOptions& options,
                                        const Rigid3d& prior,
                                        uint64_t seed) {
  const auto start = Clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  const OdometryFrame::Impl& ref = *reference.impl_;
  const OdometryFrame::Impl& cur = *current.impl_;
  if (ref.features.type != cur.features.type) {
    return InvalidArgumentError("the two frames have different feature types",
                                "motion estimation");
  }
  MotionEstimate est;
  est.reference_features = static_cast<int>(ref.features.keypoints.size());
  est.current_features = static_cast<int>(cur.features.keypoints.size());
  auto finish = [&](MotionFailure failure, std::string detail) {
    est.failure = failure;
    est.failure_detail = std::move(detail);
    est.source = MotionSource::kNone;
    est.elapsed_ms = MsSince(start);
    return est;
  };

  const double pixels =
      static_cast<double>(ref.camera.width_px) * ref.camera.height_px;
  const double ref_depth = ref.valid_depth_pixels / pixels;
  const double cur_depth = cur.valid_depth_pixels / pixels;
  if (ref_depth < options.min_valid_depth_fraction ||
      cur_depth < options.min_valid_depth_fraction) {
    char detail[160];
    std::snprintf(detail,
                  sizeof(detail),
                  "valid depth on %.1f %% (reference) and %.1f %% (current) "
                  "of the pixels, need %.1f %%",
                  100 * ref_depth,
                  100 * cur_depth,
                  100 * options.min_valid_depth_fraction);
    return finish(MotionFailure::kNoDepth, detail);
  }
  const IcpOptions& icp = options.icp;
  if (icp.method != IcpMethod::kNone) {
    // The reference side as the frame was built (stride, normals), for the
    // method asked for now.
    IcpOptions build = reference.impl_->icp;
    build.method = icp.method;
    RFS_RETURN_IF_ERROR(
        reference.impl_->cloud.BuildReference(reference.impl_->frame, build));
  }

  // Features: matches, RANSAC, inlier re-estimation.
  bool features_ok = false;
  MotionFailure feature_failure = MotionFailure::kNone;
  std::string feature_detail;
  Rigid3d feature_estimate;
  std::vector<internal::FeaturePair> pairs;
  std::vector<Eigen::Vector3d> src, dst;
  if (options.use_features) {
    const int need = options.ransac.min_inliers;
    if (est.reference_features < need || est.current_features < need) {
      feature_failure = MotionFailure::kTooFewFeatures;
      feature_detail = std::to_string(est.reference_features) + " and " +
                       std::to_string(est.current_features) +
                       " features with depth (need " + std::to_string(need) +
                       ")";
    } else {
      const auto match_start = Clock::now();
      RFS_ASSIGN_OR_RETURN(
          std::vector<Match> matches,
          MatchFeatures(ref.features, cur.features, options.matching));
      est.match_ms = MsSince(match_start);
      est.matches = static_cast<int>(matches.size());
      if (est.matches < need) {
        feature_failure = MotionFailure::kTooFewMatches;
        feature_detail = std::to_string(est.matches) +
                         " matches pass the ratio and mutual tests (need " +
                         std::to_string(need) + ")";
      } else {
        for (const Match& m : matches) {
          src.push_back(
              cur.features.keypoints[m.current].point_m.cast<double>());
          dst.push_back(
              ref.features.keypoints[m.reference].point_m.cast<double>());
        }
        const auto ransac_start = Clock::now();
        auto ransac = RansacRigidTransform(src, dst, options.ransac, seed);
        est.ransac_ms = MsSince(ransac_start);
        if (!ransac.ok()) {
          if (ransac.status().code() != StatusCode::kFailedPrecondition)
            return ransac.status();
          feature_failure = MotionFailure::kTooFewInliers;
          feature_detail = ransac.status().message();
        } else {
          features_ok = true;
          est.ransac_iterations = ransac->iterations;
          // Re-estimation under the sensor noise model, then the inliers
          // again, until they settle.
          Rigid3d t = ransac->target_T_source;
          std::vector<int> inliers = ransac->inliers;
          for (int round = 0; round < kNoiseRefinementRounds; ++round) {
            pairs.clear();
            for (int i : inliers) {
              pairs.push_back(
                  {src[i],
                   dst[i],
                   PointCovariance(src[i], cur.camera, options.noise),
                   PointCovariance(dst[i], ref.camera, options.noise)});
            }
            t = RefineUnderNoise(pairs, t);
            std::vector<int> again;
            for (int i = 0; i < static_cast<int>(src.size()); ++i) {
              const double z = std::max(src[i].z(), dst[i].z());
              const double th = options.ransac.inlier_threshold_m +
                                options.ransac.inlier_threshold_per_m2 * z * z;
              if ((t * src[i] - dst[i]).squaredNorm() < th * th)
                again.push_back(i);
            }
            if (static_cast<int>(again.size()) < options.ransac.min_inliers)
              break;
            const bool same = again == inliers;
            inliers = std::move(again);
            if (same) break;
          }
          pairs.clear();
          double sum_sq = 0;
          for (int i : inliers) {
            pairs.push_back(
                {src[i],
                 dst[i],
                 PointCovariance(src[i], cur.camera, options.noise),
                 PointCovariance(dst[i], ref.camera, options.noise)});
            sum_sq += (t * src[i] - dst[i]).squaredNorm();
          }
          feature_estimate = t;
          est.ransac_inliers = static_cast<int>(inliers.size());
          est.feature_rms_m =
              std::sqrt(sum_sq / static_cast<double>(inliers.size()));
        }
      }
    }
  }

  // The feature term's information at a transform (sum J^T W J, the model
  // covariances), inflated by the residuals' variance factor when the
  // residuals are larger than the model says.
  auto feature_information = [&](const Rigid3d& t) {
    Matrix6d h = Matrix6d::Zero();
    if (pairs.empty()) return h;
    const Eigen::Matrix3d r = t.rotation().toRotationMatrix();
    double chi2 = 0;
    for (const internal::FeaturePair& p : pairs) {
      const Eigen::Vector3d moved = t * p.source;
      const Eigen::Matrix3d w =
          (r * p.source_covariance * r.transpose() + p.target_covariance)
              .inverse();
      const Eigen::Vector3d e = moved - p.target;
      chi2 += e.dot(w * e);
      Eigen::Matrix<double, 3, 6> j;
      j.leftCols<3>() = Eigen::Matrix3d::Identity();
      j.rightCols<3>() = -Skew(moved);
      h += j.transpose() * w * j;
    }
    const double dof = std::max(1.0, 3.0 * pairs.size() - 6.0);
    return Matrix6d(h / std::max(1.0, chi2 / dof));
  };
  auto dense_information = [](const internal::DenseFit& fit) {
    const double dof = std::max(1.0, fit.correspondences - 6.0);
    return Matrix6d(fit.information / std::max(1.0, fit.chi2 / dof));
  };
  auto fill_icp = [&](const internal::IcpRun& run) {
    est.icp_iterations = run.iterations;
    est.icp_converged = run.converged;
    est.icp_source_points = run.fit.source_points;
    est.icp_correspondences = run.fit.correspondences;
    est.icp_overlap = run.fit.overlap;
    est.icp_rms_m = run.fit.rms_m;
    est.geometric_constraint = run.fit.constraint;
  };

  Rigid3d result;
  Matrix6d information = Matrix6d::Zero();
  if (icp.method != IcpMethod::kNone) {
    const auto icp_start = Clock::now();
    const std::vector<Eigen::Vector3f> source =
        cur.cloud.Sample(icp.max_source_points);
    char detail[256];
    if (features_ok) {
      // The PCL methods have only the dense term: on weak geometry they
      // would slide, so they are not run there.
      bool degenerate = false;
      if (icp.method != IcpMethod::kRgbdIcp) {
        const internal::DenseFit before =
            internal::EvaluateDenseFit(source,
                                       ref.cloud,
                                       feature_estimate,
                                       icp.max_correspondence_distance_m,
                                       options.noise);
        est.geometric_constraint = before.constraint;
        degenerate = before.constraint < icp.min_constraint_ratio;
        if (degenerate) {
          std::snprintf(detail,
                        sizeof(detail),
                        "geometry constraint %.4f < %.4f before ICP",
                        before.constraint,
                        icp.min_constraint_ratio);
          est.icp_detail = detail;
        }
      }
      std::optional<internal::IcpRun> run;
      if (!degenerate) {
        RFS_ASSIGN_OR_RETURN(run,
                             internal::RunIcp(source,
                                              ref.cloud,
                                              feature_estimate,
                                              pairs,
                                              icp,
                                              options.noise));
        fill_icp(*run);
        degenerate = run->objective_constraint < icp.min_constraint_ratio;
        if (degenerate) {
          std::snprintf(detail,
                        sizeof(detail),
                        "objective constraint %.4f < %.4f",
                        run->objective_constraint,
                        icp.min_constraint_ratio);
          est.icp_detail = detail;
        }
      }
      if (degenerate) {
        est.icp = IcpOutcome::kRejectedDegenerate;
      } else {
        const auto [dt, dr] =
            Difference(feature_estimate, run->reference_T_source);
        est.icp_correction_translation_m = dt;
        est.icp_correction_rotation_rad = dr;
        int agreeing = 0;
        for (int k = 0; k < static_cast<int>(pairs.size()); ++k) {
          const internal::FeaturePair& p = pairs[k];
          const double z = std::max(p.source.z(), p.target.z());
          const double th = kAgreementFactor *
                            (options.ransac.inlier_threshold_m +
                             options.ransac.inlier_threshold_per_m2 * z * z);
          if ((run->reference_T_source * p.source - p.target).squaredNorm() <
              th * th)
            ++agreeing;
        }
        est.feature_agreement =
            static_cast<double>(agreeing) / static_cast<double>(pairs.size());
        std::string why;
        if (!run->converged)
          why = "did not converge (" + run->stop_reason + ")";
        else if (run->fit.overlap < icp.min_overlap)
          why = "overlap " + std::to_string(run->fit.overlap) + " < " +
                std::to_string(icp.min_overlap);
        else if (NormalizedRms(run->fit) > icp.max_normalized_rms)
          why = "normalised rms " + std::to_string(NormalizedRms(run->fit)) +
                " > " + std::to_string(icp.max_normalized_rms);
        else if (dt > icp.max_correction_translation_m ||
                 dr > icp.max_correction_rotation_rad)
          why = "moved the feature estimate by " + std::to_string(dt) + " m, " +
                std::to_string(RadToDeg(dr)) + " deg";
        else if (est.feature_agreement < icp.min_feature_agreement)
          why = "only " + std::to_string(est.feature_agreement) +
                " of the feature inliers still agree";
        if (why.empty()) {
          est.icp = IcpOutcome::kAccepted;
          result = run->reference_T_source;
          const internal::DenseFit& fit = run->fit;
          information = feature_information(result) + dense_information(fit);
        } else {
          est.icp = IcpOutcome::kRejectedDiverged;
          est.icp_detail = why;
        }
      }
      if (est.icp != IcpOutcome::kAccepted) {
        result = feature_estimate;
        information = feature_information(result);
      }
      est.source = est.icp == IcpOutcome::kAccepted
                       ? MotionSource::kFeaturesAndIcp
                       : MotionSource::kFeatures;
      est.icp_ms = MsSince(icp_start);
    } else {
      // Features failed (or are off): ICP alone from the prior, with the
      // stricter checks, since nothing else vouches for it.
      RFS_ASSIGN_OR_RETURN(
          internal::IcpRun run,
          internal::RunIcp(source, ref.cloud, prior, {}, icp, options.noise));
      fill_icp(run);
      est.icp_ms = MsSince(icp_start);
      const auto [dt, dr] = Difference(prior, run.reference_T_source);
      est.icp_correction_translation_m = dt;
      est.icp_correction_rotation_rad = dr;
      const std::string features_said =
          options.use_features ? "features: " + feature_detail + "; icp: "
                               : std::string("icp: ");
      if (run.fit.constraint < icp.min_constraint_ratio) {
        est.icp = IcpOutcome::kRejectedDegenerate;
        std::snprintf(detail,
                      sizeof(detail),
                      "geometry constraint %.4f < %.4f (a plane or a "
                      "corridor leaves the motion free)",
                      run.fit.constraint,
                      icp.min_constraint_ratio);
        return finish(MotionFailure::kDegenerateGeometry,
                      features_said + detail);
      }
      std::string why;
      if (!run.converged)
        why = "did not converge (" + run.stop_reason + ")";
      else if (run.fit.overlap < options.icp_only_min_overlap)
        why = "overlap " + std::to_string(run.fit.overlap) + " < " +
              std::to_string(options.icp_only_min_overlap);
      else if (NormalizedRms(run.fit) > icp.max_normalized_rms)
        why = "normalised rms " + std::to_string(NormalizedRms(run.fit)) +
              " > " + std::to_string(icp.max_normalized_rms);
      else if (dt > options.icp_only_max_translation_m ||
               dr > options.icp_only_max_rotation_rad)
        why = "moved " + std::to_string(dt) + " m, " +
              std::to_string(RadToDeg(dr)) + " deg from the prior";
      if (!why.empty()) {
        est.icp = IcpOutcome::kRejectedDiverged;
        est.icp_detail = why;
        return finish(MotionFailure::kIcpDiverged, features_said + why);
      }
      est.icp = IcpOutcome::kAccepted;
      est.source = MotionSource::kIcp;
      result = run.reference_T_source;
      information = dense_information(run.fit);
    }
  } else {
    if (!features_ok) return finish(feature_failure, feature_detail);
    est.source = MotionSource::kFeatures;
    result = feature_estimate;
    information = feature_information(result);
  }

  if (result.translation().norm() > options.max_translation_m ||
      result.angle_rad() > options.max_rotation_rad) {
    char detail[160];
    std::snprintf(detail,
                  sizeof(detail),
                  "%.3f m, %.1f deg between the frames (limits %.3f m, %.1f "
                  "deg)",
                  result.translation().norm(),
                  RadToDeg(result.angle_rad()),
                  options.max_translation_m,
                  RadToDeg(options.max_rotation_rad));
    return finish(MotionFailure::kImplausibleMotion, detail);
  }
  est.reference_T_current = result;
  est.information = information;
  est.covariance = CovarianceOf(information);
  est.elapsed_ms = MsSince(start);
  return est;
}

}  // namespace rfs::slam
