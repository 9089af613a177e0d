#include "fingerprint/map_builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <tuple>

namespace rfs::fingerprint {
namespace {

// The map's access points: every BSSID heard, sorted, with the SSID and
// frequency of its last reading.
std::vector<AccessPointInfo> CollectAccessPoints(
    const std::vector<const WifiScan*>& scans) {
  std::map<Bssid, AccessPointInfo> aps;
  for (const WifiScan* scan : scans) {
    for (const WifiReading& r : scan->readings) {
      AccessPointInfo& info = aps[r.bssid];
      info.bssid = r.bssid;
      if (!r.ssid.empty()) info.ssid = r.ssid;
      if (r.freq_mhz != 0) info.freq_mhz = r.freq_mhz;
    }
  }
  std::vector<AccessPointInfo> out;
  out.reserve(aps.size());
  for (auto& [bssid, info] : aps) out.push_back(std::move(info));
  return out;
}

std::vector<int> ApIndices(const FingerprintMap& map, const WifiScan& scan) {
  std::vector<int> out(scan.readings.size());
  for (size_t i = 0; i < scan.readings.size(); ++i)
    out[i] = map.FindAccessPoint(scan.readings[i].bssid);
  return out;
}

double Seconds(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

std::string MapBuildSummary::ToString() const {
  char text[512];
  std::snprintf(text,
                sizeof(text),
                "%lld sites (%lld dropped with too few scans) over %.1f m of "
                "path, %.1f scans per site, %lld access points; %lld of "
                "%lld scans used (%lld outside the trajectory's time span, "
                "%lld in its gaps); %.3f s",
                static_cast<long long>(sites),
                static_cast<long long>(sites_dropped),
                path_length_m,
                mean_scans_per_site,
                static_cast<long long>(access_points),
                static_cast<long long>(scans_used),
                static_cast<long long>(scans),
                static_cast<long long>(scans_outside_trajectory),
                static_cast<long long>(scans_in_trajectory_gaps),
                elapsed_s);
  return text;
}

namespace {

Status CheckTrajectory(const std::vector<StampedPose2d>& trajectory) {
  if (trajectory.size() < 2)
    return InvalidArgumentError("needs at least 2 poses", "trajectory");
  for (size_t i = 0; i < trajectory.size(); ++i) {
    const Rigid2d& p = trajectory[i].map_T_base;
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) ||
        !std::isfinite(p.theta()))
      return InvalidArgumentError("pose is not finite",
                                  "trajectory[" + std::to_string(i) + "]");
    if (i > 0 && !(trajectory[i - 1].t < trajectory[i].t))
      return InvalidArgumentError("times must increase strictly",
                                  "trajectory[" + std::to_string(i) + "]");
  }
  return Status::Ok();
}

// Places every scan on the trajectory, in time order: the scans used, their
// positions in result.scan_positions, the others counted in its summary.
std::vector<const WifiScan*> PlaceScans(
    const std::vector<StampedPose2d>& trajectory,
    const std::vector<WifiScan>& scans,
    double max_pose_gap_s,
    MapBuildResult& result) {
  std::vector<size_t> order(scans.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return scans[a].t < scans[b].t;
  });
  std::vector<const WifiScan*> used;
  const Time t_first = trajectory.front().t;
  const Time t_last = trajectory.back().t;
  const Duration max_gap = Duration::FromSeconds(max_pose_gap_s);
  for (size_t i : order) {
    const WifiScan& scan = scans[i];
    if (scan.t < t_first || scan.t > t_last) {
      ++result.summary.scans_outside_trajectory;
      continue;
    }
    auto hi = std::lower_bound(
        trajectory.begin(),
        trajectory.end(),
        scan.t,
        [](const StampedPose2d& p, Time t) { return p.t < t; });
    auto lo = hi == trajectory.begin() ? hi : hi - 1;
    if (hi->t == scan.t) lo = hi;
    if (hi->t - lo->t > max_gap) {
      ++result.summary.scans_in_trajectory_gaps;
      continue;
    }
    const double span = (hi->t - lo->t).seconds();
    const double f = span > 0 ? (scan.t - lo->t).seconds() / span : 0.0;
    const Rigid2d pose = Interpolate(lo->map_T_base, hi->map_T_base, f);
    result.scan_positions.push_back({scan.t, pose.translation()});
    used.push_back(&scan);
  }
  return used;
}

// Where the robot passed at a point of its path.
struct PathPoint {
  Time t;
  Rigid2d pose;
};

// Walks a trajectory by path length: one PathPoint per call at increasing
// lengths, so the whole walk is linear in the poses.
class PathWalker {
 public:
  explicit PathWalker(const std::vector<StampedPose2d>& trajectory)
      : trajectory_(trajectory), arc_(trajectory.size(), 0.0) {
    for (size_t i = 1; i < trajectory.size(); ++i) {
      arc_[i] = arc_[i - 1] + (trajectory[i].map_T_base.translation() -
                               trajectory[i - 1].map_T_base.translation())
                                  .norm();
    }
  }
  double length_m() const { return arc_.back(); }

  // The point `s` metres along the path; `s` must not decrease between
  // calls.
  PathPoint At(double s) {
    // The first pose interval whose end reaches s.
    while (pose_index_ + 1 < trajectory_.size() && arc_[pose_index_ + 1] < s)
      ++pose_index_;
    size_t j = std::min(pose_index_ + 1, trajectory_.size() - 1);
    const size_t i = j == 0 ? 0 : j - 1;
    const double seg = arc_[j] - arc_[i];
    const double f = seg > 0 ? std::clamp((s - arc_[i]) / seg, 0.0, 1.0) : 0.0;
    const Time t = trajectory_[i].t +
                   Duration::FromSeconds(
                       f * (trajectory_[j].t - trajectory_[i].t).seconds());
    return {
        t,
        Interpolate(trajectory_[i].map_T_base, trajectory_[j].map_T_base, f)};
  }

 private:
  const std::vector<StampedPose2d>& trajectory_;
  std::vector<double> arc_;  // Cumulative path length at each pose.
  size_t pose_index_ = 0;
};

// The site the robot's passage at `p` gives from the used scans of its
// window; nullopt with fewer than min_scans_per_site scans.
std::optional<Site> PathSite(const FingerprintMap& map,
                             const std::vector<const WifiScan*>& used,
                             const PathPoint& p,
                             const MapBuilderOptions& options) {
  const Duration half_window = Duration::FromSeconds(0.5 * options.window_s);
  auto first =
      std::lower_bound(used.begin(),
                       used.end(),
                       p.t - half_window,
                       [](const WifiScan* a, Time x) { return a->t < x; });
  SiteAccumulator acc(map.histogram);
  for (auto it = first; it != used.end() && (*it)->t <= p.t + half_window;
       ++it) {
    acc.AddScan(**it, ApIndices(map, **it));
  }
  if (acc.scans() < options.min_scans_per_site) return std::nullopt;
  Site site;
  site.position_m = p.pose.translation();
  if (options.building) site.building = 0;
  site.floor = options.floor;
  site.t = p.t;
  site.scans = acc.scans();
  site.aps = acc.Finish();
  return site;
}

// A site every site_spacing_m along the path into result.map; the scans
// they hold in all.
double AddPathSites(const std::vector<StampedPose2d>& trajectory,
                    const std::vector<const WifiScan*>& used,
                    const MapBuilderOptions& options,
                    const ProgressFn& progress,
                    MapBuildResult& result) {
  PathWalker walker(trajectory);
  result.summary.path_length_m = walker.length_m();
  const int64_t site_count = static_cast<int64_t>(std::floor(
                                 walker.length_m() / options.site_spacing_m)) +
                             1;
  double scans_in_sites = 0;
  for (int64_t k = 0; k < site_count; ++k) {
    const double s = static_cast<double>(k) * options.site_spacing_m;
    std::optional<Site> site =
        PathSite(result.map, used, walker.At(s), options);
    if (!site) {
      ++result.summary.sites_dropped;
    } else {
      scans_in_sites += site->scans;
      result.map.sites.push_back(std::move(*site));
    }
    if (progress && (k % 16 == 0 || k + 1 == site_count))
      progress(static_cast<double>(k + 1) / site_count, "fingerprint sites");
  }
  return scans_in_sites;
}

// Every used scan as its own fingerprint, at its place on the path, tied
// to the site nearest in time whose window holds it.
void AddPathScans(const std::vector<const WifiScan*>& used,
                  const MapBuilderOptions& options,
                  MapBuildResult& result) {
  FingerprintMap& map = result.map;
  for (size_t i = 0; i < used.size(); ++i) {
    ScanFingerprint f = FingerprintOfScan(*used[i], ApIndices(map, *used[i]));
    f.position_m = result.scan_positions[i].position_m;
    if (options.building) f.building = 0;
    f.floor = options.floor;
    auto next = std::lower_bound(
        map.sites.begin(), map.sites.end(), f.t, [](const Site& site, Time t) {
          return site.t < t;
        });
    for (auto it : {next, next == map.sites.begin() ? next : next - 1}) {
      if (it == map.sites.end() ||
          std::abs((it->t - f.t).seconds()) > 0.5 * options.window_s)
        continue;
      const int site = static_cast<int>(it - map.sites.begin());
      if (f.site < 0 || std::abs((it->t - f.t).seconds()) <
                            std::abs((map.sites[f.site].t - f.t).seconds()))
        f.site = site;
    }
    map.scans.push_back(std::move(f));
  }
}

Status CheckReferenceScans(const std::vector<ReferenceScan>& scans) {
  if (scans.empty())
    return FailedPreconditionError("no scans", "reference map");
  for (size_t i = 0; i < scans.size(); ++i) {
    if (!scans[i].position_m.allFinite())
      return InvalidArgumentError("position is not finite",
                                  "reference_scans[" + std::to_string(i) + "]");
    for (size_t j = 0; j < scans[i].scan.readings.size(); ++j) {
      const WifiReading& r = scans[i].scan.readings[j];
      if (!std::isfinite(r.rssi_dbm) || r.rssi_dbm < -150 || r.rssi_dbm > 0)
        return InvalidArgumentError("must be within [-150, 0] dBm",
                                    "reference_scans[" + std::to_string(i) +
                                        "].readings[" + std::to_string(j) +
                                        "].rssi_dbm");
    }
  }
  return Status::Ok();
}

// The scans of one reference point and passage.
struct ScanGroup {
  Eigen::Vector2d position_m;
  int building = -1;
  std::optional<int> floor;
  int passage = 0;
  std::vector<size_t> scans;
};

// Groups scans into reference points, in order of first appearance: a scan
// joins the first group of its building, floor and passage within
// `merge_radius_m` of it.
std::vector<ScanGroup> GroupReferenceScans(
    const std::vector<ReferenceScan>& scans,
    const std::vector<int>& building_of,
    double merge_radius_m) {
  std::vector<ScanGroup> groups;
  // A hash grid of cells merge_radius_m wide finds the group of a scan
  // among those of the 3 x 3 cells around it.
  const double cell = std::max(merge_radius_m, 1e-3);
  using Key = std::tuple<int, std::optional<int>, int, int64_t, int64_t>;
  std::map<Key, std::vector<size_t>> grid;
  const double r2 = merge_radius_m * merge_radius_m;
  for (size_t i = 0; i < scans.size(); ++i) {
    const ReferenceScan& s = scans[i];
    const int64_t cx =
        static_cast<int64_t>(std::floor(s.position_m.x() / cell));
    const int64_t cy =
        static_cast<int64_t>(std::floor(s.position_m.y() / cell));
    size_t g = groups.size();
    for (int64_t dx = -1; dx <= 1 && g == groups.size(); ++dx) {
      for (int64_t dy = -1; dy <= 1 && g == groups.size(); ++dy) {
        auto it =
            grid.find({building_of[i], s.floor, s.passage, cx + dx, cy + dy});
        if (it == grid.end()) continue;
        for (size_t k : it->second) {
          if ((groups[k].position_m - s.position_m).squaredNorm() <= r2) {
            g = k;
            break;
          }
        }
      }
    }
    if (g == groups.size()) {
      groups.push_back({s.position_m, building_of[i], s.floor, s.passage, {}});
      grid[{building_of[i], s.floor, s.passage, cx, cy}].push_back(g);
    }
    groups[g].scans.push_back(i);
  }
  return groups;
}

// A group's site, and each of its scans as a scan fingerprint tied to it,
// into `map`; the site's scans.
double AddReferenceSite(const ScanGroup& g,
                        const std::vector<ReferenceScan>& scans,
                        FingerprintMap& map) {
  SiteAccumulator acc(map.histogram);
  double t_sum = 0;
  for (size_t i : g.scans) {
    acc.AddScan(scans[i].scan, ApIndices(map, scans[i].scan));
    t_sum += static_cast<double>(scans[i].scan.t.ns() -
                                 scans[g.scans[0]].scan.t.ns());
  }
  Site site;
  site.position_m = g.position_m;
  if (g.building >= 0) site.building = g.building;
  site.floor = g.floor;
  site.t = scans[g.scans[0]].scan.t +
           Duration::FromNs(static_cast<int64_t>(t_sum / g.scans.size()));
  site.scans = acc.scans();
  site.aps = acc.Finish();
  for (size_t i : g.scans) {
    ScanFingerprint f =
        FingerprintOfScan(scans[i].scan, ApIndices(map, scans[i].scan));
    f.position_m = scans[i].position_m;
    f.building = site.building;
    f.floor = site.floor;
    f.site = static_cast<int>(map.sites.size());
    map.scans.push_back(std::move(f));
  }
  const double site_scans = site.scans;
  map.sites.push_back(std::move(site));
  return site_scans;
}

}  // namespace

StatusOr<MapBuildResult> BuildFingerprintMap(
    const std::vector<StampedPose2d>& trajectory,
    const std::vector<WifiScan>& scans,
    const MapBuilderOptions& options,
    const ProgressFn& progress) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(CheckTrajectory(trajectory));
  RFS_RETURN_IF_ERROR(ValidateScans(scans, "scans"));

  MapBuildResult result;
  MapBuildSummary& summary = result.summary;
  summary.scans = static_cast<int64_t>(scans.size());
  const std::vector<const WifiScan*> used =
      PlaceScans(trajectory, scans, options.max_pose_gap_s, result);
  summary.scans_used = static_cast<int64_t>(used.size());

  FingerprintMap& map = result.map;
  map.histogram = options.histogram;
  map.access_points = CollectAccessPoints(used);
  if (options.building) map.buildings = {*options.building};
  summary.access_points = static_cast<int64_t>(map.access_points.size());
  const double scans_in_sites =
      AddPathSites(trajectory, used, options, progress, result);
  summary.sites = static_cast<int64_t>(map.sites.size());
  AddPathScans(used, options, result);
  if (map.sites.empty()) {
    return FailedPreconditionError(
        "no site has " + std::to_string(options.min_scans_per_site) +
            " scans in its window (" + std::to_string(summary.scans_used) +
            " of " + std::to_string(summary.scans) +
            " scans fall on the trajectory)",
        "fingerprint map");
  }
  summary.mean_scans_per_site = scans_in_sites / summary.sites;
  summary.elapsed_s = Seconds(start);
  return result;
}

StatusOr<MapBuildResult> BuildReferenceMap(
    const std::vector<ReferenceScan>& scans,
    const ReferenceMapOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RFS_RETURN_IF_ERROR(options.Validate());
  RFS_RETURN_IF_ERROR(CheckReferenceScans(scans));
  MapBuildResult result;
  MapBuildSummary& summary = result.summary;
  summary.scans = summary.scans_used = static_cast<int64_t>(scans.size());
  std::vector<const WifiScan*> all;
  all.reserve(scans.size());
  for (const ReferenceScan& s : scans) all.push_back(&s.scan);
  FingerprintMap& map = result.map;
  map.histogram = options.histogram;
  map.access_points = CollectAccessPoints(all);
  summary.access_points = static_cast<int64_t>(map.access_points.size());
  {
    std::set<std::string> names;
    for (const ReferenceScan& s : scans) {
      if (s.building) names.insert(*s.building);
    }
    map.buildings.assign(names.begin(), names.end());
  }
  std::vector<int> building_of(scans.size(), -1);
  for (size_t i = 0; i < scans.size(); ++i) {
    if (scans[i].building)
      building_of[i] = map.FindBuilding(*scans[i].building);
  }
  double scans_in_sites = 0;
  for (const ScanGroup& g :
       GroupReferenceScans(scans, building_of, options.merge_radius_m)) {
    scans_in_sites += AddReferenceSite(g, scans, map);
  }
  summary.sites = static_cast<int64_t>(map.sites.size());
  summary.mean_scans_per_site = scans_in_sites / summary.sites;
  summary.elapsed_s = Seconds(start);
  return result;
}

}  // namespace rfs::fingerprint
