#ifndef RFS_FINGERPRINT_EVALUATION_H_
#define RFS_FINGERPRINT_EVALUATION_H_

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/options.h"
#include "core/records.h"
#include "core/status.h"
#include "fingerprint/device_calibration.h"
#include "fingerprint/fingerprint_map.h"
#include "fingerprint/localizer.h"
#include "fingerprint/map_builder.h"

namespace rfs::fingerprint {

// A query window with its true position (map frame), building (its name, as
// the map's buildings name it) and floor.
struct LabelledQuery {
  std::vector<WifiScan> scans;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  std::optional<std::string> building;
  std::optional<int> floor;
  std::string label;  // Where it came from ("trn11-m01 window 7").
  // The device that sent it (a phone model, a user's phone): calibration is
  // per device.
  std::string device;
};

// A pose's building (its name) and floor.
struct PoseLevel {
  std::string building;
  int floor = 0;
};

// Query windows along a walk with a known trajectory (a next-day walk with
// ground truth, a held-out survey): every `step_s`, the scans of the last
// `window_s`, labelled with the true position at the window's middle (the
// pose at or after it). Windows without scans, or whose middle is past the
// trajectory's end, are skipped. `floor` and `building` are copied into every
// query; or, with `levels` (one per pose: a walk over several floors and
// buildings), each query takes its pose's, and windows whose pose has none
// (outdoors, on stairs) are skipped. Scans and trajectory in time order.
std::vector<LabelledQuery> QueriesAlongTrajectory(
    const std::vector<WifiScan>& scans,
    const std::vector<StampedPose2d>& trajectory,
    double window_s,
    double step_s,
    std::optional<int> floor = std::nullopt,
    std::optional<std::string> building = std::nullopt,
    const std::vector<std::optional<PoseLevel>>& levels = {});

// Localisation error statistics. Percentiles interpolate linearly between
// order statistics (numpy's default), so the median of an even count is the
// mean of the middle two.
struct ErrorStats {
  int64_t queries = 0;  // Answered.
  int64_t failed = 0;   // Refused by the localiser (no known AP).
  double mean_m = 0;
  double median_m = 0;
  double p75_m = 0;
  double p90_m = 0;
  double max_m = 0;
  // Share of answered queries that found the reference point itself (on the
  // right floor when floors are known): see EvaluationOptions.
  double exact_point_rate = 0;
  // Share with the right floor (and building), when the queries have
  // floors.
  std::optional<double> floor_accuracy;
  // Share with the right building, when the queries name buildings.
  std::optional<double> building_accuracy;
};

// Percentile of `values` at `fraction` in [0, 1]; 0 for no values.
double Percentile(std::vector<double> values, double fraction);

// `floor_correct` and `building_correct` per error: 1 right, 0 wrong, -1
// unknown (no floors, no buildings); `exact` per error: 1 when the query
// counts as an exact point.
ErrorStats ComputeErrorStats(const std::vector<double>& errors_m,
                             const std::vector<int>& floor_correct,
                             const std::vector<int>& exact,
                             int64_t failed = 0,
                             const std::vector<int>& building_correct = {});

// The empirical CDF: errors sorted, with the share of queries at or below
// each.
struct CdfPoint {
  double error_m = 0;
  double fraction = 0;
};
std::vector<CdfPoint> EmpiricalCdf(std::vector<double> errors_m);

struct EvaluationOptions {
  std::vector<Method> methods = AllMethods();
  // A dataset's surveyed reference points (map frame). With them, a query
  // is an exact point when the reference point nearest to its estimate (on
  // its floor) is its own: the answer names the right point, whatever
  // small pull its neighbours' weights give it. Without them (a robot map:
  // queries anywhere), when the estimate lies within exact_radius_m.
  struct ReferencePoint {
    Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
    std::optional<std::string> building;
    std::optional<int> floor;
  };
  std::vector<ReferencePoint> reference_points;
  // 0.5 m is a quarter of the 2 m site spacing.
  double exact_radius_m = 0.5;
  // Leave one point out: each query is answered without the sites on its
  // building and floor within leave_out_radius_m of its true position
  // (regression between fingerprints, as real queries fall between sites).
  bool leave_one_out = false;
  double leave_out_radius_m = 0.01;
  // Devices nobody calibrated: queries as they are (kAsIs); each with its
  // own offset removed (kAlignEach, LocateOptions::align_offset); or per
  // device (LabelledQuery::device) its queries, in order, teaching a
  // DeviceCalibrator whose correction the later ones get (kCalibrate; each
  // aligned on its own until the device is calibrated), as the server's
  // /locate does for a query that names its device.
  enum class DeviceLevels { kAsIs, kAlignEach, kCalibrate };
  DeviceLevels device_levels = DeviceLevels::kAsIs;
  CalibrationOptions calibration;

  // Every option but the methods and the reference points (lists), the
  // calibration's under "calibration." (fingerprint/localizer_options.cc).
  static const OptionSchema<EvaluationOptions>& Schema();
  // InvalidArgument naming the field: the calibration's (context
  // "calibration: field"), the schema's ranges, then an empty method list.
  Status Validate() const;
};
// "as-is", "align-each", "calibrate".
std::string_view DeviceLevelsName(EvaluationOptions::DeviceLevels levels);

struct MethodResult {
  Method method = Method::kKl;
  ErrorStats stats;
  std::vector<double> errors_m;  // Per answered query, in query order.
  std::vector<int> floor_correct;
  std::vector<int> building_correct;
  std::vector<int> exact;
  // The estimates, one per query (nullopt when refused).
  std::vector<std::optional<Location>> locations;
  // Per query, its error (NaN when refused).
  std::vector<double> query_errors_m;
};

struct Evaluation {
  std::vector<MethodResult> methods;
  double elapsed_s = 0;
  // One row per method: "method mean median p75 p90 exact building floor
  // failed" (building and floor: hit rates).
  std::string ToString() const;
};

// Locates every query with every method and compares with the truth.
// Errors: InvalidArgument for bad options or no queries; a query the
// localiser refuses for lack of known APs counts as failed, any other
// refusal (a malformed reading) is returned with the query's label.
StatusOr<Evaluation> EvaluateQueries(const Localizer& localizer,
                                     const std::vector<LabelledQuery>& queries,
                                     const EvaluationOptions& options = {},
                                     const ProgressFn& progress = {});

}  // namespace rfs::fingerprint

#endif  // RFS_FINGERPRINT_EVALUATION_H_
