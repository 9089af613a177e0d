#include "ingest/importers/carmen.h"

#include <cmath>
#include <map>
#include <numbers>
#include <optional>
#include <vector>

#include "ingest/bundle_format.h"
#include "ingest/importers/internal/fields.h"
#include "ingest/importers/internal/import_writer.h"
#include "ingest/importers/internal/line_reader.h"

namespace rfs::ingest {
namespace {

using internal::FieldError;
using internal::LineReader;
using internal::ParseDoubleAt;
using internal::ParseIntAt;
using internal::ParseLogSecondsAt;
using internal::TextPlace;

constexpr double kPi = std::numbers::pi;

// The families of laser messages, with their layouts for errors.
enum class Layout { kFlaser, kRobotLaser, kRawLaser, kOldLaser };

std::optional<Layout> LayoutOf(std::string_view type) {
  if (type == "FLASER" || type == "RLASER") return Layout::kFlaser;
  if (type == "ROBOTLASER1" || type == "ROBOTLASER2")
    return Layout::kRobotLaser;
  if (type.size() == 9 && type.starts_with("RAWLASER") && type[8] >= '1' &&
      type[8] <= '4') {
    return Layout::kRawLaser;
  }
  if (type.size() == 6 && type.starts_with("LASER") && type[5] >= '1' &&
      type[5] <= '4') {
    return Layout::kOldLaser;
  }
  return std::nullopt;
}

std::string_view LayoutText(Layout layout) {
  switch (layout) {
    case Layout::kFlaser:
      return "FLASER n r1..rn x y theta odom_x odom_y odom_theta "
             "ipc_timestamp [host [logger_timestamp]]";
    case Layout::kRobotLaser:
      return "ROBOTLASER1 type start fov resolution max_range accuracy mode "
             "n r1..rn m e1..em laser_x laser_y laser_theta robot_x robot_y "
             "robot_theta tv rv forward side turn ipc_timestamp [host "
             "[logger_timestamp]]";
    case Layout::kRawLaser:
      return "RAWLASER1 type start fov resolution max_range accuracy mode n "
             "r1..rn m e1..em ipc_timestamp [host [logger_timestamp]]";
    case Layout::kOldLaser:
      return "LASER1 n r1..rn ipc_timestamp [host [logger_timestamp]]";
  }
  return "";
}

// The two clocks of a message; either may be absent (an old log's tail).
struct Stamps {
  std::optional<Time> ipc;
  std::optional<Time> logger;
};

// TAIL: ipc_timestamp [host [logger_timestamp]], from field `first`.
StatusOr<Stamps> ParseTail(const TextPlace& at,
                           const std::vector<std::string_view>& f,
                           size_t first,
                           std::string_view layout) {
  if (f.size() < first + 1 || f.size() > first + 3) {
    return internal::ExpectFieldCount(
        at, f.size(), f.size() < first + 1 ? first + 1 : first + 3, layout);
  }
  Stamps s;
  RFS_ASSIGN_OR_RETURN(s.ipc, ParseLogSecondsAt(at, "ipc_timestamp", f[first]));
  // The host name (f[first + 1]) is free text.
  if (f.size() == first + 3) {
    RFS_ASSIGN_OR_RETURN(
        s.logger, ParseLogSecondsAt(at, "logger_timestamp", f[first + 2]));
  }
  return s;
}

struct LaserMessage {
  std::string type;
  Scan2d scan;  // Without its time.
  // FLASER's x y theta, ROBOTLASER's laser pose; odom_x..., robot_x....
  std::optional<Rigid2d> world_T_laser;
  std::optional<Rigid2d> odom_T_base;
  Stamps stamps;
};

StatusOr<std::vector<float>> ParseRanges(const TextPlace& at,
                                         const std::vector<std::string_view>& f,
                                         size_t first,
                                         size_t count) {
  std::vector<float> ranges;
  ranges.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    const std::string field = "r" + std::to_string(i + 1);
    RFS_ASSIGN_OR_RETURN(double r, ParseDoubleAt(at, field, f[first + i]));
    if (r < 0 || r > streams::kMaxRangeM) {
      return FieldError(
          at,
          field,
          "range " + std::string(f[first + i]) + " m is outside [0, 100] m");
    }
    ranges.push_back(static_cast<float>(r));
  }
  return ranges;
}

StatusOr<size_t> ParseCount(const TextPlace& at,
                            const std::vector<std::string_view>& f,
                            size_t index,
                            const char* field,
                            int64_t max,
                            std::string_view layout) {
  if (f.size() <= index) {
    return internal::ExpectFieldCount(at, f.size(), index + 2, layout);
  }
  RFS_ASSIGN_OR_RETURN(int64_t n, ParseIntAt(at, field, f[index]));
  if (n < 0 || n > max) {
    return FieldError(at,
                      field,
                      "count " + std::to_string(n) + " is outside [0, " +
                          std::to_string(max) + "]");
  }
  return static_cast<size_t>(n);
}

StatusOr<Rigid2d> ParsePose(const TextPlace& at,
                            const std::vector<std::string_view>& f,
                            size_t first,
                            const char* const names[3]) {
  double v[3];
  for (size_t k = 0; k < 3; ++k) {
    RFS_ASSIGN_OR_RETURN(v[k], ParseDoubleAt(at, names[k], f[first + k]));
  }
  return Rigid2d(v[0], v[1], v[2]);
}

constexpr const char* kFlaserPose[3] = {"x", "y", "theta"};
constexpr const char* kFlaserOdom[3] = {"odom_x", "odom_y", "odom_theta"};
constexpr const char* kLaserPose[3] = {
    "laser_pose_x", "laser_pose_y", "laser_pose_theta"};
constexpr const char* kRobotPose[3] = {
    "robot_pose_x", "robot_pose_y", "robot_pose_theta"};

// FLASER, RLASER, LASER1..4: CARMEN's guess of the geometry from the count.
StatusOr<LaserMessage> ParseGuessedLaser(const TextPlace& at,
                                         const std::vector<std::string_view>& f,
                                         Layout layout) {
  const std::string_view text = LayoutText(layout);
  RFS_ASSIGN_OR_RETURN(size_t n,
                       ParseCount(at, f, 1, "n", streams::kMaxScanBeams, text));
  if (n < 1) return FieldError(at, "n", "beam count 0: no scan");
  const size_t poses = layout == Layout::kFlaser ? 6 : 0;
  if (f.size() < 2 + n + poses + 1) {
    return internal::ExpectFieldCount(at, f.size(), 2 + n + poses + 3, text);
  }
  LaserMessage m;
  m.type = std::string(f[0]);
  RFS_ASSIGN_OR_RETURN(m.scan.ranges_m, ParseRanges(at, f, 2, n));
  m.scan.angle_min_rad = -kPi / 2;
  m.scan.angle_increment_rad = CarmenAngleIncrementRad(static_cast<int>(n));
  if (layout == Layout::kFlaser) {
    RFS_ASSIGN_OR_RETURN(m.world_T_laser, ParsePose(at, f, 2 + n, kFlaserPose));
    RFS_ASSIGN_OR_RETURN(m.odom_T_base, ParsePose(at, f, 5 + n, kFlaserOdom));
  }
  RFS_ASSIGN_OR_RETURN(m.stamps, ParseTail(at, f, 2 + n + poses, text));
  return m;
}

// ROBOTLASER1/2 and RAWLASER1..4: the message's own geometry.
StatusOr<LaserMessage> ParseConfiguredLaser(
    const TextPlace& at,
    const std::vector<std::string_view>& f,
    Layout layout) {
  const std::string_view text = LayoutText(layout);
  if (f.size() < 9) return internal::ExpectFieldCount(at, f.size(), 12, text);
  static constexpr const char* kConfig[5] = {"start_angle",
                                             "field_of_view",
                                             "angular_resolution",
                                             "maximum_range",
                                             "accuracy"};
  double config[5];
  for (size_t k = 0; k < 5; ++k) {
    RFS_ASSIGN_OR_RETURN(config[k], ParseDoubleAt(at, kConfig[k], f[2 + k]));
  }
  RFS_RETURN_IF_ERROR(ParseIntAt(at, "laser_type", f[1]));
  RFS_RETURN_IF_ERROR(ParseIntAt(at, "remission_mode", f[7]));
  if (!(config[2] > 0)) {
    return FieldError(at,
                      "angular_resolution",
                      "must be positive (" + std::string(f[4]) + ")");
  }
  if (std::abs(config[0]) > 2 * kPi) {
    return FieldError(at, "start_angle", "beyond 2 pi rad");
  }
  RFS_ASSIGN_OR_RETURN(
      size_t n,
      ParseCount(at, f, 8, "num_readings", streams::kMaxScanBeams, text));
  if (n < 1) return FieldError(at, "num_readings", "beam count 0: no scan");
  RFS_ASSIGN_OR_RETURN(
      size_t m_count,
      ParseCount(at, f, 9 + n, "num_remissions", streams::kMaxScanBeams, text));
  const size_t after = 10 + n + m_count;  // The field after the remissions.
  const size_t poses = layout == Layout::kRobotLaser ? 11 : 0;
  if (f.size() < after + poses + 1) {
    return internal::ExpectFieldCount(at, f.size(), after + poses + 3, text);
  }
  LaserMessage m;
  m.type = std::string(f[0]);
  RFS_ASSIGN_OR_RETURN(m.scan.ranges_m, ParseRanges(at, f, 9, n));
  for (size_t k = 0; k < m_count; ++k) {
    RFS_RETURN_IF_ERROR(
        ParseDoubleAt(at, "e" + std::to_string(k + 1), f[10 + n + k]));
  }
  m.scan.angle_min_rad = config[0];
  m.scan.angle_increment_rad = config[2];
  if (config[3] > 0) m.scan.max_range_m = config[3];
  if (layout == Layout::kRobotLaser) {
    RFS_ASSIGN_OR_RETURN(m.world_T_laser, ParsePose(at, f, after, kLaserPose));
    RFS_ASSIGN_OR_RETURN(m.odom_T_base,
                         ParsePose(at, f, after + 3, kRobotPose));
    static constexpr const char* kMotion[5] = {
        "tv", "rv", "forward_safety_dist", "side_safety_dist", "turn_axis"};
    for (size_t k = 0; k < 5; ++k) {
      RFS_RETURN_IF_ERROR(ParseDoubleAt(at, kMotion[k], f[after + 6 + k]));
    }
  }
  RFS_ASSIGN_OR_RETURN(m.stamps, ParseTail(at, f, after + poses, text));
  return m;
}

StatusOr<LaserMessage> ParseLaser(const TextPlace& at,
                                  const std::vector<std::string_view>& f,
                                  Layout layout) {
  if (layout == Layout::kFlaser || layout == Layout::kOldLaser) {
    return ParseGuessedLaser(at, f, layout);
  }
  return ParseConfiguredLaser(at, f, layout);
}

struct OdomMessage {
  Rigid2d odom_T_base;
  Stamps stamps;
};

StatusOr<OdomMessage> ParseOdom(const TextPlace& at,
                                const std::vector<std::string_view>& f) {
  constexpr std::string_view kLayout =
      "ODOM x y theta tv rv accel ipc_timestamp [host [logger_timestamp]]";
  if (f.size() < 8)
    return internal::ExpectFieldCount(at, f.size(), 10, kLayout);
  OdomMessage m;
  RFS_ASSIGN_OR_RETURN(m.odom_T_base, ParsePose(at, f, 1, kFlaserPose));
  static constexpr const char* kRates[3] = {"tv", "rv", "accel"};
  for (size_t k = 0; k < 3; ++k) {
    RFS_RETURN_IF_ERROR(ParseDoubleAt(at, kRates[k], f[4 + k]));
  }
  RFS_ASSIGN_OR_RETURN(m.stamps, ParseTail(at, f, 7, kLayout));
  return m;
}

// What the first reading found.
struct LogSurvey {
  struct Laser {
    std::vector<int64_t> lines;
    std::vector<Stamps> stamps;
    // The first malformed message of this type: an error only if the type
    // is the one imported.
    Status error = Status::Ok();
  };
  std::map<std::string, Laser> lasers;
  std::vector<int64_t> odom_lines;
  std::vector<Stamps> odom_stamps;
};

StatusOr<LogSurvey> SurveyLog(const std::filesystem::path& log) {
  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(log));
  LogSurvey s;
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    const TextPlace at{reader->name(), reader->line_number()};
    const auto f = internal::SplitBlanks(*line);
    if (f.empty() || f[0].starts_with('#')) continue;
    // A malformed message is an error only when its kind is imported: the
    // second reading reports it with its place.
    if (f[0] == "ODOM") {
      StatusOr<OdomMessage> m = ParseOdom(at, f);
      s.odom_lines.push_back(at.line);
      s.odom_stamps.push_back(m.ok() ? m->stamps : Stamps{});
      continue;
    }
    const std::optional<Layout> layout = LayoutOf(f[0]);
    if (!layout) continue;
    StatusOr<LaserMessage> m = ParseLaser(at, f, *layout);
    LogSurvey::Laser& l = s.lasers[std::string(f[0])];
    if (!m.ok()) {
      if (l.error.ok()) l.error = m.status();
      continue;
    }
    l.lines.push_back(at.line);
    l.stamps.push_back(m->stamps);
  }
  return s;
}

// How many consecutive scans a clock fails to order (stamped at or before
// the one before), or -1 when a scan lacks it.
int64_t Disorder(const std::vector<Stamps>& stamps, bool logger) {
  int64_t bad = 0;
  std::optional<Time> last;
  for (const Stamps& s : stamps) {
    const std::optional<Time>& t = logger ? s.logger : s.ipc;
    if (!t) return -1;
    if (last && !(*t > *last)) ++bad;
    last = t;
  }
  return bad;
}

struct ClockChoice {
  CarmenClock clock = CarmenClock::kIpc;
  std::string why;  // For the summary when it is the file order.
};

StatusOr<ClockChoice> ChooseClock(const LogSurvey::Laser& laser,
                                  const CarmenImportOptions& options,
                                  const std::string& type) {
  const int64_t n = static_cast<int64_t>(laser.stamps.size());
  const auto orders = [&](int64_t bad) {
    return bad >= 0 && (bad <= 1 || bad * 100 <= n - 1);
  };
  const int64_t ipc = Disorder(laser.stamps, false);
  const int64_t logger = Disorder(laser.stamps, true);
  const auto describe = [&](const char* name, int64_t bad) {
    return bad < 0 ? std::string(name) + " is missing"
                   : std::string(name) + " repeats or goes back at " +
                         std::to_string(bad) + " of " + std::to_string(n) +
                         " " + type + " messages";
  };
  ClockChoice c;
  switch (options.clock) {
    case CarmenClock::kIpc:
    case CarmenClock::kLogger: {
      const bool want_logger = options.clock == CarmenClock::kLogger;
      if (!orders(want_logger ? logger : ipc)) {
        return InvalidArgumentError(
            describe(want_logger ? "logger_timestamp" : "ipc_timestamp",
                     want_logger ? logger : ipc) +
                ": it cannot order the scans (--clock auto or file-order "
                "takes the file's order)",
            "CARMEN import clock");
      }
      c.clock = options.clock;
      return c;
    }
    case CarmenClock::kFileOrder:
      c.clock = CarmenClock::kFileOrder;
      c.why = "--clock file-order";
      return c;
    case CarmenClock::kAuto:
      break;
  }
  if (orders(ipc)) {
    c.clock = CarmenClock::kIpc;
  } else if (orders(logger)) {
    c.clock = CarmenClock::kLogger;
  } else {
    c.clock = CarmenClock::kFileOrder;
    c.why = describe("ipc_timestamp", ipc) + " and " +
            describe("logger_timestamp", logger);
  }
  return c;
}

// The laser messages to import: the option's, or the front laser.
StatusOr<std::string> ChooseLaser(const LogSurvey& survey,
                                  const CarmenImportOptions& options,
                                  const std::string& name) {
  if (!options.laser.empty()) {
    if (!LayoutOf(options.laser)) {
      return InvalidArgumentError(
          "'" + options.laser +
              "' is not a CARMEN laser message (FLASER, RLASER, "
              "ROBOTLASER1/2, RAWLASER1..4, LASER1..4)",
          "CARMEN import laser");
    }
    if (!survey.lasers.contains(options.laser)) {
      return InvalidArgumentError(
          "the log holds no " + options.laser + " message", name);
    }
    return options.laser;
  }
  for (const char* type : {"ROBOTLASER1", "FLASER", "RAWLASER1", "LASER1"}) {
    if (survey.lasers.contains(type)) return std::string(type);
  }
  return InvalidArgumentError(
      "the log holds no front laser message (ROBOTLASER1, FLASER, "
      "RAWLASER1, LASER1)",
      name);
}

// The time each scan of the chosen laser is written at: its clock's, or
// t0 + k / rate_hz; nullopt for scans out_of_order skips.
struct ScanTimes {
  std::vector<std::optional<Time>> times;
  std::vector<bool> retimed;
};

ScanTimes TimeScans(const LogSurvey::Laser& laser,
                    CarmenClock clock,
                    const CarmenImportOptions& options) {
  ScanTimes out;
  const size_t n = laser.stamps.size();
  out.times.resize(n);
  out.retimed.assign(n, false);
  if (clock == CarmenClock::kFileOrder) {
    const std::optional<Time>& first = laser.stamps.front().ipc;
    const Time t0 = first ? *first : Time();
    for (size_t k = 0; k < n; ++k) {
      out.times[k] =
          t0 + Duration::FromSeconds(static_cast<double>(k) / options.rate_hz);
    }
    return out;
  }
  std::optional<Time> last;
  for (size_t k = 0; k < n; ++k) {
    Time t = clock == CarmenClock::kLogger ? *laser.stamps[k].logger
                                           : *laser.stamps[k].ipc;
    if (last && t <= *last) {
      if (options.out_of_order == CarmenOutOfOrder::kSkip) continue;
      t = *last + Duration::FromNs(1000);
      out.retimed[k] = true;
    }
    out.times[k] = t;
    last = t;
  }
  return out;
}

// Times of the ODOM messages, for lasers without a pose: their own clock's
// when it orders the scans, otherwise spread evenly between the scans
// around them in the file (those before the first scan are left out).
std::vector<std::optional<Time>> TimeOdometry(const LogSurvey& survey,
                                              const LogSurvey::Laser& laser,
                                              const ScanTimes& scan_times,
                                              CarmenClock clock) {
  const size_t n = survey.odom_lines.size();
  std::vector<std::optional<Time>> out(n);
  if (clock != CarmenClock::kFileOrder) {
    std::optional<Time> last;
    for (size_t i = 0; i < n; ++i) {
      const std::optional<Time>& t = clock == CarmenClock::kLogger
                                         ? survey.odom_stamps[i].logger
                                         : survey.odom_stamps[i].ipc;
      if (!t || (last && *t <= *last)) continue;
      out[i] = t;
      last = t;
    }
    return out;
  }
  size_t k = 0;  // The first scan after the ODOM message.
  size_t i = 0;
  while (i < n) {
    while (k < laser.lines.size() && laser.lines[k] < survey.odom_lines[i]) ++k;
    size_t j = i;  // The ODOM messages in the same gap: [i, j).
    while (j < n &&
           (k == laser.lines.size() || survey.odom_lines[j] < laser.lines[k])) {
      ++j;
    }
    if (k > 0 && scan_times.times[k - 1]) {
      const Time a = *scan_times.times[k - 1];
      const bool has_next = k < laser.lines.size() && scan_times.times[k];
      const Duration gap =
          has_next ? *scan_times.times[k] - a : Duration::FromMilliseconds(1);
      for (size_t q = i; q < j; ++q) {
        const double f =
            static_cast<double>(q - i + 1) / static_cast<double>(j - i + 1);
        out[q] = a + Duration::FromNs(static_cast<int64_t>(
                         f * static_cast<double>(gap.ns())));
      }
    }
    i = j;
  }
  return out;
}

Status ValidateImportOptions(const CarmenImportOptions& options) {
  RFS_RETURN_IF_ERROR(internal::CheckMaxRangeM(options.max_range_m, "CARMEN"));
  if (!(options.rate_hz > 0) || options.rate_hz > 10000) {
    return InvalidArgumentError("must be within (0, 10000] Hz",
                                "CARMEN import rate_hz");
  }
  return options.noise.Validate();
}

// What the first reading decided for the second: the laser to import, its
// clock, the time of every scan and ODOM message, and what to write.
struct ImportPlan {
  std::string laser_type;
  Layout layout = Layout::kFlaser;
  ClockChoice clock;
  ScanTimes scan_times;
  std::vector<std::optional<Time>> odom_times;  // For lasers without a pose.
  bool has_pose = false;
  bool perturb = false;
  bool reference = false;  // Write the laser's poses as ground truth.
  bool rear = false;
  std::string clock_note;  // Every scan's adjustment when timed by the file.
};

StatusOr<ImportPlan> PlanImport(const LogSurvey& survey,
                                const CarmenImportOptions& options,
                                const std::string& name) {
  ImportPlan plan;
  RFS_ASSIGN_OR_RETURN(plan.laser_type, ChooseLaser(survey, options, name));
  const LogSurvey::Laser& laser = survey.lasers.at(plan.laser_type);
  RFS_RETURN_IF_ERROR(laser.error);
  RFS_ASSIGN_OR_RETURN(plan.clock,
                       ChooseClock(laser, options, plan.laser_type));
  plan.scan_times = TimeScans(laser, plan.clock.clock, options);
  plan.layout = *LayoutOf(plan.laser_type);
  plan.has_pose =
      plan.layout == Layout::kFlaser || plan.layout == Layout::kRobotLaser;
  plan.perturb = options.perturb_odometry_seed.has_value();
  plan.reference = options.reference_poses || plan.perturb;
  if (plan.reference && !plan.has_pose) {
    return FailedPreconditionError(
        plan.laser_type +
            " messages carry no pose: no reference poses to write or perturb",
        name);
  }
  if (!plan.has_pose) {
    plan.odom_times =
        TimeOdometry(survey, laser, plan.scan_times, plan.clock.clock);
  }
  plan.rear = plan.laser_type == "RLASER" || plan.laser_type == "ROBOTLASER2";
  if (plan.clock.clock == CarmenClock::kFileOrder) {
    plan.clock_note =
        plan.laser_type + " times from the order of the file at " +
        std::to_string(options.rate_hz) + " Hz (" + plan.clock.why + ")";
  }
  return plan;
}

Manifest PlanManifest(const ImportPlan& plan, const SurveyId& survey_id) {
  Manifest manifest;
  manifest.survey_id = survey_id;
  manifest.created_by = "rfsurvey import carmen";
  manifest.laser =
      LaserSensor{plan.rear ? Rigid2d(0, 0, kPi) : Rigid2d::Identity()};
  if (plan.reference) {
    manifest.groundtruth = GroundTruthInfo{"world", "base", "log reference"};
  }
  return manifest;
}

// The second reading of the log, one message at a time, into the writer.
class LogReplay {
 public:
  LogReplay(const ImportPlan& plan,
            const CarmenImportOptions& options,
            internal::ImportWriter& writer,
            ImportSummary& summary)
      : plan_(plan), options_(options), writer_(writer), summary_(summary) {
    if (plan.perturb)
      perturber_.emplace(options.noise, *options.perturb_odometry_seed);
  }

  Status Message(const TextPlace& at, const std::vector<std::string_view>& f) {
    const std::string where = at.ToString();
    const std::string_view type = f[0];
    if (type == "PARAM") return Param(at, where, f);
    if (type == "ODOM") return Odom(at, where, f);
    if (type != plan_.laser_type) {
      summary_.AddSkipped(std::string(type) + " messages (not imported)",
                          where);
      return Status::Ok();
    }
    return Laser(at, where, f);
  }

 private:
  // The laser's mounting, as long as no scan has fixed the manifest yet.
  Status Param(const TextPlace& at,
               const std::string& where,
               const std::vector<std::string_view>& f) {
    if (f.size() < 3) {
      return internal::LineError(
          at, "PARAM needs a name and a value ('PARAM name value ...')");
    }
    const std::string_view wanted =
        plan_.rear ? "robot_rearlaser_offset" : "robot_frontlaser_offset";
    if (f[1] != wanted) {
      summary_.AddSkipped(
          "PARAM messages other than " + std::string(wanted) + " (not used)",
          where);
      return Status::Ok();
    }
    RFS_ASSIGN_OR_RETURN(double offset_m, ParseDoubleAt(at, "value", f[2]));
    if (std::abs(offset_m) > 100) {
      return FieldError(
          at, "value", "laser offset beyond 100 m: not a robot's");
    }
    if (writer_.started()) {
      summary_.AddSkipped(
          "PARAM " + std::string(wanted) +
              " after the first scan (the manifest was already written "
              "with the earlier mounting)",
          where);
      return Status::Ok();
    }
    writer_.manifest().laser->base_T_laser =
        plan_.rear ? Rigid2d(-offset_m, 0, kPi) : Rigid2d(offset_m, 0, 0);
    return Status::Ok();
  }

  Status Odom(const TextPlace& at,
              const std::string& where,
              const std::vector<std::string_view>& f) {
    if (plan_.has_pose) {
      summary_.AddSkipped(
          "ODOM messages (not used: corrected logs rewrite them; the "
          "odometry comes from the laser messages' poses, see "
          "docs/importers.md)",
          where);
      ++odom_index_;
      return Status::Ok();
    }
    RFS_ASSIGN_OR_RETURN(OdomMessage m, ParseOdom(at, f));
    const std::optional<Time>& t = plan_.odom_times[odom_index_++];
    if (!t) {
      summary_.AddSkipped(
          plan_.clock.clock == CarmenClock::kFileOrder
              ? "ODOM messages before the first scan (no time to give "
                "them in the file's order)"
              : "ODOM messages stamped at or before the one before",
          where);
      return Status::Ok();
    }
    return writer_.AddOdometryPose({*t, m.odom_T_base});
  }

  Status Laser(const TextPlace& at,
               const std::string& where,
               const std::vector<std::string_view>& f) {
    RFS_ASSIGN_OR_RETURN(LaserMessage m, ParseLaser(at, f, plan_.layout));
    const size_t k = scan_index_++;
    if (!plan_.scan_times.times[k]) {
      summary_.AddSkipped(
          plan_.laser_type +
              " messages whose time is not after the previous scan's",
          where);
      return Status::Ok();
    }
    if (plan_.scan_times.retimed[k]) {
      summary_.AddAdjusted(
          plan_.laser_type +
              " times not after the previous scan's, moved to 1 us after it",
          where);
    }
    if (!plan_.clock_note.empty())
      summary_.AddAdjusted(plan_.clock_note, where);
    const Time t = *plan_.scan_times.times[k];
    Scan2d scan = std::move(m.scan);
    scan.t = t;
    scan.max_range_m = scan.max_range_m > 0
                           ? std::min(scan.max_range_m, options_.max_range_m)
                           : options_.max_range_m;
    RFS_RETURN_IF_ERROR(writer_.AddScan(std::move(scan)).WithContext(where));
    if (!plan_.has_pose) return Status::Ok();
    // The message's first pose is the laser's; the ground truth body is the
    // base.
    const Rigid2d world_T_base =
        *m.world_T_laser * writer_.manifest().laser->base_T_laser.inverse();
    const Rigid2d odom_T_base =
        plan_.perturb ? perturber_->Next(world_T_base) : *m.odom_T_base;
    RFS_RETURN_IF_ERROR(writer_.AddOdometryPose({t, odom_T_base}));
    if (!plan_.reference) return Status::Ok();
    return writer_.AddGroundTruth({t, Rigid3d::FromRigid2(world_T_base)});
  }

  const ImportPlan& plan_;
  const CarmenImportOptions& options_;
  internal::ImportWriter& writer_;
  ImportSummary& summary_;
  std::optional<OdometryPerturber> perturber_;
  size_t scan_index_ = 0;
  size_t odom_index_ = 0;
};

}  // namespace

std::string_view CarmenClockName(CarmenClock clock) {
  switch (clock) {
    case CarmenClock::kAuto:
      return "auto";
    case CarmenClock::kIpc:
      return "ipc";
    case CarmenClock::kLogger:
      return "logger";
    case CarmenClock::kFileOrder:
      return "file-order";
  }
  return "?";
}

StatusOr<CarmenClock> ParseCarmenClock(std::string_view text) {
  for (CarmenClock c : {CarmenClock::kAuto,
                        CarmenClock::kIpc,
                        CarmenClock::kLogger,
                        CarmenClock::kFileOrder}) {
    if (text == CarmenClockName(c)) return c;
  }
  return InvalidArgumentError(
      "'" + std::string(text) + "' is not auto, ipc, logger or file-order",
      "clock");
}

double CarmenAngleIncrementRad(int beams) {
  if (beams == 180 || beams == 181) return kPi / 180.0;
  if (beams == 360 || beams == 361) return kPi / 360.0;
  if (beams == 400 || beams == 401) return kPi / 720.0;
  return beams > 1 ? kPi / (beams - 1) : kPi;
}

StatusOr<ImportSummary> ImportCarmen(const std::filesystem::path& log,
                                     const std::filesystem::path& out_bundle,
                                     const CarmenImportOptions& options) {
  RFS_RETURN_IF_ERROR(ValidateImportOptions(options));
  RFS_ASSIGN_OR_RETURN(SurveyId survey_id,
                       internal::ChooseSurveyId(options.survey_id, log, true));
  RFS_ASSIGN_OR_RETURN(const LogSurvey survey, SurveyLog(log));
  const std::string name = log.filename().string();
  RFS_ASSIGN_OR_RETURN(const ImportPlan plan,
                       PlanImport(survey, options, name));

  RFS_ASSIGN_OR_RETURN(auto reader, LineReader::Open(log));
  ImportSummary summary;
  summary.kind = "carmen";
  summary.input = log;
  internal::ImportWriter writer(
      out_bundle, PlanManifest(plan, survey_id), options.bundle, summary);
  LogReplay replay(plan, options, writer, summary);
  while (true) {
    RFS_ASSIGN_OR_RETURN(std::optional<std::string_view> line, reader->Next());
    if (!line) break;
    ++summary.lines_read;
    const auto f = internal::SplitBlanks(*line);
    if (f.empty() || f[0].starts_with('#')) continue;
    RFS_RETURN_IF_ERROR(
        replay.Message({reader->name(), reader->line_number()}, f));
  }
  if (summary.scans == 0) {
    return InvalidArgumentError(
        "the log holds no " + plan.laser_type + " message with a usable time",
        name);
  }
  RFS_RETURN_IF_ERROR(writer.Finish());
  return summary;
}

}  // namespace rfs::ingest
