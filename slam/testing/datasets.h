#ifndef RFS_SLAM_TESTING_DATASETS_H_
#define RFS_SLAM_TESTING_DATASETS_H_

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/records.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/evaluation.h"
#include "slam/rgbd_frame.h"
#include "slam/rgbd_tracking.h"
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

// An RGB-D sequence as slam/ sees it: the calibration of the bundle's
// sensors.rgbd block, the frames and the images' bytes read back through the
// bundle reader, and the ground truth.
struct RgbdSequence {
  RgbdCalibration calibration;
  double depth_scale_m_per_unit = 0.001;
  std::vector<RgbdFrameRef> frames;
  std::vector<GroundTruthPose> ground_truth;
  // Bundle member -> bytes.
  std::map<std::string, std::string> blobs;

  // Decodes frame `index` (thread-safe: the map is only read).
  StatusOr<RgbdTrackingInput> Load(size_t index) const;
  Trajectory GroundTruthTrajectory() const {
    return TrajectoryFromGroundTruth(ground_truth);
  }
};

// TUM's Freiburg 1 colour camera: intrinsics and distortion as the TUM
// importer presets them (the dataset's documentation), 640 x 480.
PinholeCamera TumFreiburg1Camera();

// Imports a TUM RGB-D folder / a 7-Scenes folder into a bundle under
// `work_dir` and reads it back; reads any bundle (a simulated survey).
StatusOr<RgbdSequence> LoadTumSequence(const std::filesystem::path& dir,
                                       const std::filesystem::path& work_dir);
StatusOr<RgbdSequence> LoadSevenScenesSequence(
    const std::filesystem::path& dir, const std::filesystem::path& work_dir);
StatusOr<RgbdSequence> LoadRgbdBundle(const std::filesystem::path& bundle);

// TUM's depth images are taken 12-17 ms before or after their RGB images
// (the pairing alternates sides), while fr1_xyz's hand-held camera moves
// about 0.35 m/s: the geometry a frame's pose is measured from (the depth,
// which ICP aligns and the keypoints are back-projected through) is up to
// 6 mm from where the camera was at the RGB time, the bundle's frame time.
// This restamps an estimate of a TUM folder's frames with their depth
// images' times (depth.txt, paired as associate.py does, within 20 ms), so
// that it is evaluated where it was measured; at the RGB times RPE would
// charge the pairing's alternation (up to 11 mm a step) to the odometry.
// Errors: NotFound without depth.txt, InvalidArgument for a pose without a
// depth time.
StatusOr<Trajectory> AtTumDepthTimes(const Trajectory& estimate,
                                     const std::filesystem::path& tum_dir);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_DATASETS_H_
