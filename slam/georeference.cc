#include "slam/georeference.h"

#include <GeographicLib/LocalCartesian.hpp>
#include <cmath>
#include <numbers>

namespace rfs::slam {

struct Georeferencer::Impl {
  GeoOrigin origin;
  GeographicLib::LocalCartesian local;
  double sin_h = 0;
  double cos_h = 1;
};

Status GeoOrigin::Validate() const {
  if (!(latitude_deg >= -90 && latitude_deg <= 90)) {
    return InvalidArgumentError("must be in [-90, 90]", "latitude_deg");
  }
  if (!(longitude_deg >= -180 && longitude_deg <= 180)) {
    return InvalidArgumentError("must be in [-180, 180]", "longitude_deg");
  }
  if (!std::isfinite(height_m)) {
    return InvalidArgumentError("must be finite", "height_m");
  }
  if (!std::isfinite(heading_deg)) {
    return InvalidArgumentError("must be finite", "heading_deg");
  }
  return Status::Ok();
}

StatusOr<Georeferencer> Georeferencer::Create(const GeoOrigin& origin) {
  RFS_RETURN_IF_ERROR(origin.Validate());
  auto impl = std::make_unique<Impl>(
      Impl{origin,
           GeographicLib::LocalCartesian(
               origin.latitude_deg, origin.longitude_deg, origin.height_m),
           0,
           1});
  const double h = origin.heading_deg * std::numbers::pi / 180.0;
  impl->sin_h = std::sin(h);
  impl->cos_h = std::cos(h);
  return Georeferencer(std::move(impl));
}

Georeferencer::Georeferencer(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
Georeferencer::Georeferencer(const Georeferencer& other)
    : impl_(std::make_unique<Impl>(*other.impl_)) {}
Georeferencer& Georeferencer::operator=(const Georeferencer& other) {
  if (this != &other) impl_ = std::make_unique<Impl>(*other.impl_);
  return *this;
}
Georeferencer::Georeferencer(Georeferencer&&) noexcept = default;
Georeferencer& Georeferencer::operator=(Georeferencer&&) noexcept = default;
Georeferencer::~Georeferencer() = default;

Wgs84Point Georeferencer::ToWgs84(const Eigen::Vector3d& b) const {
  const double east = b.x() * impl_->sin_h - b.y() * impl_->cos_h;
  const double north = b.x() * impl_->cos_h + b.y() * impl_->sin_h;
  Wgs84Point p;
  impl_->local.Reverse(
      east, north, b.z(), p.latitude_deg, p.longitude_deg, p.height_m);
  return p;
}

Eigen::Vector3d Georeferencer::ToBuilding(const Wgs84Point& p) const {
  double east = 0, north = 0, up = 0;
  impl_->local.Forward(
      p.latitude_deg, p.longitude_deg, p.height_m, east, north, up);
  return Eigen::Vector3d(east * impl_->sin_h + north * impl_->cos_h,
                         -east * impl_->cos_h + north * impl_->sin_h,
                         up);
}

double Georeferencer::BearingDeg(double building_theta_rad) const {
  // theta counter-clockwise from x; bearings clockwise from north.
  const double bearing =
      impl_->origin.heading_deg - building_theta_rad * 180.0 / std::numbers::pi;
  const double wrapped = std::fmod(bearing, 360.0);
  return wrapped < 0 ? wrapped + 360.0 : wrapped;
}

const GeoOrigin& Georeferencer::origin() const { return impl_->origin; }

}  // namespace rfs::slam
