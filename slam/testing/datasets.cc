#include "slam/testing/datasets.h"

#include "ingest/bundle_reader.h"
#include "ingest/importers/carmen.h"
#include "ingest/importers/dpslam_log.h"
#include "ingest/importers/tinyslam_log.h"

namespace rfs::slam::testing {
namespace {

StatusOr<LaserLog> ReadBack(const std::filesystem::path& bundle) {
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  RFS_ASSIGN_OR_RETURN(
      ingest::BundleStats stats,
      ingest::ReadBundle(bundle, ingest::BundleReaderOptions{}, sink, report));
  (void)stats;
  if (!report.ok()) return report.ToStatus();
  LaserLog log;
  log.scans = std::move(sink.scans);
  log.wheel_encoders = std::move(sink.wheel_encoders);
  log.odometry_poses = std::move(sink.odometry_poses);
  log.ground_truth = std::move(sink.groundtruth);
  if (sink.manifest.laser) log.base_T_laser = sink.manifest.laser->base_T_laser;
  if (sink.manifest.wheels) {
    log.wheels.ticks_per_turn = sink.manifest.wheels->ticks_per_turn;
    log.wheels.wheel_radius_m = sink.manifest.wheels->wheel_radius_m;
    log.wheels.half_axle_m = sink.manifest.wheels->half_axle_m;
    log.wheels.left_right_ratio = sink.manifest.wheels->left_right_ratio;
  }
  return log;
}

}  // namespace

StatusOr<LaserLog> LoadTinySlamLog(const std::filesystem::path& log,
                                   const std::filesystem::path& work_dir) {
  const std::filesystem::path bundle = work_dir / "tinyslam.tar";
  const auto imported = ingest::ImportTinySlamLog(log, bundle);
  RFS_RETURN_IF_ERROR(imported);
  return ReadBack(bundle);
}

StatusOr<LaserLog> LoadDpSlamLog(const std::filesystem::path& log,
                                 const std::filesystem::path& work_dir) {
  const std::filesystem::path bundle = work_dir / "dpslam.tar";
  const auto imported = ingest::ImportDpSlamLog(log, bundle);
  RFS_RETURN_IF_ERROR(imported);
  return ReadBack(bundle);
}

StatusOr<LaserLog> LoadCarmenLog(
    const std::filesystem::path& log,
    const std::filesystem::path& work_dir,
    std::optional<uint64_t> perturb_odometry_seed) {
  const std::filesystem::path bundle = work_dir / "carmen.tar";
  ingest::CarmenImportOptions options;
  options.reference_poses = true;
  options.perturb_odometry_seed = perturb_odometry_seed;
  const auto imported = ingest::ImportCarmen(log, bundle, options);
  RFS_RETURN_IF_ERROR(imported);
  return ReadBack(bundle);
}

}  // namespace rfs::slam::testing
