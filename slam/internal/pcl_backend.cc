#include "slam/internal/pcl_backend.h"

#include <pcl/filters/uniform_sampling.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <exception>
#include <functional>
#include <limits>

namespace rfs::slam::internal {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

struct IcpCloud::Impl {
  // The moving side: the voxel-grid cloud.
  std::vector<Eigen::Vector3f> points;
  // The reference side: the organised grid of every stride-th pixel, with
  // its points and normals (NaN where there is none), looked up by
  // projection; and, for the PCL methods, the voxel grid of points with
  // normals they search with their own kd-tree.
  bool has_reference = false;
  int stride = 1;
  int grid_w = 0, grid_h = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
  std::vector<Eigen::Vector3f> grid_points;
  std::vector<Eigen::Vector3f> grid_normals;
  int grid_valid = 0;
  pcl::PointCloud<pcl::PointNormal>::Ptr reference_normals;
  pcl::PointCloud<pcl::PointXYZ>::Ptr reference_xyz;
};

struct IcpAccess {
  static const IcpCloud::Impl& Get(const IcpCloud& cloud) {
    return *cloud.impl_;
  }
};

namespace {

// The smallest over the largest eigenvalue of a symmetric 6x6 matrix (0 when
// it has none positive).
double EigenRatio(const Matrix6d& h) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(h, Eigen::EigenvaluesOnly);
  const Vector6d values = eig.eigenvalues();
  const double largest = values.maxCoeff();
  if (!(largest > 0)) return 0;
  return std::max(0.0, values.minCoeff()) / largest;
}

// Solves h x = -g where h may be (nearly) singular: directions whose
// eigenvalue is below 1e-10 of the largest are left unchanged rather than
// sent to infinity.
Vector6d SolveStep(const Matrix6d& h, const Vector6d& g) {
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(h);
  const Vector6d values = eig.eigenvalues();
  const double floor = std::max(values.maxCoeff(), 0.0) * 1e-10;
  const Eigen::Matrix<double, 6, 6>& v = eig.eigenvectors();
  Vector6d projected = v.transpose() * g;
  for (int i = 0; i < 6; ++i)
    projected(i) = values(i) > floor ? -projected(i) / values(i) : 0.0;
  return v * projected;
}

// Left update about a centre c: points move as c + R (p - c) + t.
Rigid3d UpdateAbout(const Vector6d& step,
                    const Eigen::Vector3d& center,
                    const Rigid3d& current) {
  const Eigen::Vector3d w = step.tail<3>();
  const double angle = w.norm();
  const Eigen::Quaterniond r =
      angle > 0 ? Eigen::Quaterniond(Eigen::AngleAxisd(angle, w / angle))
                : Eigen::Quaterniond::Identity();
  const Rigid3d delta(center - r * center + step.head<3>(), r);
  return delta * current;
}

struct Pair {
  Eigen::Vector3d moved;   // T p.
  Eigen::Vector3d target;  // Closest reference point.
  Eigen::Vector3d normal;  // Its normal.
};

// Pairs each source point, moved by T, with the closest valid reference
// grid point among the 3x3 grid cells around its projection (projective
// data association, as KinectFusion's, widened to a small window so that it
// approximates Henry's closest points), within max_distance_m or three
// depth sigmas of the reference point, whichever is larger (far Kinect
// depth is centimetres off; a fixed gate would drop exactly the far
// surfaces that still constrain the motion).
std::vector<Pair> FindPairs(const std::vector<Eigen::Vector3f>& source,
                            const IcpCloud::Impl& target,
                            const Rigid3d& t,
                            double max_distance_m,
                            const SensorNoiseModel& noise) {
  std::vector<Pair> pairs;
  pairs.reserve(source.size());
  const Eigen::Matrix3f r = t.rotation().toRotationMatrix().cast<float>();
  const Eigen::Vector3f tr = t.translation().cast<float>();
  const float max_sq = static_cast<float>(max_distance_m * max_distance_m);
  const float floor = static_cast<float>(3 * noise.depth_noise_floor_m);
  const float per_m2 = static_cast<float>(3 * noise.depth_noise_per_m2);
  const float inv_stride = 1.0f / static_cast<float>(target.stride);
  const float fx = static_cast<float>(target.fx);
  const float fy = static_cast<float>(target.fy);
  const float cx = static_cast<float>(target.cx);
  const float cy = static_cast<float>(target.cy);
  for (const Eigen::Vector3f& p : source) {
    const Eigen::Vector3f moved = r * p + tr;
    if (!(moved.z() > 0)) continue;
    const float u = (fx * moved.x() / moved.z() + cx) * inv_stride;
    const float v = (fy * moved.y() / moved.z() + cy) * inv_stride;
    const int gx = static_cast<int>(std::lround(u));
    const int gy = static_cast<int>(std::lround(v));
    if (gx < 0 || gy < 0 || gx >= target.grid_w || gy >= target.grid_h)
      continue;
    int best = -1;
    float best_sq = std::numeric_limits<float>::infinity();
    for (int y = std::max(0, gy - 1); y <= std::min(target.grid_h - 1, gy + 1);
         ++y) {
      for (int x = std::max(0, gx - 1);
           x <= std::min(target.grid_w - 1, gx + 1);
           ++x) {
        const int k = y * target.grid_w + x;
        const Eigen::Vector3f& q = target.grid_points[k];
        if (!std::isfinite(q.z()) || !std::isfinite(target.grid_normals[k].z()))
          continue;
        const float d = (q - moved).squaredNorm();
        const float gate = floor + per_m2 * q.z() * q.z();
        if (d <= best_sq && d <= std::max(max_sq, gate * gate)) {
          best_sq = d;
          best = k;
        }
      }
    }
    if (best < 0) continue;
    pairs.push_back({moved.cast<double>(),
                     target.grid_points[best].cast<double>(),
                     target.grid_normals[best].cast<double>()});
  }
  return pairs;
}

// Gelfand et al.'s normalised Hessian rows for a plane pair and a point
// pair, with rotations about `center` scaled by `radius`.
void AddPlaneRow(const Pair& p,
                 const Eigen::Vector3d& center,
                 double radius,
                 double weight,
                 Matrix6d& h) {
  Vector6d j;
  j.head<3>() = p.normal;
  j.tail<3>() = (p.moved - center).cross(p.normal) / radius;
  h += weight * j * j.transpose();
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

DenseFit FitFromPairs(const std::vector<Pair>& pairs,
                      int source_points,
                      const SensorNoiseModel& noise) {
  DenseFit fit;
  fit.source_points = source_points;
  fit.correspondences = static_cast<int>(pairs.size());
  fit.overlap = source_points > 0
                    ? static_cast<double>(pairs.size()) / source_points
                    : 0.0;
  if (pairs.empty()) return fit;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  for (const Pair& p : pairs) center += p.moved;
  center /= static_cast<double>(pairs.size());
  double radius = 0;
  for (const Pair& p : pairs) radius += (p.moved - center).norm();
  radius = std::max(radius / static_cast<double>(pairs.size()), 1e-6);
  Matrix6d normalized = Matrix6d::Zero();
  double sum_sq = 0;
  for (const Pair& p : pairs) {
    const double r = p.normal.dot(p.moved - p.target);
    const double sigma = DepthSigma(noise, p.target.z());
    sum_sq += r * r;
    fit.chi2 += r * r / (sigma * sigma);
    AddPlaneRow(p, center, radius, 1.0, normalized);
    Vector6d j;
    j.head<3>() = p.normal;
    j.tail<3>() = p.moved.cross(p.normal);
    fit.information += j * j.transpose() / (sigma * sigma);
  }
  fit.rms_m = std::sqrt(sum_sq / static_cast<double>(pairs.size()));
  fit.constraint = EigenRatio(normalized);
  return fit;
}

std::string ConvergenceStateName(
    pcl::registration::DefaultConvergenceCriteria<float>::ConvergenceState s) {
  using C = pcl::registration::DefaultConvergenceCriteria<float>;
  switch (s) {
    case C::CONVERGENCE_CRITERIA_ITERATIONS:
      return "iteration limit";
    case C::CONVERGENCE_CRITERIA_TRANSFORM:
      return "transform change below epsilon";
    case C::CONVERGENCE_CRITERIA_ABS_MSE:
      return "absolute MSE below epsilon";
    case C::CONVERGENCE_CRITERIA_REL_MSE:
      return "relative MSE change below epsilon";
    case C::CONVERGENCE_CRITERIA_NO_CORRESPONDENCES:
      return "no correspondences";
    case C::CONVERGENCE_CRITERIA_FAILURE_AFTER_MAX_ITERATIONS:
      return "failure after max iterations";
    case C::CONVERGENCE_CRITERIA_NOT_CONVERGED:
      break;
  }
  return "not converged";
}

Rigid3d FromMatrix4f(const Eigen::Matrix4f& m) {
  const Eigen::Matrix4d d = m.cast<double>();
  // The nearest rotation, as PCL accumulates float products.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      d.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1;
    r = u * svd.matrixV().transpose();
  }
  return Rigid3d(d.topRightCorner<3, 1>(), Eigen::Quaterniond(r));
}

StatusOr<IcpRun> RunRgbdIcp(const std::vector<Eigen::Vector3f>& source,
                            const IcpCloud::Impl& target,
                            const Rigid3d& initial,
                            std::span<const FeaturePair> features,
                            const IcpOptions& o,
                            const SensorNoiseModel& noise) {
  IcpRun run;
  Rigid3d t = initial;
  const double alpha = features.empty() ? 0.0 : o.feature_weight;
  double distance = o.max_correspondence_distance_m;
  Matrix6d last_normalized = Matrix6d::Zero();
  run.stop_reason = "iteration limit";
  for (int it = 0; it < o.max_iterations; ++it) {
    const bool at_floor = distance <= o.min_correspondence_distance_m;
    const std::vector<Pair> pairs =
        FindPairs(source, target, t, distance, noise);
    if (pairs.size() < 6 && (features.empty() || alpha >= 1.0)) {
      run.stop_reason =
          "too few correspondences (" + std::to_string(pairs.size()) + ")";
      break;
    }
    // Centre and scale of the moved points, for a well-conditioned step and
    // Gelfand's ratio.
    Eigen::Vector3d center = Eigen::Vector3d::Zero();
    const Eigen::Matrix3d rot = t.rotation().toRotationMatrix();
    std::vector<Eigen::Vector3d> moved_features;
    moved_features.reserve(features.size());
    for (const FeaturePair& f : features)
      moved_features.push_back(rot * f.source + t.translation());
    for (const Pair& p : pairs) center += p.moved;
    for (const Eigen::Vector3d& f : moved_features) center += f;
    const double count =
        static_cast<double>(pairs.size() + moved_features.size());
    center /= count;
    double radius = 0;
    for (const Pair& p : pairs) radius += (p.moved - center).norm();
    for (const Eigen::Vector3d& f : moved_features)
      radius += (f - center).norm();
    radius = std::max(radius / count, 1e-6);

    // Unknowns: (t, r * radius), rotation about the centre.
    Matrix6d h = Matrix6d::Zero();
    Vector6d g = Vector6d::Zero();
    const double dense_weight =
        pairs.empty() ? 0.0 : (1.0 - alpha) / static_cast<double>(pairs.size());
    for (const Pair& p : pairs) {
      Vector6d j;
      j.head<3>() = p.normal;
      j.tail<3>() = (p.moved - center).cross(p.normal) / radius;
      const double r = p.normal.dot(p.moved - p.target);
      const double sigma = DepthSigma(noise, p.target.z());
      const double w = dense_weight / (sigma * sigma);
      h += w * j * j.transpose();
      g += w * j * r;
    }
    if (!moved_features.empty()) {
      const double feature_weight =
          alpha / static_cast<double>(features.size());
      for (size_t i = 0; i < features.size(); ++i) {
        Eigen::Matrix<double, 3, 6> j;
        j.leftCols<3>() = Eigen::Matrix3d::Identity();
        j.rightCols<3>() = -Skew(moved_features[i] - center) / radius;
        const Eigen::Vector3d r = moved_features[i] - features[i].target;
        const Eigen::Matrix3d w =
            feature_weight *
            (rot * features[i].source_covariance * rot.transpose() +
             features[i].target_covariance)
                .inverse();
        h += j.transpose() * w * j;
        g += j.transpose() * w * r;
      }
    }
    last_normalized = h;
    Vector6d step = SolveStep(h, g);
    step.tail<3>() /= radius;
    t = UpdateAbout(step, center, t);
    run.iterations = it + 1;
    if (at_floor && step.head<3>().norm() < o.convergence_translation_m &&
        step.tail<3>().norm() < o.convergence_rotation_rad) {
      run.converged = true;
      run.stop_reason = "update below the thresholds";
      break;
    }
    distance = std::max(o.min_correspondence_distance_m, distance * 0.7);
  }
  run.reference_T_source = t;
  run.objective_constraint = EigenRatio(last_normalized);
  return run;
}

// Counts PCL's iterations through its per-iteration callback.
template <typename Registration, typename Point>
void CountIterations(Registration& registration, int& iterations) {
  std::function<typename Registration::UpdateVisualizerCallbackSignature>
      callback = [&iterations](const pcl::PointCloud<Point>&,
                               const pcl::Indices&,
                               const pcl::PointCloud<Point>&,
                               const pcl::Indices&) { ++iterations; };
  registration.registerVisualizationCallback(callback);
}

StatusOr<IcpRun> RunPclIcp(const std::vector<Eigen::Vector3f>& source,
                           const IcpCloud::Impl& target,
                           const Rigid3d& initial,
                           const IcpOptions& o) {
  IcpRun run;
  const Eigen::Matrix4f guess = initial.matrix().cast<float>();
  if (o.method == IcpMethod::kPointToPlane) {
    pcl::PointCloud<pcl::PointNormal>::Ptr src(
        new pcl::PointCloud<pcl::PointNormal>);
    src->reserve(source.size());
    for (const Eigen::Vector3f& p : source) {
      pcl::PointNormal q;
      q.x = p.x();
      q.y = p.y();
      q.z = p.z();
      q.normal_x = q.normal_y = q.normal_z = 0;
      q.curvature = 0;
      src->push_back(q);
    }
    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>
        icp;
    icp.setInputSource(src);
    icp.setInputTarget(target.reference_normals);
    icp.setMaxCorrespondenceDistance(o.max_correspondence_distance_m);
    icp.setMaximumIterations(o.max_iterations);
    icp.setTransformationEpsilon(o.convergence_translation_m *
                                 o.convergence_translation_m);
    icp.setTransformationRotationEpsilon(std::cos(o.convergence_rotation_rad));
    CountIterations<decltype(icp), pcl::PointNormal>(icp, run.iterations);
    pcl::PointCloud<pcl::PointNormal> aligned;
    icp.align(aligned, guess);
    run.converged = icp.hasConverged();
    run.stop_reason =
        ConvergenceStateName(icp.getConvergeCriteria()->getConvergenceState());
    run.reference_T_source = FromMatrix4f(icp.getFinalTransformation());
  } else {
    pcl::PointCloud<pcl::PointXYZ>::Ptr src(new pcl::PointCloud<pcl::PointXYZ>);
    src->reserve(source.size());
    for (const Eigen::Vector3f& p : source)
      src->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    gicp.setInputSource(src);
    gicp.setInputTarget(target.reference_xyz);
    gicp.setMaxCorrespondenceDistance(o.max_correspondence_distance_m);
    gicp.setMaximumIterations(o.max_iterations);
    gicp.setTransformationEpsilon(o.convergence_translation_m *
                                  o.convergence_translation_m);
    gicp.setRotationEpsilon(o.convergence_rotation_rad *
                            o.convergence_rotation_rad);
    CountIterations<decltype(gicp), pcl::PointXYZ>(gicp, run.iterations);
    pcl::PointCloud<pcl::PointXYZ> aligned;
    gicp.align(aligned, guess);
    run.converged = gicp.hasConverged();
    run.stop_reason = run.converged ? "converged" : "not converged";
    run.reference_T_source = FromMatrix4f(gicp.getFinalTransformation());
  }
  return run;
}

// Normals of the organised reference grid: the cross product of the
// horizontal and vertical tangents spanning +-k cells (central differences,
// one-sided next to a hole or a depth jump, as on KinectFusion's vertex
// map), then averaged over the 3x3 cells of the same surface. PCL's
// integral-image estimator needs every pixel of its window valid and lost a
// quarter of the TUM desk's points (measured); this keeps a normal
// wherever a surface has depth on both axes.
void ComputeGridNormals(IcpCloud::Impl& m, const IcpOptions& options) {
  const int w = m.grid_w;
  const int h = m.grid_h;
  const int k = options.normal_step_cells;
  // Neighbours whose depth differs by more than this share of the depth
  // over the span belong to another surface.
  constexpr float kJump = 0.05f;
  auto point = [&](int x, int y) -> const Eigen::Vector3f* {
    if (x < 0 || y < 0 || x >= w || y >= h) return nullptr;
    const Eigen::Vector3f& p = m.grid_points[static_cast<size_t>(y) * w + x];
    return std::isfinite(p.z()) ? &p : nullptr;
  };
  auto same = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::abs(a.z() - b.z()) <= kJump * a.z();
  };
  auto tangent = [&](const Eigen::Vector3f& p,
                     const Eigen::Vector3f* plus,
                     const Eigen::Vector3f* minus,
                     Eigen::Vector3f& out) {
    const bool has_plus = plus != nullptr && same(p, *plus);
    const bool has_minus = minus != nullptr && same(p, *minus);
    if (has_plus && has_minus)
      out = *plus - *minus;
    else if (has_plus)
      out = *plus - p;
    else if (has_minus)
      out = p - *minus;
    else
      return false;
    return true;
  };
  std::vector<Eigen::Vector3f> raw(
      m.grid_points.size(),
      Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN()));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3f* p = point(x, y);
      if (p == nullptr) continue;
      Eigen::Vector3f tx, ty;
      if (!tangent(*p, point(x + k, y), point(x - k, y), tx) ||
          !tangent(*p, point(x, y + k), point(x, y - k), ty))
        continue;
      Eigen::Vector3f n = tx.cross(ty);
      const float norm = n.norm();
      if (!(norm > 1e-12f)) continue;
      n /= norm;
      if (n.dot(*p) > 0) n = -n;  // Towards the camera.
      raw[static_cast<size_t>(y) * w + x] = n;
    }
  }
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const size_t i = static_cast<size_t>(y) * w + x;
      if (!std::isfinite(raw[i].z())) continue;
      const Eigen::Vector3f& p = m.grid_points[i];
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const Eigen::Vector3f* q = point(x + dx, y + dy);
          if (q == nullptr || !same(p, *q)) continue;
          const Eigen::Vector3f& n =
              raw[static_cast<size_t>(y + dy) * w + x + dx];
          if (std::isfinite(n.z())) sum += n;
        }
      }
      const float norm = sum.norm();
      if (norm > 1e-6f) m.grid_normals[i] = sum / norm;
    }
  }
}

}  // namespace

IcpCloud::IcpCloud(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
IcpCloud::IcpCloud(IcpCloud&&) noexcept = default;
IcpCloud& IcpCloud::operator=(IcpCloud&&) noexcept = default;
IcpCloud::~IcpCloud() = default;

bool IcpCloud::has_reference() const { return impl_->has_reference; }
const std::vector<Eigen::Vector3f>& IcpCloud::points() const {
  return impl_->points;
}
int IcpCloud::reference_points() const { return impl_->grid_valid; }

std::vector<Eigen::Vector3f> IcpCloud::Sample(int max_points) const {
  const std::vector<Eigen::Vector3f>& all = impl_->points;
  if (max_points <= 0 || all.size() <= static_cast<size_t>(max_points))
    return all;
  std::vector<Eigen::Vector3f> out;
  out.reserve(static_cast<size_t>(max_points));
  const double step = static_cast<double>(all.size()) / max_points;
  for (int i = 0; i < max_points; ++i)
    out.push_back(all[static_cast<size_t>(i * step)]);
  return out;
}

StatusOr<IcpCloud> IcpCloud::FromFrame(const RgbdFrame& frame,
                                       const IcpOptions& options) {
  auto impl = std::make_unique<Impl>();
  const int w = frame.camera.width_px;
  const int h = frame.camera.height_px;
  const int s = std::max(1, options.pixel_stride);
  try {
    pcl::PointCloud<pcl::PointXYZ>::Ptr strided(
        new pcl::PointCloud<pcl::PointXYZ>);
    strided->reserve(static_cast<size_t>(w / s + 1) * (h / s + 1));
    for (int y = 0; y < h; y += s) {
      for (int x = 0; x < w; x += s) {
        const float z = frame.depth_at(x, y);
        if (z <= 0) continue;
        const Eigen::Vector3f p =
            frame.PointAt(static_cast<float>(x), static_cast<float>(y), z);
        strided->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
    }
    if (!strided->empty()) {
      // One measured point per voxel (the one nearest the voxel's centre):
      // a voxel-grid centroid would sit off the surface at edges and
      // corners, and ICP would pull the clouds by that bias.
      pcl::UniformSampling<pcl::PointXYZ> grid;
      grid.setRadiusSearch(options.voxel_size_m);
      grid.setInputCloud(strided);
      pcl::PointCloud<pcl::PointXYZ> reduced;
      grid.filter(reduced);
      impl->points.reserve(reduced.size());
      for (const pcl::PointXYZ& p : reduced)
        impl->points.emplace_back(p.x, p.y, p.z);
    }
  } catch (const std::exception& e) {
    return InternalError(std::string("PCL: ") + e.what(), "ICP cloud");
  }
  return IcpCloud(std::move(impl));
}

Status IcpCloud::BuildReference(const RgbdFrame& frame,
                                const IcpOptions& options) {
  Impl& m = *impl_;
  const bool pcl_method = options.method == IcpMethod::kPointToPlane ||
                          options.method == IcpMethod::kGeneralized;
  if (m.has_reference && (!pcl_method || m.reference_normals))
    return Status::Ok();
  const int s = std::max(1, options.pixel_stride);
  const int w = frame.camera.width_px / s;
  const int h = frame.camera.height_px / s;
  if (frame.depth_m.size() !=
      static_cast<size_t>(frame.camera.width_px) * frame.camera.height_px) {
    return FailedPreconditionError(
        "the frame's depth is gone (ReleaseImages before PrepareAsReference)");
  }
  try {
    if (!m.has_reference) {
      const float nan = std::numeric_limits<float>::quiet_NaN();
      m.stride = s;
      m.grid_w = w;
      m.grid_h = h;
      m.fx = frame.camera.fx;
      m.fy = frame.camera.fy;
      m.cx = frame.camera.cx;
      m.cy = frame.camera.cy;
      const size_t cells = static_cast<size_t>(w) * h;
      m.grid_points.assign(cells, Eigen::Vector3f::Constant(nan));
      m.grid_normals.assign(cells, Eigen::Vector3f::Constant(nan));
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const float z = frame.depth_at(x * s, y * s);
          if (z <= 0) continue;
          m.grid_points[static_cast<size_t>(y) * w + x] = frame.PointAt(
              static_cast<float>(x * s), static_cast<float>(y * s), z);
        }
      }
      ComputeGridNormals(m, options);
      m.grid_valid = 0;
      for (const Eigen::Vector3f& n : m.grid_normals)
        m.grid_valid += std::isfinite(n.z()) ? 1 : 0;
      m.has_reference = true;
    }
    if (pcl_method && !m.reference_normals) {
      pcl::PointCloud<pcl::PointNormal>::Ptr with_normals(
          new pcl::PointCloud<pcl::PointNormal>);
      with_normals->reserve(static_cast<size_t>(m.grid_valid));
      for (size_t i = 0; i < m.grid_points.size(); ++i) {
        if (!std::isfinite(m.grid_normals[i].z())) continue;
        pcl::PointNormal q;
        q.x = m.grid_points[i].x();
        q.y = m.grid_points[i].y();
        q.z = m.grid_points[i].z();
        q.normal_x = m.grid_normals[i].x();
        q.normal_y = m.grid_normals[i].y();
        q.normal_z = m.grid_normals[i].z();
        q.curvature = 0;
        with_normals->push_back(q);
      }
      m.reference_normals.reset(new pcl::PointCloud<pcl::PointNormal>);
      m.reference_xyz.reset(new pcl::PointCloud<pcl::PointXYZ>);
      if (!with_normals->empty()) {
        pcl::VoxelGrid<pcl::PointNormal> grid;
        const float leaf = static_cast<float>(options.voxel_size_m / 2);
        grid.setLeafSize(leaf, leaf, leaf);
        grid.setInputCloud(with_normals);
        pcl::PointCloud<pcl::PointNormal> reduced;
        grid.filter(reduced);
        // Averaged normals are renormalised; voxels whose normals cancel
        // (thin structures seen from both sides) are dropped.
        for (pcl::PointNormal q : reduced) {
          const Eigen::Vector3f n(q.normal_x, q.normal_y, q.normal_z);
          const float norm = n.norm();
          if (!(norm > 0.5f)) continue;
          q.normal_x = n.x() / norm;
          q.normal_y = n.y() / norm;
          q.normal_z = n.z() / norm;
          m.reference_normals->push_back(q);
          m.reference_xyz->push_back(pcl::PointXYZ(q.x, q.y, q.z));
        }
      }
    }
  } catch (const std::exception& e) {
    return InternalError(std::string("PCL: ") + e.what(), "ICP reference");
  }
  return Status::Ok();
}

DenseFit EvaluateDenseFit(const std::vector<Eigen::Vector3f>& source,
                          const IcpCloud& target,
                          const Rigid3d& reference_T_source,
                          double max_distance_m,
                          const SensorNoiseModel& noise) {
  const IcpCloud::Impl& t = IcpAccess::Get(target);
  if (!t.has_reference)
    return FitFromPairs({}, static_cast<int>(source.size()), noise);
  return FitFromPairs(
      FindPairs(source, t, reference_T_source, max_distance_m, noise),
      static_cast<int>(source.size()),
      noise);
}

StatusOr<IcpRun> RunIcp(const std::vector<Eigen::Vector3f>& source,
                        const IcpCloud& target,
                        const Rigid3d& initial,
                        std::span<const FeaturePair> features,
                        const IcpOptions& options,
                        const SensorNoiseModel& noise) {
  const IcpCloud::Impl& t = IcpAccess::Get(target);
  const bool pcl_method = options.method == IcpMethod::kPointToPlane ||
                          options.method == IcpMethod::kGeneralized;
  if (!t.has_reference || (pcl_method && !t.reference_normals))
    return FailedPreconditionError("the reference cloud has no normals yet");
  IcpRun run;
  run.reference_T_source = initial;
  if (t.grid_valid == 0 || source.empty() ||
      (pcl_method && t.reference_xyz->empty())) {
    run.stop_reason = "empty cloud";
    run.fit = FitFromPairs({}, static_cast<int>(source.size()), noise);
    return run;
  }
  try {
    switch (options.method) {
      case IcpMethod::kRgbdIcp: {
        RFS_ASSIGN_OR_RETURN(
            run, RunRgbdIcp(source, t, initial, features, options, noise));
        break;
      }
      case IcpMethod::kPointToPlane:
      case IcpMethod::kGeneralized: {
        RFS_ASSIGN_OR_RETURN(run, RunPclIcp(source, t, initial, options));
        break;
      }
      case IcpMethod::kNone:
        run.stop_reason = "ICP off";
        break;
    }
  } catch (const std::exception& e) {
    return InternalError(std::string("PCL: ") + e.what(), "ICP");
  }
  run.fit = FitFromPairs(FindPairs(source,
                                   t,
                                   run.reference_T_source,
                                   options.min_correspondence_distance_m,
                                   noise),
                         static_cast<int>(source.size()),
                         noise);
  if (options.method != IcpMethod::kRgbdIcp)
    run.objective_constraint = run.fit.constraint;
  return run;
}

}  // namespace rfs::slam::internal
