#include "slam/georeference.h"

#include <gtest/gtest.h>

#include <GeographicLib/Geodesic.hpp>
#include <cmath>
#include <numbers>

#include "slam/internal/gaussian.h"

namespace rfs::slam {
namespace {

// Murray Hill, NJ (Bell Labs), the building x axis 30 degrees east of north.
GeoOrigin MurrayHill() { return {40.6843, -74.4015, 95.0, 30.0}; }

// The GeoJSON export's coordinates: building -> WGS84 -> building within
// 1 mm over a 2 km square, 30 m of height, at several latitudes and headings.
TEST(GeoreferenceTest, RoundTripsWithinAMillimetre) {
  internal::Gaussian noise(11);
  for (const GeoOrigin& origin : {MurrayHill(),
                                  GeoOrigin{0.0, 0.0, 0.0, 0.0},
                                  GeoOrigin{-33.9, 151.2, 20.0, -135.0},
                                  GeoOrigin{78.2, 15.6, 5.0, 271.0}}) {
    auto geo = Georeferencer::Create(origin);
    ASSERT_TRUE(geo.ok()) << geo.status();
    double worst = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d b(
          400 * noise.Next(), 400 * noise.Next(), 10 * noise.Next());
      const Wgs84Point p = geo->ToWgs84(b);
      worst = std::max(worst, (geo->ToBuilding(p) - b).norm());
    }
    EXPECT_LT(worst, 1e-3) << origin.latitude_deg;
    EXPECT_LT(worst, 1e-6) << "in fact far below a millimetre";
  }
}

// The axes, checked against GeographicLib's geodesics: a point 100 m along
// building x lies 100 m from the origin at the heading's azimuth, one along
// y 90 degrees to its left; the origin maps to the origin. (On the
// ellipsoid itself: at a height h the tangent plane's 100 m would span
// 100 R / (R + h) of geodesic.)
TEST(GeoreferenceTest, AxesFollowTheHeading) {
  GeoOrigin origin = MurrayHill();
  origin.height_m = 0;
  auto geo = Georeferencer::Create(origin);
  ASSERT_TRUE(geo.ok());
  const Wgs84Point o = geo->ToWgs84(Eigen::Vector3d::Zero());
  EXPECT_NEAR(o.latitude_deg, 40.6843, 1e-12);
  EXPECT_NEAR(o.longitude_deg, -74.4015, 1e-12);
  EXPECT_NEAR(o.height_m, 0.0, 1e-9);
  const GeographicLib::Geodesic& wgs84 = GeographicLib::Geodesic::WGS84();
  struct Axis {
    Eigen::Vector3d point;
    double azimuth_deg;
  };
  for (const Axis& a : {Axis{{100, 0, 0}, 30.0},
                        Axis{{0, 100, 0}, -60.0},
                        Axis{{-100, 0, 0}, -150.0}}) {
    const Wgs84Point p = geo->ToWgs84(a.point);
    double distance = 0, azimuth = 0, back = 0;
    wgs84.Inverse(o.latitude_deg,
                  o.longitude_deg,
                  p.latitude_deg,
                  p.longitude_deg,
                  distance,
                  azimuth,
                  back);
    EXPECT_NEAR(distance, 100.0, 1e-3);
    EXPECT_NEAR(azimuth, a.azimuth_deg, 1e-3);
  }
  EXPECT_NEAR(geo->BearingDeg(0), 30.0, 1e-12);
  EXPECT_NEAR(geo->BearingDeg(0.5 * std::numbers::pi), 300.0, 1e-9);
  EXPECT_NEAR(geo->BearingDeg(-0.5 * std::numbers::pi), 120.0, 1e-9);
}

TEST(GeoreferenceTest, BadOriginIsAStatus) {
  GeoOrigin o = MurrayHill();
  o.latitude_deg = 91;
  EXPECT_EQ(Georeferencer::Create(o).status().context(), "latitude_deg");
  o = MurrayHill();
  o.heading_deg = std::nan("");
  EXPECT_EQ(Georeferencer::Create(o).status().context(), "heading_deg");
}

}  // namespace
}  // namespace rfs::slam
