#include "ingest/importers/tinyslam_log.h"

#include <cmath>
#include <optional>

#include "core/angle.h"
#include "ingest/bundle_format.h"
#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/import_writer.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

using internal::FieldError;
using internal::LineReader;
using internal::ParseIntAt;
using internal::TextPlace;

constexpr size_t kFields = 707;
constexpr size_t kFirstRangeField = 25;  // 1-based, as the format is written.
// The URG-04LX returns codes below 20 mm instead of distances when a step
// fails (SCIP 2.0 specification C-42-03320B, table 3).
constexpr int64_t kMinValidRangeMm = 20;

}  // namespace

double TinySlamAngleMinRad() { return DegToRad(-120.0); }
double TinySlamAngleIncrementRad() {
  return DegToRad(240.0 / (kTinySlamBeams - 1));
}

StatusOr<ImportSummary> ImportTinySlamLog(
    const std::filesystem::path& log,
    const std::filesystem::path& out_bundle,
    const TinySlamImportOptions& options) {
  RFS_RETURN_IF_ERROR(
      internal::CheckMaxRangeM(options.max_range_m, "tinySLAM"));
  RFS_ASSIGN_OR_RETURN(SurveyId survey_id,
                       internal::ChooseSurveyId(options.survey_id, log, true));
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(log));

  ImportSummary summary;
  summary.kind = "tinyslam";
  summary.input = log;
  Manifest manifest;
  manifest.survey_id = survey_id;
  manifest.created_by = "rfsurvey import tinyslam";
  manifest.wheels = options.wheels;
  manifest.laser = LaserSensor{options.base_T_laser};
  internal::ImportWriter writer(
      out_bundle, std::move(manifest), options.bundle, summary);

  std::optional<int64_t> last_us;
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++summary.lines_read;
    const TextPlace at{reader->name(), reader->line_number()};
    const auto f = internal::SplitBlanks(*line);
    if (f.empty()) continue;
    RFS_RETURN_IF_ERROR(internal::ExpectFieldCount(
        at,
        f.size(),
        kFields,
        "timestamp_us unused left_count right_count 20 unused 682 ranges_mm "
        "unused"));
    RFS_ASSIGN_OR_RETURN(int64_t us, ParseIntAt(at, "timestamp_us", f[0]));
    if (us < 0) return FieldError(at, "timestamp_us", "negative time");
    if (us > INT64_MAX / 1000)
      return FieldError(at, "timestamp_us", "time out of range");
    if (last_us && us <= *last_us) {
      return FieldError(at,
                        "timestamp_us",
                        "time " + std::to_string(us) +
                            " us is not after the previous line's " +
                            std::to_string(*last_us) + " us");
    }
    last_us = us;
    const Time t = Time::FromNs(us * 1000);
    RFS_ASSIGN_OR_RETURN(int64_t left, ParseIntAt(at, "left_count", f[2]));
    RFS_ASSIGN_OR_RETURN(int64_t right, ParseIntAt(at, "right_count", f[3]));

    Scan2d scan;
    scan.t = t;
    scan.angle_min_rad = TinySlamAngleMinRad();
    scan.angle_increment_rad = TinySlamAngleIncrementRad();
    scan.max_range_m = options.max_range_m;
    scan.ranges_m.reserve(kTinySlamBeams);
    for (int i = 0; i < kTinySlamBeams; ++i) {
      const size_t column = kFirstRangeField - 1 + i;
      const std::string field = "range_" + std::to_string(i);
      RFS_ASSIGN_OR_RETURN(int64_t mm, ParseIntAt(at, field, f[column]));
      if (mm < 0 || mm > static_cast<int64_t>(streams::kMaxRangeM * 1000)) {
        return FieldError(
            at, field, std::to_string(mm) + " mm is outside [0, 100] m");
      }
      if (mm > 0 && mm < kMinValidRangeMm) {
        summary.AddAdjusted(
            "URG-04LX error codes 1..19 written as 0 (no return)",
            at.ToString() + ": " + field);
        mm = 0;
      }
      scan.ranges_m.push_back(static_cast<float>(mm) / 1000.0f);
    }
    RFS_RETURN_IF_ERROR(writer.AddWheelEncoders({t, left, right}));
    RFS_RETURN_IF_ERROR(writer.AddScan(std::move(scan)));
  }
  RFS_RETURN_IF_ERROR(writer.Finish());
  return summary;
}

}  // namespace rfs::ingest
