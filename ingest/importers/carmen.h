#ifndef RFS_INGEST_IMPORTERS_CARMEN_H_
#define RFS_INGEST_IMPORTERS_CARMEN_H_

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

#include "core/status.h"
#include "ingest/bundle_writer.h"
#include "ingest/importers/import_summary.h"
#include "ingest/importers/odometry_noise.h"

namespace rfs::ingest {

// What to do with a FLASER message whose time is not after the previous
// one's. The Intel log has four, each a few tenths of a second early while its
// pose continues the motion in message order, so the order of the messages is
// right and their clock is not.
enum class CarmenOutOfOrder {
  kRetime,  // Keep it, 1 us after the previous scan (noted as adjusted).
  kSkip,    // Leave it out (noted as skipped).
};

// Which of a message's clocks orders the scans.
enum class CarmenClock {
  // The ipc_timestamp (the sensor's time) when it orders the scans, else
  // the logger_timestamp when that does, else the order of the file at
  // rate_hz. A clock orders the scans when all of them carry it and at most
  // 1 % of consecutive scans (or one) are stamped at or before the one
  // before (the Intel log has four of 910); those few are handled by
  // out_of_order.
  kAuto,
  kIpc,
  kLogger,
  // Scan k at t0 + k / rate_hz, t0 the first scan's ipc_timestamp when it
  // is a valid time, else 0.
  kFileOrder,
};
std::string_view CarmenClockName(CarmenClock clock);
// "auto", "ipc", "logger", "file-order"; InvalidArgument otherwise.
StatusOr<CarmenClock> ParseCarmenClock(std::string_view text);

struct CarmenImportOptions {
  // Empty: the file name without ".gz" and extension.
  std::string survey_id;
  // Also write the FLASER poses (x y theta) as ground truth of the base in a
  // "world" frame. They are whatever the log's author put there (in the Intel
  // log: GMapping-corrected poses), so they are a reference, not a truth.
  bool reference_poses = false;
  // Replace the log's odometry by the reference poses perturbed with `noise`
  // (see OdometryPerturber), seeded with this value; implies
  // reference_poses. For logs whose own odometry is corrected or broken.
  std::optional<uint64_t> perturb_odometry_seed;
  OdometryNoiseModel noise;
  // Ranges at or beyond this are "no return" (the SICK reports 81.83 m);
  // 80 m is what CARMEN's own reader assumes for FLASER messages
  // (carmen_string_to_robot_laser_message_orig in readlog.c).
  double max_range_m = 80.0;
  CarmenOutOfOrder out_of_order = CarmenOutOfOrder::kRetime;
  // The laser messages that become the scans: empty for the front laser as
  // the log carries it (ROBOTLASER1, else FLASER, else RAWLASER1, else
  // LASER1), or a message name (FLASER, RLASER, ROBOTLASER1/2, RAWLASER1..4,
  // LASER1..4). The others are counted as skipped.
  std::string laser;
  CarmenClock clock = CarmenClock::kAuto;
  // The scan rate that times the scans by the order of the file, when no
  // clock orders them (kAuto) or kFileOrder asks for it. 5 Hz: a SICK LMS
  // on CARMEN's 38400-baud serial line, the rate of the Intel and Freiburg
  // raw logs (about 4.5-5 scans a second). Only rates and speeds downstream
  // depend on it, never the map.
  double rate_hz = 5.0;
  BundleWriterOptions bundle;
};

// Imports a CARMEN text log (plain or gzip) into a bundle at `out_bundle`,
// reading it twice (first the message types and clocks, then the records).
// The laser messages (docs/importers.md lists the layouts as CARMEN's
// readlog.c reads them):
//   FLASER|RLASER n r1..rn x y theta odom_x odom_y odom_theta TAIL
//   ROBOTLASER1|2 type start fov resolution max_range accuracy mode n
//     r1..rn m e1..em laser_x laser_y laser_theta robot_x robot_y
//     robot_theta tv rv forward_safety side_safety turn_axis TAIL
//   RAWLASER1..4 type start fov resolution max_range accuracy mode n
//     r1..rn m e1..em TAIL
//   LASER1..4 n r1..rn TAIL
// with TAIL "ipc_timestamp host logger_timestamp", or in old logs
// "ipc_timestamp host" or "ipc_timestamp"; times are decimal seconds, also in
// exponent notation. FLASER/RLASER/LASERn scans take CARMEN's guess of their
// geometry (from -pi/2, 1 degree apart for 180 or 181 beams, 0.5 for 360 or
// 361, 0.25 for 400 or 401, else pi / (n - 1)), the others their own. The
// odometry is the message's (odom_x..., robot_x...); messages without a pose
// (RAWLASER, LASER) take it from the ODOM messages ("ODOM x y theta tv rv
// accel TAIL"), which are otherwise not used (corrected logs rewrite them:
// the Intel log's are out of order and jump). The front laser's mounting
// comes from "PARAM robot_frontlaser_offset" (the rear's from
// robot_rearlaser_offset, facing back) when it precedes the first scan.
// Times come from the clock `clock` chooses; the summary says which, and
// notes the scans whose times were made from the order of the file or
// moved, with their lines. NEFF, the other PARAMs and every other message
// are counted as skipped. Errors: NotFound for a missing file;
// InvalidArgument "log:line: field" for a malformed laser, ODOM or PARAM
// line, a negative time, an option out of range, a clock that was asked for
// and does not order the scans; FailedPrecondition for perturbed odometry
// from messages without a reference pose; DataLoss for a corrupt gzip
// stream; IoError when writing fails.
StatusOr<ImportSummary> ImportCarmen(const std::filesystem::path& log,
                                     const std::filesystem::path& out_bundle,
                                     const CarmenImportOptions& options = {});

// CARMEN's angle between FLASER beams for a message of n beams
// (carmen_laser_guess_angle_increment), radians.
double CarmenAngleIncrementRad(int beams);

}  // namespace rfs::ingest

#endif  // RFS_INGEST_IMPORTERS_CARMEN_H_
