#include "fingerprint/testing/synthetic.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "fingerprint/map_change.h"

namespace rfs::fingerprint::testing {

Bssid SyntheticApBssid(size_t index) {
  return Bssid((uint64_t{0x02} << 40) | static_cast<uint64_t>(index));
}

namespace {

// AP `ap`'s reading at `rssi_dbm` as the phone reports it, or none below the
// radio's sensitivity.
std::optional<WifiReading> Heard(const SyntheticRadio& radio,
                                 size_t ap,
                                 double rssi_dbm) {
  if (rssi_dbm < radio.sensitivity_dbm) return std::nullopt;
  WifiReading reading;
  reading.bssid = SyntheticApBssid(ap);
  reading.rssi_dbm = std::clamp(rssi_dbm, -150.0, 0.0);
  return reading;
}

}  // namespace

SyntheticRadio RandomRadio(int aps,
                           double width_m,
                           double height_m,
                           uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0, width_m), y(0, height_m);
  SyntheticRadio radio;
  for (int i = 0; i < aps; ++i) radio.aps_m.emplace_back(x(rng), y(rng));
  return radio;
}

WifiScan SyntheticScan(const SyntheticRadio& radio,
                       Time t,
                       const Eigen::Vector2d& position_m,
                       std::mt19937_64& rng) {
  std::normal_distribution<double> noise(0, radio.noise_std_db);
  WifiScan scan;
  scan.t = t;
  for (size_t i = 0; i < radio.aps_m.size(); ++i) {
    const double d = std::max(1.0, (radio.aps_m[i] - position_m).norm());
    const double rssi =
        std::round(radio.rssi_at_1m_dbm -
                   10 * radio.path_loss_exponent * std::log10(d) + noise(rng));
    if (auto reading = Heard(radio, i, rssi)) {
      scan.readings.push_back(*reading);
    }
  }
  return scan;
}

std::vector<StampedPose2d> StraightPath(const Eigen::Vector2d& a_m,
                                        const Eigen::Vector2d& b_m,
                                        double speed_mps,
                                        Time t0,
                                        double rate_hz) {
  const Eigen::Vector2d d = b_m - a_m;
  const double length = d.norm();
  const double theta = std::atan2(d.y(), d.x());
  const double duration = length / speed_mps;
  std::vector<StampedPose2d> path;
  for (int64_t k = 0;; ++k) {
    const double s = k / rate_hz;
    if (s > duration + 1e-9) break;
    const Eigen::Vector2d p = a_m + d * (s / duration);
    path.push_back({t0 + Duration::FromSeconds(s), Rigid2d(p, theta)});
  }
  return path;
}

std::vector<WifiScan> ScansAlong(const SyntheticRadio& radio,
                                 const std::vector<StampedPose2d>& path,
                                 double period_s,
                                 uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<WifiScan> scans;
  if (path.size() < 2) return scans;
  size_t i = 0;
  for (Time t = path.front().t; t <= path.back().t;
       t = t + Duration::FromSeconds(period_s)) {
    while (i + 1 < path.size() && path[i + 1].t < t) ++i;
    const size_t j = std::min(i + 1, path.size() - 1);
    const double span = (path[j].t - path[i].t).seconds();
    const double f = span > 0 ? (t - path[i].t).seconds() / span : 0;
    const Eigen::Vector2d p =
        Interpolate(path[i].map_T_base, path[j].map_T_base, f).translation();
    scans.push_back(SyntheticScan(radio, t, p, rng));
  }
  return scans;
}

FingerprintMap GridMap(const SyntheticRadio& radio,
                       int sites,
                       double width_m,
                       double height_m,
                       int scans_per_site,
                       uint64_t seed) {
  const int nx = std::max(
      1, static_cast<int>(std::round(std::sqrt(sites * width_m / height_m))));
  const int ny = (sites + nx - 1) / nx;
  std::mt19937_64 rng(seed);
  std::vector<ReferenceScan> scans;
  int made = 0;
  for (int iy = 0; iy < ny && made < sites; ++iy) {
    for (int ix = 0; ix < nx && made < sites; ++ix, ++made) {
      const Eigen::Vector2d p((ix + 0.5) * width_m / nx,
                              (iy + 0.5) * height_m / ny);
      for (int k = 0; k < scans_per_site; ++k) {
        ReferenceScan r;
        r.position_m = p;
        r.scan = SyntheticScan(radio, Time::FromSeconds(1e9 + k), p, rng);
        scans.push_back(std::move(r));
      }
    }
  }
  ReferenceMapOptions options;
  options.merge_radius_m = 0;
  FingerprintMap map = BuildReferenceMap(scans, options)->map;
  map.scans.clear();
  return map;
}

SyntheticCampus RandomCampus(int buildings,
                             int floors,
                             int aps_per_floor,
                             uint64_t seed) {
  SyntheticCampus c;
  c.buildings = buildings;
  c.floors = floors;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0, 60), y(0, 20);
  for (int b = 0; b < buildings; ++b) {
    for (int f = 0; f < floors; ++f) {
      for (int k = 0; k < aps_per_floor; ++k) {
        c.aps_m.emplace_back(
            80.0 * b + x(rng), y(rng), f * c.floor_height_m + 2.6);
        c.ap_building.push_back(b);
      }
    }
  }
  return c;
}

WifiScan CampusScan(const SyntheticCampus& campus,
                    Time t,
                    const Eigen::Vector3d& position_m,
                    int building,
                    std::mt19937_64& rng) {
  const SyntheticRadio& r = campus.radio;
  std::normal_distribution<double> noise(0, r.noise_std_db);
  WifiScan scan;
  scan.t = t;
  const int floor =
      static_cast<int>(std::floor(position_m.z() / campus.floor_height_m));
  for (size_t i = 0; i < campus.aps_m.size(); ++i) {
    const Eigen::Vector3d& a = campus.aps_m[i];
    const int ap_floor =
        static_cast<int>(std::floor(a.z() / campus.floor_height_m));
    const double d = std::max(1.0, (a - position_m).norm());
    const double rssi = std::round(
        r.rssi_at_1m_dbm - 10 * r.path_loss_exponent * std::log10(d) -
        campus.floor_loss_db * std::abs(ap_floor - floor) -
        (campus.ap_building[i] != building ? campus.building_loss_db : 0) +
        noise(rng));
    if (auto reading = Heard(r, i, rssi)) scan.readings.push_back(*reading);
  }
  return scan;
}

FingerprintMap CampusMap(const SyntheticCampus& campus,
                         int sites,
                         uint64_t seed) {
  // About a site a metre of corridor: corridors of 58 m, as many a floor
  // as make at least `sites` in all.
  const int levels = campus.buildings * campus.floors;
  const int corridors =
      std::max(1, static_cast<int>(std::ceil(sites / (levels * 58.0))));
  std::vector<FingerprintMap> maps;
  std::mt19937_64 rng(seed);
  for (int b = 0; b < campus.buildings; ++b) {
    for (int f = 0; f < campus.floors; ++f) {
      for (int k = 0; k < corridors; ++k) {
        // One survey a corridor, a scan a second.
        const double y = 20.0 * (k + 0.5) / corridors;
        const auto path = StraightPath({80.0 * b + 1, y},
                                       {80.0 * b + 59, y},
                                       0.23,
                                       Time::FromSeconds(1e9),
                                       10);
        std::vector<WifiScan> scans;
        for (const StampedPose2d& p : path) {
          if ((p.t - path.front().t).ns() % 1'000'000'000 != 0) continue;
          const Eigen::Vector3d x(p.map_T_base.x(),
                                  p.map_T_base.y(),
                                  f * campus.floor_height_m + 1.0);
          scans.push_back(CampusScan(campus, p.t, x, b, rng));
        }
        MapBuilderOptions o;
        o.building = std::to_string(b);
        o.floor = f;
        maps.push_back(BuildFingerprintMap(path, scans, o)->map);
      }
    }
  }
  CombineOptions combine;
  combine.weighting = CombineWeighting::kChosen;
  combine.weights.assign(maps.size(), 1.0);
  return CombineMaps(maps, combine)->map;
}

}  // namespace rfs::fingerprint::testing
