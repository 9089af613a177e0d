#include "ingest/importers/dpslam_log.h"

#include <cctype>
#include <cmath>
#include <numbers>
#include <optional>

#include "ingest/bundle_format.h"
#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/import_writer.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

using internal::FieldError;
using internal::LineError;
using internal::LineReader;
using internal::ParseDoubleAt;
using internal::TextPlace;

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) !=
        std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  }
  return true;
}

}  // namespace

StatusOr<ImportSummary> ImportDpSlamLog(const std::filesystem::path& log,
                                        const std::filesystem::path& out_bundle,
                                        const DpSlamImportOptions& options) {
  if (!std::isfinite(options.scan_rate_hz) || options.scan_rate_hz <= 0 ||
      options.scan_rate_hz > 1e6) {
    return InvalidArgumentError("must be within (0, 1e6] Hz",
                                "DP-SLAM import scan_rate_hz");
  }
  RFS_RETURN_IF_ERROR(internal::CheckMaxRangeM(options.max_range_m, "DP-SLAM"));
  if (options.start_time.ns() < 0)
    return InvalidArgumentError("must not be negative",
                                "DP-SLAM import start_time");
  RFS_ASSIGN_OR_RETURN(SurveyId survey_id,
                       internal::ChooseSurveyId(options.survey_id, log, true));
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(log));

  ImportSummary summary;
  summary.kind = "dpslam";
  summary.input = log;
  Manifest manifest;
  manifest.survey_id = survey_id;
  manifest.created_by = "rfsurvey import dpslam";
  manifest.laser = LaserSensor{options.base_T_laser};
  internal::ImportWriter writer(
      out_bundle, std::move(manifest), options.bundle, summary);
  RFS_RETURN_IF_ERROR(writer.Start(options.start_time));

  struct PendingOdometry {
    Rigid2d odom_T_base;
    int64_t line = 0;
  };
  std::optional<PendingOdometry> pending;
  int64_t pairs = 0;
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++summary.lines_read;
    const TextPlace at{reader->name(), reader->line_number()};
    const auto f = internal::SplitBlanks(*line);
    if (f.empty()) continue;

    if (EqualsIgnoringCase(f[0], "Odometry")) {
      if (pending) {
        return LineError(at,
                         "Odometry follows the Odometry line " +
                             std::to_string(pending->line) +
                             " without a Laser line between them");
      }
      RFS_RETURN_IF_ERROR(
          internal::ExpectFieldCount(at, f.size(), 4, "Odometry x y theta"));
      RFS_ASSIGN_OR_RETURN(double x, ParseDoubleAt(at, "x", f[1]));
      RFS_ASSIGN_OR_RETURN(double y, ParseDoubleAt(at, "y", f[2]));
      RFS_ASSIGN_OR_RETURN(double theta, ParseDoubleAt(at, "theta", f[3]));
      pending = PendingOdometry{Rigid2d(x, y, theta), at.line};
      continue;
    }
    if (!EqualsIgnoringCase(f[0], "Laser")) {
      return FieldError(at,
                        "keyword",
                        "unknown line type '" + std::string(f[0]) +
                            "'; expected Odometry or Laser");
    }
    if (!pending) {
      return LineError(at, "Laser line without an Odometry line before it");
    }
    if (f.size() < 2) {
      return internal::ExpectFieldCount(at, f.size(), 3, "Laser n r_0..r_n-1");
    }
    RFS_ASSIGN_OR_RETURN(int64_t n, internal::ParseIntAt(at, "n", f[1]));
    if (n < 2 || n > streams::kMaxScanBeams) {
      return FieldError(at,
                        "n",
                        "beam count " + std::to_string(n) + " is outside [2, " +
                            std::to_string(streams::kMaxScanBeams) + "]");
    }
    RFS_RETURN_IF_ERROR(internal::ExpectFieldCount(
        at, f.size(), static_cast<size_t>(n) + 2, "Laser n r_0..r_n-1"));
    const Time t =
        options.start_time + Duration::FromSeconds(static_cast<double>(pairs) /
                                                   options.scan_rate_hz);
    Scan2d scan;
    scan.t = t;
    scan.angle_min_rad = -std::numbers::pi / 2;
    scan.angle_increment_rad = std::numbers::pi / static_cast<double>(n - 1);
    scan.max_range_m = options.max_range_m;
    scan.ranges_m.reserve(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
      const std::string field = "r_" + std::to_string(i);
      RFS_ASSIGN_OR_RETURN(double r, ParseDoubleAt(at, field, f[2 + i]));
      if (r < 0 || r > streams::kMaxRangeM) {
        return FieldError(
            at,
            field,
            "range " + std::string(f[2 + i]) + " m is outside [0, 100] m");
      }
      scan.ranges_m.push_back(static_cast<float>(r));
    }
    RFS_RETURN_IF_ERROR(writer.AddOdometryPose({t, pending->odom_T_base}));
    RFS_RETURN_IF_ERROR(
        writer.AddScan(std::move(scan)).WithContext(at.ToString()));
    pending.reset();
    ++pairs;
  }
  if (pending) {
    summary.AddSkipped(
        "a last Odometry line without its Laser line",
        std::string(reader->name()) + ":" + std::to_string(pending->line));
  }
  if (pairs == 0) {
    return InvalidArgumentError("the log holds no Odometry/Laser pair",
                                log.string());
  }
  RFS_RETURN_IF_ERROR(writer.Finish());
  return summary;
}

}  // namespace rfs::ingest
