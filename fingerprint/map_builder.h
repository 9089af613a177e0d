#ifndef RFS_FINGERPRINT_MAP_BUILDER_H_
#define RFS_FINGERPRINT_MAP_BUILDER_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "core/time.h"
#include "fingerprint/fingerprint_map.h"

namespace rfs::fingerprint {

// One pose of the trajectory a map is built from: the base at t in the
// trajectory's frame (a run's `map`, or `building` once registered; the
// sites come out in the same frame).
struct StampedPose2d {
  Time t;
  Rigid2d map_T_base;
};

struct MapBuilderOptions {
  HistogramOptions histogram;
  // Distance between successive sites along the path (the paper: 2 m).
  // Lowering it gives more, more overlapping sites (more work per query).
  // 1 m, with the 10 s window below, was best on the development walks of
  // the office and the campus (KL mean 0.607 -> 0.504 m and 0.629 -> 0.558
  // m against the paper's 2 m and 20 s; docs/algorithms.md).
  double site_spacing_m = 1.0;
  // Each site uses the scans of this window centred on the robot's passage
  // (the paper: 20 s, at 0.23 m/s about 4.6 m of path and 20 scans at 1
  // Hz). Raising it gives fuller but blurrier fingerprints: 10 s (2.3 m,
  // 10 scans) beat 6, 14 and 20 s on the development walks.
  double window_s = 10.0;
  // A scan whose bracketing poses are further apart than this falls in a
  // hole of the trajectory and is dropped (its position would be a guess).
  double max_pose_gap_s = 2.0;
  // Sites with fewer scans in their window are dropped (a hole in the WiFi
  // log, or a path end).
  int min_scans_per_site = 3;
  // The building and floor of the survey (its manifest's), copied into
  // every site; the building becomes the map's one name.
  std::optional<std::string> building;
  std::optional<int> floor;

  // The options a map build offers, described once: every option but the
  // building and floor (the survey's; fingerprint/map_options.cc).
  static const OptionSchema<MapBuilderOptions>& Schema();
  // InvalidArgument naming the field: the histogram's, the described
  // options against the schema's ranges, and a non-empty building.
  Status Validate() const;
};

// A scan placed on the trajectory.
struct PositionedScan {
  Time t;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
};

struct MapBuildSummary {
  int64_t scans = 0;       // Given.
  int64_t scans_used = 0;  // Inside the trajectory's span and not in a hole.
  int64_t scans_outside_trajectory = 0;  // Before its first or after its
                                         // last pose.
  int64_t scans_in_trajectory_gaps = 0;
  int64_t sites = 0;
  int64_t sites_dropped = 0;  // Fewer than min_scans_per_site scans.
  int64_t access_points = 0;
  double path_length_m = 0;
  double mean_scans_per_site = 0;
  double elapsed_s = 0;

  std::string ToString() const;
};

struct MapBuildResult {
  FingerprintMap map;
  // Every used scan's interpolated position, in time order (for heatmaps).
  std::vector<PositionedScan> scan_positions;
  MapBuildSummary summary;
};

// Builds a fingerprint map from a run's trajectory and the survey's WiFi
// scans (paper section IV-B): each scan is placed by interpolating the
// trajectory at its time; sites are laid every site_spacing_m of path length
// from the first pose, each at the pose where the path reaches it, and each
// accumulates the scans within window_s / 2 of that passage time into per-AP
// SNR histograms (HistogramOptions), heard counts, and RSSI / SNR mean and
// spread. A place passed twice gets a site per passage. Every used scan is
// also kept as its own fingerprint (FingerprintMap::scans) at its
// interpolated position. Scans need not be sorted. Errors: InvalidArgument for
// bad options (naming the field), fewer than 2 poses, poses not strictly
// increasing in time or not finite, an RSSI that is not finite;
// FailedPrecondition when no site keeps enough scans.
StatusOr<MapBuildResult> BuildFingerprintMap(
    const std::vector<StampedPose2d>& trajectory,
    const std::vector<WifiScan>& scans,
    const MapBuilderOptions& options = {},
    const ProgressFn& progress = {});

// A scan taken at a surveyed reference point (public fingerprint datasets).
struct ReferenceScan {
  WifiScan scan;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<std::string> building;  // As the dataset names it ("2").
  std::optional<int> floor;
  // Scans of one point from different passages form separate sites at the
  // same place: walking a route out and back, the surveyor's body shadows
  // different APs each way, and a query (one passage) matches its own
  // direction better than the mixture of both (the Localizer still counts
  // the sites as one place). UJI's visits: 0 out, 1 back.
  int passage = 0;
};

struct ReferenceMapOptions {
  HistogramOptions histogram;
  // Scans whose positions (in one building and floor) are closer than this
  // form one site.
  double merge_radius_m = 0.01;

  static const OptionSchema<ReferenceMapOptions>& Schema();
  // InvalidArgument naming the field: the histogram's, then the schema's.
  Status Validate() const;
};

// Builds one site per reference point (building, floor, position) and
// passage from all its scans (any number of sets), in order of first
// appearance; the site time is the mean scan time; every scan is also kept as
// its own fingerprint. The map's buildings are the scans' building names,
// sorted. Errors as BuildFingerprintMap; FailedPrecondition without
// scans.
StatusOr<MapBuildResult> BuildReferenceMap(
    const std::vector<ReferenceScan>& scans,
    const ReferenceMapOptions& options = {});

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_MAP_BUILDER_H_
