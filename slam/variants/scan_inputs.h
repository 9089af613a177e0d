#ifndef RFS_SLAM_VARIANTS_SCAN_INPUTS_H_
#define RFS_SLAM_VARIANTS_SCAN_INPUTS_H_

#include <string>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/occupancy_grid.h"
#include "slam/variants/variants.h"

namespace rfs::slam {

// What a scan-matching variant's `motion` and `scans` options choose.
struct ScanInputOptions {
  std::string motion = "odometry+bearing";  // Or "odometry".
  std::string scans = "auto";               // "depth" or "laser".
};

// Adds `motion` and `scans` over T::input to a scan variant's options.
template <typename T>
void AddScanInputs(OptionSchema<T>& s, const char* motion_doc) {
  s.AddChoice("motion",
              RFS_OPTION_FIELD(input.motion),
              {"odometry+bearing", "odometry"},
              motion_doc)
      .AddChoice("scans",
                 RFS_OPTION_FIELD(input.scans),
                 {"auto", "depth", "laser"},
                 "Horizon scans from the depth frames, or an imported log's "
                 "laser scans; auto takes depth when the survey has RGB-D "
                 "frames.");
}

// " -1 (default): L for laser scans, D for depth horizon scans.": the doc
// MarkInputDefaults appends to an option whose default depends on the scans.
std::string DefaultBySource(const OptionValue& laser, const OptionValue& depth);

// What the scan-matching variants (dpslam, graph) run on: 2D scans (depth
// horizon scans or an imported log's laser scans) with another variant's
// trajectory as the motion input.
struct ScanInputs {
  std::string scan_source;  // "depth" or "laser".
  std::string motion_name;  // The variant that gave the motion input.
  std::string motion_summary;
  std::vector<OdometryPose> motion;
  std::vector<Scan2d> scans;
  Rigid2d base_T_laser;  // Identity for horizon scans.
  int empty_scans = 0;   // Horizon scans without a return.
};

// The streams LoadScanInputs reads: the frames or laser scans, and those of
// the motion input's variant.
VariantInputs ScanVariantInputs();

// From `options`: `scans` is "auto" (depth when the survey has RGB-D frames,
// else laser), "depth" or "laser"; `motion` the variant run first for the
// motion input (a laser log's is always "odometry": its robot has no
// camera). Progress takes [0, 0.5] of the run's. Errors: FailedPrecondition
// when the survey lacks what the choice needs or the motion input has fewer
// than two poses; the motion variant's and the depth decoding's errors.
StatusOr<ScanInputs> LoadScanInputs(const VariantInput& rc,
                                    const ScanInputOptions& options);

// Stores a map-frame trajectory (strictly increasing times) and an
// occupancy grid as the artifacts the tiles and `export map` read:
// occupancy.pgm/.yaml and map.pgm/.yaml (nav2 map_server, scale mode) and
// occupancy.png (unknown grey, free white, walls black).
Status StoreScanRun(const std::vector<OdometryPose>& trajectory,
                    const OccupancyGrid& map,
                    const std::string& source,
                    VariantResult& results);

}  // namespace rfs::slam

#endif  // RFS_SLAM_VARIANTS_SCAN_INPUTS_H_
