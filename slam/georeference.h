#ifndef RFS_SLAM_GEOREFERENCE_H_
#define RFS_SLAM_GEOREFERENCE_H_

#include <Eigen/Core>
#include <memory>

#include "core/status.h"

namespace rfs::slam {

// Where the building frame sits on Earth (the manifest's optional
// georeference block): its origin on the WGS84 ellipsoid and the heading of
// its x axis.
struct GeoOrigin {
  double latitude_deg = 0;
  double longitude_deg = 0;
  double height_m = 0;  // Above the ellipsoid.
  // Heading of the building x axis, degrees clockwise from true north (so
  // y, counter-clockwise from x, points 90 degrees to its left).
  double heading_deg = 0;

  // InvalidArgument naming the field: latitude outside [-90, 90], longitude
  // outside [-180, 180], a non-finite height or heading.
  Status Validate() const;
};

struct Wgs84Point {
  double latitude_deg = 0;
  double longitude_deg = 0;
  double height_m = 0;
};

// Building <-> WGS84 through GeographicLib's LocalCartesian: the building
// frame is the local east-north-up tangent frame at the origin turned by the
// heading (x = east sin h + north cos h, y = -east cos h + north sin h, z
// up). The `wgs84` frame appears only here (docs/terminology.md). Exact to
// well under a millimetre within kilometres of the origin (both directions
// are the same closed-form geocentric transforms). Copyable; const methods
// are thread-safe.
class Georeferencer {
 public:
  // Errors: as GeoOrigin::Validate.
  static StatusOr<Georeferencer> Create(const GeoOrigin& origin);
  Georeferencer(const Georeferencer& other);
  Georeferencer& operator=(const Georeferencer& other);
  Georeferencer(Georeferencer&&) noexcept;
  Georeferencer& operator=(Georeferencer&&) noexcept;
  ~Georeferencer();

  // A building point (metres; z above the building frame's origin).
  Wgs84Point ToWgs84(const Eigen::Vector3d& building_m) const;
  Eigen::Vector3d ToBuilding(const Wgs84Point& point) const;
  // A building-frame direction (theta counter-clockwise from x, radians) as
  // a bearing, degrees clockwise from true north in [0, 360), for a pose's
  // or a landmark's facing in GeoJSON properties. Ignores the tiny
  // convergence of meridians across the building.
  double BearingDeg(double building_theta_rad) const;

  const GeoOrigin& origin() const;

 private:
  struct Impl;
  explicit Georeferencer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace rfs::slam

#endif  // RFS_SLAM_GEOREFERENCE_H_
