#ifndef RFS_SLAM_TESTING_DATASETS_H_
#define RFS_SLAM_TESTING_DATASETS_H_

#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam::testing {

// A 2D laser log as slam/ sees it: the typed records of the bundle that the
// importer writes, read back through the bundle reader (the path real surveys
// take). Only tests and benchmarks use this; the slam library never links
// ingest/.
struct LaserLog {
  std::vector<Scan2d> scans;
  std::vector<WheelEncoderSample> wheel_encoders;
  std::vector<OdometryPose> odometry_poses;
  std::vector<GroundTruthPose> ground_truth;
  Rigid2d base_T_laser;
  // From the manifest's wheel block (tinySLAM logs).
  DifferentialDriveOptions wheels;
};

// Imports a tinySLAM log (exp1.dat.gz) into a bundle under `work_dir` and
// reads it back.
StatusOr<LaserLog> LoadTinySlamLog(const std::filesystem::path& log,
                                   const std::filesystem::path& work_dir);

// Imports a DP-SLAM log (loop5.log.gz: Odometry/Laser pairs, no time stamps;
// the importer's default 5 Hz clock) and reads it back.
StatusOr<LaserLog> LoadDpSlamLog(const std::filesystem::path& log,
                                 const std::filesystem::path& work_dir);

// Imports a CARMEN log with reference poses as ground truth and, with a seed,
// odometry made from the reference poses plus the importer's documented noise
// model (OdometryNoiseModel defaults).
StatusOr<LaserLog> LoadCarmenLog(const std::filesystem::path& log,
                                 const std::filesystem::path& work_dir,
                                 std::optional<uint64_t> perturb_odometry_seed);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_DATASETS_H_
