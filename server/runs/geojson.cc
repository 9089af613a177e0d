#include "server/runs/geojson.h"

#include <cmath>
#include <string>

#include "slam/georeference.h"

namespace rfs::server::runs {
namespace {

// 9 decimals of a degree: 0.1 mm of latitude.
double Deg9(double x) { return std::round(x * 1e9) / 1e9; }
double Mm(double x) { return std::round(x * 1e4) / 1e4; }

nlohmann::json Position(const slam::Georeferencer& geo,
                        const Eigen::Vector2d& building_m) {
  const slam::Wgs84Point p =
      geo.ToWgs84(Eigen::Vector3d(building_m.x(), building_m.y(), 0));
  return nlohmann::json::array({Deg9(p.longitude_deg), Deg9(p.latitude_deg)});
}

double Yaw(const Rigid3d& p) {
  const Eigen::Vector3d x = p.rotation() * Eigen::Vector3d::UnitX();
  return std::atan2(x.y(), x.x());
}

}  // namespace

StatusOr<std::string> FormatGeoJson(const ingest::Georeference& georeference,
                                    const GeoJsonContent& content) {
  slam::GeoOrigin origin;
  origin.latitude_deg = georeference.latitude_deg;
  origin.longitude_deg = georeference.longitude_deg;
  origin.height_m = georeference.height_m;
  origin.heading_deg = georeference.heading_deg;
  auto geo = slam::Georeferencer::Create(origin);
  if (!geo.ok()) return geo.status().WithContext("manifest.georeference");

  nlohmann::json features = nlohmann::json::array();
  for (const GeoJsonTrack& track : content.tracks) {
    nlohmann::json coords = nlohmann::json::array();
    for (const storage::RunPose& p : track.building_T_base) {
      coords.push_back(Position(*geo, p.frame_T_base.translation().head<2>()));
    }
    nlohmann::json props = track.properties.is_object()
                               ? track.properties
                               : nlohmann::json::object();
    props["kind"] = "trajectory";
    props["name"] = track.name;
    props["frame"] = "building";
    props["poses"] = track.building_T_base.size();
    if (!track.building_T_base.empty()) {
      props["t_start_ns"] = track.building_T_base.front().t.ns();
      props["t_end_ns"] = track.building_T_base.back().t.ns();
      props["final_bearing_deg"] =
          Mm(geo->BearingDeg(Yaw(track.building_T_base.back().frame_T_base)));
    }
    features.push_back(
        {{"type", "Feature"},
         {"geometry", {{"type", "LineString"}, {"coordinates", coords}}},
         {"properties", props}});
  }
  for (const storage::StoredLandmark& l : content.landmarks) {
    features.push_back(
        {{"type", "Feature"},
         {"geometry",
          {{"type", "Point"},
           {"coordinates", Position(*geo, Eigen::Vector2d(l.x_m, l.y_m))}}},
         {"properties",
          {{"kind", "landmark"},
           {"id", l.id.value()},
           {"text", l.text},
           {"x_m", l.x_m},
           {"y_m", l.y_m},
           {"facing_bearing_deg", Mm(geo->BearingDeg(l.theta_rad))},
           {"size_m",
            l.size_m ? nlohmann::json(*l.size_m) : nlohmann::json()}}}});
  }
  for (const fingerprint::Site& s : content.sites) {
    features.push_back(
        {{"type", "Feature"},
         {"geometry",
          {{"type", "Point"}, {"coordinates", Position(*geo, s.position_m)}}},
         {"properties",
          {{"kind", "fingerprint_site"},
           {"t_ns", s.t.ns()},
           {"x_m", Mm(s.position_m.x())},
           {"y_m", Mm(s.position_m.y())},
           {"scans", s.scans},
           {"access_points", s.aps.size()},
           {"placed_by", content.sites_from}}}});
  }
  nlohmann::json out = {{"type", "FeatureCollection"},
                        {"properties",
                         {{"georeference",
                           {{"latitude_deg", georeference.latitude_deg},
                            {"longitude_deg", georeference.longitude_deg},
                            {"height_m", georeference.height_m},
                            {"heading_deg", georeference.heading_deg}}}}},
                        {"features", features}};
  return out.dump(1) + "\n";
}

}  // namespace rfs::server::runs
