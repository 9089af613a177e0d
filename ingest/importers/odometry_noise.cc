#include "ingest/importers/odometry_noise.h"

#include <cmath>
#include <numbers>
#include <string>

#include "core/text.h"
#include "ingest/internal/csv.h"

namespace rfs::ingest {

Status OdometryNoiseModel::Validate() const {
  const struct {
    const char* name;
    double value;
  } fields[] = {{"alpha1_rad_per_rad", alpha1_rad_per_rad},
                {"alpha2_rad_per_m", alpha2_rad_per_m},
                {"alpha3_m_per_m", alpha3_m_per_m},
                {"alpha4_m_per_rad", alpha4_m_per_rad}};
  for (const auto& f : fields) {
    if (!std::isfinite(f.value) || f.value < 0) {
      return InvalidArgumentError(
          FormatDouble(f.value) + " must be finite and not negative",
          std::string("odometry noise ") + f.name);
    }
  }
  return Status::Ok();
}

MotionNoiseStd NoiseStdFor(const OdometryNoiseModel& model,
                           const Rigid2d& previous_T_current) {
  const double d = previous_T_current.translation().norm();
  const double turn = std::abs(previous_T_current.theta());
  return {model.alpha3_m_per_m * d + model.alpha4_m_per_rad * turn,
          model.alpha1_rad_per_rad * turn + model.alpha2_rad_per_m * d};
}

OdometryPerturber::OdometryPerturber(const OdometryNoiseModel& model,
                                     uint64_t seed)
    : model_(model), rng_(seed) {}

double OdometryPerturber::StandardGaussian() {
  // 53 random bits per uniform; u1 in (0, 1] keeps the logarithm finite.
  const double u1 = static_cast<double>((rng_() >> 11) + 1) * 0x1p-53;
  const double u2 = static_cast<double>(rng_() >> 11) * 0x1p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

Rigid2d OdometryPerturber::Next(const Rigid2d& world_T_base) {
  if (!previous_reference_) {
    previous_reference_ = world_T_base;
    odom_T_base_ = world_T_base;
    return odom_T_base_;
  }
  const Rigid2d delta = previous_reference_->inverse() * world_T_base;
  const MotionNoiseStd sigma = NoiseStdFor(model_, delta);
  const double nx = StandardGaussian();
  const double ny = StandardGaussian();
  const double ntheta = StandardGaussian();
  const Rigid2d noisy(delta.x() + sigma.translation_m * nx,
                      delta.y() + sigma.translation_m * ny,
                      delta.theta() + sigma.rotation_rad * ntheta);
  odom_T_base_ = odom_T_base_ * noisy;
  previous_reference_ = world_T_base;
  return odom_T_base_;
}

}  // namespace rfs::ingest
