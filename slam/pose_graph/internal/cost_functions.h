#ifndef RFS_SLAM_POSE_GRAPH_INTERNAL_COST_FUNCTIONS_H_
#define RFS_SLAM_POSE_GRAPH_INTERNAL_COST_FUNCTIONS_H_

// Ceres cost functions of the pose graph (private: included by .cc files of
// slam/pose_graph only). A node is one parameter block (x, y, theta) on the
// manifold R^2 x SO(2) below.

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <cmath>

#include "core/angle.h"
#include "core/rigid.h"

namespace rfs::slam::internal {

// (x, y, theta) with theta wrapped to [-pi, pi) after each step (the angle
// manifold of Ceres's pose_graph_2d example, with the position in the same
// block).
struct PoseManifoldFunctor {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* out) const {
    out[0] = x[0] + delta[0];
    out[1] = x[1] + delta[1];
    out[2] = NormalizeAngle(T(x[2] + delta[2]));
    return true;
  }
  template <typename T>
  bool Minus(const T* y, const T* x, T* out) const {
    out[0] = y[0] - x[0];
    out[1] = y[1] - x[1];
    out[2] = NormalizeAngle(T(y[2] - x[2]));
    return true;
  }
};

inline ceres::Manifold* NewPoseManifold() {
  return new ceres::AutoDiffManifold<PoseManifoldFunctor, 3, 3>();
}

template <typename T>
Rigid2<T> PoseOf(const T* p) {
  return Rigid2<T>(p[0], p[1], p[2]);
}

// The chi2 edge error (Ceres's pose_graph_2d example, TORO), or with
// `g2o_convention` g2o's EdgeSE2 error, whitened: r = S e with S^T S = Omega,
//   chi2: e = [R_from^T (t_to - t_from) - t_ij; wrap(theta_to - theta_from -
//              theta_ij)],
//   g2o:  e = vec(Z^-1 * (X_from^-1 * X_to)).
struct Chi2EdgeCost {
  Chi2EdgeCost(const Rigid2d& from_T_to,
               const Eigen::Matrix3d& sqrt_info,
               bool g2o_convention)
      : measurement(from_T_to),
        inverse_measurement(from_T_to.inverse()),
        sqrt_information(sqrt_info),
        g2o(g2o_convention) {}

  template <typename T>
  bool operator()(const T* from, const T* to, T* residual) const {
    const Rigid2<T> relative = PoseOf(from).inverse() * PoseOf(to);
    Eigen::Matrix<T, 3, 1> v;
    if (g2o) {
      const Rigid2<T> e = inverse_measurement.cast<T>() * relative;
      v << e.x(), e.y(), e.theta();
    } else {
      v << relative.x() - T(measurement.x()), relative.y() - T(measurement.y()),
          NormalizeAngle(T(relative.theta() - T(measurement.theta())));
    }
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(residual);
    out = sqrt_information.cast<T>() * v;
    return true;
  }

  static ceres::CostFunction* Create(const Rigid2d& from_T_to,
                                     const Eigen::Matrix3d& sqrt_info,
                                     bool g2o_convention) {
    return new ceres::AutoDiffCostFunction<Chi2EdgeCost, 3, 3, 3>(
        new Chi2EdgeCost(from_T_to, sqrt_info, g2o_convention));
  }

  Rigid2d measurement;
  Rigid2d inverse_measurement;
  Eigen::Matrix3d sqrt_information;
  bool g2o;
};

// The chi2 edge error with analytic Jacobians (the common case: 3 times
// cheaper to evaluate than the automatic derivatives above), r = S e with
//   e_t = R_a^T (t_b - t_a) - t_ab,  e_theta = wrap(theta_b - theta_a -
//   theta_ab);
//   de_t/dt_a = -R_a^T, de_t/dtheta_a = dR_a^T/dtheta (t_b - t_a),
//   de_t/dt_b = R_a^T, de_theta/dtheta_a = -1, de_theta/dtheta_b = 1.
class AnalyticChi2EdgeCost : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  AnalyticChi2EdgeCost(const Rigid2d& from_T_to,
                       const Eigen::Matrix3d& sqrt_info)
      : measurement_(from_T_to), sqrt_information_(sqrt_info) {}

  bool Evaluate(double const* const* parameters,
                double* residuals,
                double** jacobians) const override {
    const double* a = parameters[0];
    const double* b = parameters[1];
    const double c = std::cos(a[2]);
    const double s = std::sin(a[2]);
    const double dx = b[0] - a[0];
    const double dy = b[1] - a[1];
    const Eigen::Vector3d e(c * dx + s * dy - measurement_.x(),
                            -s * dx + c * dy - measurement_.y(),
                            NormalizeAngle(b[2] - a[2] - measurement_.theta()));
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = sqrt_information_ * e;
    if (jacobians == nullptr) return true;
    if (jacobians[0] != nullptr) {
      Eigen::Matrix3d j;
      j << -c, -s, -s * dx + c * dy, s, -c, -c * dx - s * dy, 0, 0, -1;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> out(
          jacobians[0]);
      out = sqrt_information_ * j;
    }
    if (jacobians[1] != nullptr) {
      Eigen::Matrix3d j;
      j << c, s, 0, -s, c, 0, 0, 0, 1;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> out(
          jacobians[1]);
      out = sqrt_information_ * j;
    }
    return true;
  }

 private:
  Rigid2d measurement_;
  Eigen::Matrix3d sqrt_information_;
};

// SE-Sync's edge term, scaled so that Ceres's cost (1/2 sum r^2) equals it:
//   kappa ||R_to - R_from R_ij||_F^2 + tau ||t_to - t_from - R_from t_ij||^2
// with ||R(a) - R(b)||_F^2 = 2 ||(cos a - cos b, sin a - sin b)||^2.
struct SeSyncEdgeCost {
  SeSyncEdgeCost(const Rigid2d& from_T_to, double kappa, double tau)
      : measurement(from_T_to),
        rotation_weight(2.0 * std::sqrt(kappa)),
        translation_weight(std::sqrt(2.0 * tau)) {}

  template <typename T>
  bool operator()(const T* from, const T* to, T* residual) const {
    using std::cos;
    using std::sin;
    const T predicted = from[2] + T(measurement.theta());
    residual[0] = T(rotation_weight) * (cos(to[2]) - cos(predicted));
    residual[1] = T(rotation_weight) * (sin(to[2]) - sin(predicted));
    const T c = cos(from[2]);
    const T s = sin(from[2]);
    const T mx = T(measurement.x());
    const T my = T(measurement.y());
    residual[2] = T(translation_weight) * (to[0] - from[0] - (c * mx - s * my));
    residual[3] = T(translation_weight) * (to[1] - from[1] - (s * mx + c * my));
    return true;
  }

  static ceres::CostFunction* Create(const Rigid2d& from_T_to,
                                     double kappa,
                                     double tau) {
    return new ceres::AutoDiffCostFunction<SeSyncEdgeCost, 4, 3, 3>(
        new SeSyncEdgeCost(from_T_to, kappa, tau));
  }

  Rigid2d measurement;
  double rotation_weight;
  double translation_weight;
};

// An absolute measurement Z of the body's pose at a time between nodes a and
// b (a QR sighting), after Cartographer's landmark cost function: each node
// predicts the pose through the trajectory's motion since it, and the two
// predictions are interpolated at `fraction`:
//   P = Interpolate(X_a * a_T_obs, X_b * b_T_obs, fraction),
//   chi2:    r = S [t_P - t_Z; wrap(theta_P - theta_Z)],
//   g2o:     r = S vec(Z^-1 * P),
//   SE-Sync: the edge term above between the world origin and P.
// The fourth residual is zero except for SE-Sync.
struct InterpolatedPriorCost {
  InterpolatedPriorCost(const Rigid2d& a_T_obs,
                        const Rigid2d& b_T_obs,
                        double fraction,
                        const Rigid2d& world_T_obs,
                        const Eigen::Matrix3d& sqrt_info,
                        bool sesync,
                        bool g2o_convention,
                        double kappa,
                        double tau)
      : a_T_observation(a_T_obs),
        b_T_observation(b_T_obs),
        fraction(fraction),
        inverse_measurement(world_T_obs.inverse()),
        measurement(world_T_obs),
        sqrt_information(sqrt_info),
        sesync(sesync),
        g2o(g2o_convention),
        rotation_weight(2.0 * std::sqrt(kappa)),
        translation_weight(std::sqrt(2.0 * tau)) {}

  template <typename T>
  bool Evaluate(const Rigid2<T>& predicted, T* residual) const {
    if (sesync) {
      using std::cos;
      using std::sin;
      residual[0] = T(rotation_weight) *
                    (cos(predicted.theta()) - T(std::cos(measurement.theta())));
      residual[1] = T(rotation_weight) *
                    (sin(predicted.theta()) - T(std::sin(measurement.theta())));
      residual[2] =
          T(translation_weight) * (predicted.x() - T(measurement.x()));
      residual[3] =
          T(translation_weight) * (predicted.y() - T(measurement.y()));
      return true;
    }
    Eigen::Matrix<T, 3, 1> v;
    if (g2o) {
      const Rigid2<T> e = inverse_measurement.cast<T>() * predicted;
      v << e.x(), e.y(), e.theta();
    } else {
      v << predicted.x() - T(measurement.x()),
          predicted.y() - T(measurement.y()),
          NormalizeAngle(T(predicted.theta() - T(measurement.theta())));
    }
    Eigen::Map<Eigen::Matrix<T, 3, 1>> out(residual);
    out = sqrt_information.cast<T>() * v;
    residual[3] = T(0);
    return true;
  }

  // Two nodes.
  template <typename T>
  bool operator()(const T* a, const T* b, T* residual) const {
    const Rigid2<T> pa = PoseOf(a) * a_T_observation.cast<T>();
    const Rigid2<T> pb = PoseOf(b) * b_T_observation.cast<T>();
    return Evaluate(Interpolate(pa, pb, T(fraction)), residual);
  }
  // One node.
  template <typename T>
  bool operator()(const T* a, T* residual) const {
    return Evaluate(Rigid2<T>(PoseOf(a) * a_T_observation.cast<T>()), residual);
  }

  Rigid2d a_T_observation;
  Rigid2d b_T_observation;
  double fraction;
  Rigid2d inverse_measurement;
  Rigid2d measurement;
  Eigen::Matrix3d sqrt_information;
  bool sesync;
  bool g2o;
  double rotation_weight;
  double translation_weight;
};

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_POSE_GRAPH_INTERNAL_COST_FUNCTIONS_H_
