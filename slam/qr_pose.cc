#include "slam/qr_pose.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "core/angle.h"

namespace rfs::slam {
namespace {

// Whether p lies inside the convex quadrilateral q (either winding).
bool InsideQuad(const std::array<Eigen::Vector2d, 4>& q,
                const Eigen::Vector2d& p) {
  int sign = 0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d a = q[static_cast<size_t>(i)];
    const Eigen::Vector2d b = q[static_cast<size_t>((i + 1) % 4)];
    const double cross =
        (b.x() - a.x()) * (p.y() - a.y()) - (b.y() - a.y()) * (p.x() - a.x());
    const int s = cross > 0 ? 1 : (cross < 0 ? -1 : 0);
    if (s == 0) continue;
    if (sign == 0) sign = s;
    if (s != sign) return false;
  }
  return true;
}

struct Plane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // Unit.
  double offset = 0;  // normal . p = offset on the plane.
  double Distance(const Eigen::Vector3d& p) const {
    return std::abs(normal.dot(p) - offset);
  }
};

// Least-squares plane through points (the smallest principal axis).
Plane FitPlane(const std::vector<Eigen::Vector3d>& points,
               const std::vector<size_t>& subset) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const size_t i : subset) mean += points[i];
  mean /= static_cast<double>(subset.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const size_t i : subset) {
    const Eigen::Vector3d d = points[i] - mean;
    scatter += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Plane plane;
  plane.normal = eig.eigenvectors().col(0).normalized();
  plane.offset = plane.normal.dot(mean);
  return plane;
}

struct DepthEstimate {
  Eigen::Vector3d center;
  Eigen::Vector3d normal;
  int points = 0;
  int inliers = 0;
  double rms_m = 0;
};

// Empty optional with a reason when the depth cannot give an estimate.
std::optional<DepthEstimate> EstimateFromDepth(const QrSighting& sighting,
                                               const DepthImage& depth,
                                               const RgbdGeometry& geometry,
                                               const QrPoseOptions& options,
                                               std::string& why_not) {
  const Eigen::Vector2d center_px = sighting.Center();
  std::array<Eigen::Vector2d, 4> quad;
  for (size_t k = 0; k < 4; ++k) {
    quad[k] = center_px + (1.0 - options.quad_shrink_fraction) *
                              (sighting.corners_px[k] - center_px);
  }
  // The depth pixels that can map inside the quad: its corners' rays between
  // 0.2 m and 10 m, projected into the depth camera.
  const Rigid3d depth_T_camera = geometry.camera_T_depth.inverse();
  double u0 = depth.width_px, v0 = depth.height_px, u1 = -1, v1 = -1;
  for (const Eigen::Vector2d& corner : quad) {
    const Eigen::Vector3d ray = geometry.rgb.Unproject(corner);
    for (const double z : {0.2, 10.0}) {
      const auto px = geometry.depth.Project(depth_T_camera * (z * ray));
      if (!px) continue;
      u0 = std::min(u0, px->x());
      v0 = std::min(v0, px->y());
      u1 = std::max(u1, px->x());
      v1 = std::max(v1, px->y());
    }
  }
  const int iu0 = std::max(0, static_cast<int>(std::floor(u0)) - 1);
  const int iv0 = std::max(0, static_cast<int>(std::floor(v0)) - 1);
  const int iu1 =
      std::min(depth.width_px - 1, static_cast<int>(std::ceil(u1)) + 1);
  const int iv1 =
      std::min(depth.height_px - 1, static_cast<int>(std::ceil(v1)) + 1);
  std::vector<Eigen::Vector3d> points;
  for (int v = iv0; v <= iv1; ++v) {
    for (int u = iu0; u <= iu1; ++u) {
      const uint16_t raw = depth.at(u, v);
      if (raw == 0) continue;
      const Eigen::Vector3d p =
          geometry.camera_T_depth *
          geometry.depth.DepthPixelToPoint(Eigen::Vector2d(u, v),
                                           raw * depth.scale_m_per_unit);
      const auto px = geometry.rgb.Project(p);
      if (px && InsideQuad(quad, *px)) points.push_back(p);
    }
  }
  if (static_cast<int>(points.size()) < options.min_depth_points) {
    why_not = std::to_string(points.size()) +
              " valid depth pixels inside the code (need " +
              std::to_string(options.min_depth_points) + ")";
    return std::nullopt;
  }
  auto threshold = [&](const Eigen::Vector3d& p) {
    return options.plane_inlier_m + options.plane_inlier_per_m2 * p.z() * p.z();
  };
  auto inliers_of = [&](const Plane& plane) {
    std::vector<size_t> in;
    for (size_t i = 0; i < points.size(); ++i) {
      if (plane.Distance(points[i]) <= threshold(points[i])) in.push_back(i);
    }
    return in;
  };
  // RANSAC on three points; indices from the raw engine output (the
  // standard fixes mt19937_64's sequence, not the distributions').
  std::mt19937_64 engine(options.seed);
  std::vector<size_t> best;
  for (int it = 0; it < options.ransac_iterations; ++it) {
    const size_t a = engine() % points.size();
    const size_t b = engine() % points.size();
    const size_t c = engine() % points.size();
    const Eigen::Vector3d n =
        (points[b] - points[a]).cross(points[c] - points[a]);
    if (n.norm() < 1e-9) continue;
    Plane plane;
    plane.normal = n.normalized();
    plane.offset = plane.normal.dot(points[a]);
    std::vector<size_t> in = inliers_of(plane);
    if (in.size() > best.size()) best = std::move(in);
  }
  if (best.size() < 3 ||
      static_cast<double>(best.size()) <
          options.min_inlier_fraction * static_cast<double>(points.size())) {
    why_not = "no plane fits the code's depth (" + std::to_string(best.size()) +
              " of " + std::to_string(points.size()) + " points agree)";
    return std::nullopt;
  }
  Plane plane = FitPlane(points, best);
  for (int refine = 0; refine < 2; ++refine) {
    std::vector<size_t> in = inliers_of(plane);
    if (in.size() < 3) break;
    best = std::move(in);
    plane = FitPlane(points, best);
  }
  // The normal points out of the poster, towards the camera.
  if (plane.offset > 0) {
    plane.normal = -plane.normal;
    plane.offset = -plane.offset;
  }
  const Eigen::Vector3d ray = geometry.rgb.Unproject(center_px);
  const double den = plane.normal.dot(ray);
  if (std::abs(den) < 1e-6) {
    why_not = "the code's plane is seen edge-on";
    return std::nullopt;
  }
  DepthEstimate e;
  e.center = (plane.offset / den) * ray;
  e.normal = plane.normal;
  e.points = static_cast<int>(points.size());
  e.inliers = static_cast<int>(best.size());
  double sum2 = 0;
  for (const size_t i : best) {
    const double d = plane.Distance(points[i]);
    sum2 += d * d;
  }
  e.rms_m = std::sqrt(sum2 / static_cast<double>(best.size()));
  return e;
}

struct PnpEstimate {
  Eigen::Vector3d center;
  Eigen::Vector3d normal;
};

StatusOr<PnpEstimate> EstimateFromPnp(const QrSighting& sighting,
                                      const PinholeCamera& camera,
                                      double side_m) {
  const float h = static_cast<float>(0.5 * side_m);
  // IPPE_SQUARE's order; x right and y up as the code reads, so z points out
  // of the code towards the viewer.
  const std::vector<cv::Point3f> object = {
      {-h, h, 0}, {h, h, 0}, {h, -h, 0}, {-h, -h, 0}};
  std::vector<cv::Point2f> image;
  for (const Eigen::Vector2d& c : sighting.corners_px) {
    image.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  }
  const cv::Matx33d k(
      camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  const cv::Vec<double, 5> dist(camera.distortion.k1,
                                camera.distortion.k2,
                                camera.distortion.p1,
                                camera.distortion.p2,
                                camera.distortion.k3);
  cv::Vec3d rvec, tvec;
  try {
    if (!cv::solvePnP(object,
                      image,
                      k,
                      dist,
                      rvec,
                      tvec,
                      false,
                      cv::SOLVEPNP_IPPE_SQUARE)) {
      return FailedPreconditionError(
          "PnP found no pose for the code's corners");
    }
  } catch (const std::exception& e) {
    return InternalError(std::string("PnP failed: ") + e.what());
  }
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  PnpEstimate p;
  p.center = Eigen::Vector3d(tvec[0], tvec[1], tvec[2]);
  p.normal = Eigen::Vector3d(r(0, 2), r(1, 2), r(2, 2)).normalized();
  if (p.normal.dot(p.center) > 0) p.normal = -p.normal;
  return p;
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

Status CheckPoseInputs(const DepthImage* depth,
                       const RgbdGeometry& geometry,
                       std::optional<double> code_side_m) {
  RFS_RETURN_IF_ERROR(geometry.rgb.Validate().WithContext("geometry.rgb"));
  if (depth != nullptr) {
    RFS_RETURN_IF_ERROR(
        geometry.depth.Validate().WithContext("geometry.depth"));
    if (depth->width_px != geometry.depth.width_px ||
        depth->height_px != geometry.depth.height_px ||
        depth->units.size() != static_cast<size_t>(depth->width_px) *
                                   static_cast<size_t>(depth->height_px) ||
        !(depth->scale_m_per_unit > 0)) {
      return InvalidArgumentError(
          "depth image " + std::to_string(depth->width_px) + "x" +
          std::to_string(depth->height_px) +
          " does not match the depth camera or its buffer/scale");
    }
  }
  if (code_side_m && !(*code_side_m > 0 && std::isfinite(*code_side_m))) {
    return InvalidArgumentError("must be positive", "code_side_m");
  }
  return Status::Ok();
}

// The code in the camera frame, with the sigma along the line of sight and
// the heading sigma the estimate itself implies (beyond the model).
struct CameraEstimate {
  Eigen::Vector3d center;
  Eigen::Vector3d normal;
  double along_sigma = 0;
  double heading_extra = 0;
};

// `f`: the RGB camera's mean focal length, px.
CameraEstimate FromDepth(const QrSighting& sighting,
                         const DepthEstimate& depth,
                         double f,
                         const QrPoseOptions& options,
                         QrRelativePose& out) {
  CameraEstimate e;
  e.center = depth.center;
  e.normal = depth.normal;
  out.from_depth = true;
  out.depth_points = depth.points;
  out.plane_inliers = depth.inliers;
  out.plane_rms_m = depth.rms_m;
  const double d = e.center.norm();
  e.along_sigma = options.range_sigma_m + options.range_sigma_per_m2 * d * d;
  // The plane's tilt uncertainty: rms / (extent sqrt(n / 12)).
  const double extent_m = sighting.MeanSidePx() * e.center.z() / f;
  if (extent_m > 0 && depth.inliers > 0) {
    e.heading_extra =
        depth.rms_m / (extent_m * std::sqrt(depth.inliers / 12.0));
  }
  return e;
}

// With a depth estimate, checks PnP against it and fuses the centres when
// they agree; without one, PnP's estimate is the estimate.
void AddPnp(const PnpEstimate& pnp,
            bool have_depth,
            double f,
            double code_side_m,
            const QrPoseOptions& options,
            CameraEstimate& e,
            QrRelativePose& out) {
  out.from_pnp = true;
  const double d = pnp.center.norm();
  const double pnp_sigma = d * d * options.corner_sigma_px / (f * code_side_m);
  if (!have_depth) {
    e.center = pnp.center;
    e.normal = pnp.normal;
    e.along_sigma = pnp_sigma;
    e.heading_extra = 4.0 * options.corner_sigma_px * d / (f * code_side_m);
    return;
  }
  out.pnp_disagreement_m = (pnp.center - e.center).norm();
  out.pnp_disagreement_rad = AngleBetween(pnp.normal, e.normal);
  out.consistent = out.pnp_disagreement_m <= options.max_pnp_disagreement_m &&
                   out.pnp_disagreement_rad <= options.max_pnp_disagreement_rad;
  if (out.consistent) {
    // Inverse-variance fusion of the centres; the plane's normal stays (a
    // 4-corner homography's normal is far noisier than thousands of depth
    // points').
    const double wd = 1.0 / (e.along_sigma * e.along_sigma);
    const double wp = 1.0 / (pnp_sigma * pnp_sigma);
    e.center = (wd * e.center + wp * pnp.center) / (wd + wp);
    e.along_sigma = 1.0 / std::sqrt(wd + wp);
  }
}

// The code's pose in the base frame, onto the floor, and its covariance:
// the sigmas along and across the line of sight, grown with obliquity.
void PlaceOnFloor(const CameraEstimate& e,
                  const RgbdGeometry& geometry,
                  const QrPoseOptions& options,
                  QrRelativePose& out) {
  const Eigen::Vector3d c_base = geometry.base_T_camera * e.center;
  const Eigen::Vector3d n_base = geometry.base_T_camera.rotation() * e.normal;
  out.base_T_qr =
      Rigid2d(c_base.x(), c_base.y(), std::atan2(n_base.y(), n_base.x()));

  const double d = out.distance_m;
  const double gain =
      1.0 + options.obliquity_gain *
                std::tan(std::min(out.obliquity_rad, DegToRad(80.0)));
  const double s_along = e.along_sigma * gain;
  const double s_across =
      (options.lateral_sigma_m + options.lateral_sigma_per_m * d) * gain;
  const double s_heading = std::max(
      (options.heading_sigma_rad + options.heading_sigma_per_m * d) * gain,
      e.heading_extra);
  // Along and across the line of sight, in the floor plane of the base.
  const Eigen::Vector3d eye = geometry.base_T_camera.translation();
  Eigen::Vector2d los(c_base.x() - eye.x(), c_base.y() - eye.y());
  if (los.norm() < 1e-9) los = Eigen::Vector2d::UnitX();
  los.normalize();
  Eigen::Matrix2d r;
  r << los.x(), -los.y(), los.y(), los.x();
  out.covariance.setZero();
  out.covariance.topLeftCorner<2, 2>() =
      r * Eigen::Vector2d(s_along * s_along, s_across * s_across).asDiagonal() *
      r.transpose();
  out.covariance(2, 2) = s_heading * s_heading;
}

}  // namespace

std::string QrRelativePose::Summary() const {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(
      covariance.topLeftCorner<2, 2>());
  char buf[256];
  std::snprintf(buf,
                sizeof(buf),
                "%s: %.2f m, %.1f deg oblique, base_T_qr (%.3f, %.3f, %.1f "
                "deg), sigma %.1f cm / %.2f deg%s",
                from_depth && from_pnp ? "depth+pnp"
                : from_depth           ? "depth"
                                       : "pnp",
                distance_m,
                RadToDeg(obliquity_rad),
                base_T_qr.x(),
                base_T_qr.y(),
                RadToDeg(base_T_qr.theta()),
                100 * std::sqrt(eig.eigenvalues().maxCoeff()),
                RadToDeg(std::sqrt(covariance(2, 2))),
                consistent ? "" : " (depth and PnP disagree)");
  return buf;
}

StatusOr<QrRelativePose> EstimateQrRelativePose(
    const QrSighting& sighting,
    const DepthImage* depth,
    const RgbdGeometry& geometry,
    std::optional<double> code_side_m,
    const QrPoseOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(CheckPoseInputs(depth, geometry, code_side_m));

  QrRelativePose out;
  std::string why_no_depth = "no depth image";
  std::optional<DepthEstimate> from_depth;
  if (depth != nullptr) {
    from_depth =
        EstimateFromDepth(sighting, *depth, geometry, options, why_no_depth);
  }
  std::optional<PnpEstimate> from_pnp;
  if (code_side_m) {
    RFS_ASSIGN_OR_RETURN(PnpEstimate p,
                         EstimateFromPnp(sighting, geometry.rgb, *code_side_m));
    from_pnp = p;
  }
  if (!from_depth && !from_pnp) {
    return FailedPreconditionError("no relative pose for code '" +
                                   sighting.text + "': " + why_no_depth +
                                   " and no printed size for PnP");
  }

  const double f = 0.5 * (geometry.rgb.fx + geometry.rgb.fy);
  CameraEstimate estimate;
  if (from_depth) {
    estimate = FromDepth(sighting, *from_depth, f, options, out);
  }
  if (from_pnp) {
    AddPnp(*from_pnp,
           from_depth.has_value(),
           f,
           *code_side_m,
           options,
           estimate,
           out);
  }
  out.camera_center_m = estimate.center;
  out.camera_normal = estimate.normal;
  out.distance_m = estimate.center.norm();
  out.obliquity_rad = AngleBetween(estimate.normal, -estimate.center);
  PlaceOnFloor(estimate, geometry, options, out);
  return out;
}

StatusOr<QrAbsoluteObservation> AbsoluteFromSighting(
    const QrLandmark& landmark,
    const QrRelativePose& relative,
    Time t,
    const QrPoseOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  const Rigid2d building_T_qr(landmark.x_m, landmark.y_m, landmark.theta_rad);
  auto compose = [](const Eigen::Vector3d& b, const Eigen::Vector3d& q) {
    const Rigid2d p =
        Rigid2d(b.x(), b.y(), b.z()) * Rigid2d(q.x(), q.y(), q.z()).inverse();
    return Eigen::Vector3d(p.x(), p.y(), p.theta());
  };
  const Eigen::Vector3d b(
      building_T_qr.x(), building_T_qr.y(), building_T_qr.theta());
  const Eigen::Vector3d q(relative.base_T_qr.x(),
                          relative.base_T_qr.y(),
                          relative.base_T_qr.theta());
  // First-order propagation by central differences (angles wrapped).
  Eigen::Matrix3d jq, jb;
  const double h = 1e-6;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d dk = h * Eigen::Vector3d::Unit(k);
    Eigen::Vector3d dq = compose(b, q + dk) - compose(b, q - dk);
    Eigen::Vector3d db = compose(b + dk, q) - compose(b - dk, q);
    dq.z() = NormalizeAngle(dq.z());
    db.z() = NormalizeAngle(db.z());
    jq.col(k) = dq / (2 * h);
    jb.col(k) = db / (2 * h);
  }
  const Eigen::Vector3d placement(options.landmark_sigma_m,
                                  options.landmark_sigma_m,
                                  options.landmark_sigma_rad);
  QrAbsoluteObservation o;
  o.t = t;
  o.landmark_id = landmark.id;
  o.text = FormatQrLandmark(landmark);
  o.building_T_base = building_T_qr * relative.base_T_qr.inverse();
  o.covariance =
      jq * relative.covariance * jq.transpose() +
      jb * placement.cwiseProduct(placement).asDiagonal() * jb.transpose();
  o.distance_m = relative.distance_m;
  o.obliquity_rad = relative.obliquity_rad;
  o.consistent = relative.consistent;
  return o;
}

}  // namespace rfs::slam
