#include "slam/testing/datasets.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <span>
#include <string>

#include "ingest/bundle_reader.h"
#include "ingest/importers/carmen.h"
#include "ingest/importers/dpslam_log.h"
#include "ingest/importers/seven_scenes.h"
#include "ingest/importers/tinyslam_log.h"
#include "ingest/importers/tum.h"
#include "slam/image_io.h"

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
  log.scans = std::move(sink.Of<streams::Scans>());
  log.wheel_encoders = std::move(sink.Of<streams::WheelEncoders>());
  log.odometry_poses = std::move(sink.Of<streams::OdometryPoses>());
  log.ground_truth = std::move(sink.Of<streams::GroundTruth>());
  if (sink.manifest.laser) log.base_T_laser = sink.manifest.laser->base_T_laser;
  if (sink.manifest.wheels) {
    log.wheels.ticks_per_turn = sink.manifest.wheels->ticks_per_turn;
    log.wheels.wheel_radius_m = sink.manifest.wheels->wheel_radius_m;
    log.wheels.half_axle_m = sink.manifest.wheels->half_axle_m;
    log.wheels.left_right_ratio = sink.manifest.wheels->left_right_ratio;
  }
  return log;
}

std::span<const uint8_t> Bytes(const std::string& s) {
  return {reinterpret_cast<const uint8_t*>(s.data()), s.size()};
}

}  // namespace

StatusOr<RgbdTrackingInput> RgbdSequence::Load(size_t index) const {
  if (index >= frames.size())
    return InvalidArgumentError("no frame " + std::to_string(index));
  const RgbdFrameRef& f = frames[index];
  const auto rgb = blobs.find(f.rgb_ref);
  const auto depth = blobs.find(f.depth_ref);
  if (rgb == blobs.end() || depth == blobs.end())
    return NotFoundError("image bytes missing", f.rgb_ref);
  RgbdTrackingInput input;
  input.t = f.t;
  RFS_ASSIGN_OR_RETURN(input.rgb, DecodeRgb(Bytes(rgb->second)));
  RFS_ASSIGN_OR_RETURN(
      input.depth, DecodeDepth(Bytes(depth->second), depth_scale_m_per_unit));
  return input;
}

StatusOr<RgbdSequence> LoadRgbdBundle(const std::filesystem::path& bundle) {
  std::error_code ec;
  const std::filesystem::path spool =
      bundle.parent_path() / (bundle.filename().string() + ".spool");
  std::filesystem::create_directories(spool, ec);
  if (ec)
    return IoError("cannot create " + spool.string() + ": " + ec.message());
  ingest::MemorySink sink;
  ingest::ValidationReport report;
  ingest::BundleReaderOptions options;
  options.spool_dir = spool;
  auto stats = ingest::ReadBundle(bundle, options, sink, report);
  std::filesystem::remove_all(spool, ec);
  RFS_RETURN_IF_ERROR(stats);
  if (!report.ok()) return report.ToStatus();
  if (!sink.manifest.rgbd)
    return InvalidArgumentError("the bundle has no RGB-D sensor",
                                bundle.string());
  const ingest::RgbdSensor& s = *sink.manifest.rgbd;
  RgbdSequence seq;
  seq.calibration.rgb = s.rgb;
  seq.calibration.depth = s.depth_registered ? s.rgb : s.depth;
  seq.calibration.depth_registered = s.depth_registered;
  seq.calibration.camera_T_depth = s.camera_T_depth;
  seq.depth_scale_m_per_unit = s.depth_scale_m_per_unit;
  seq.frames = std::move(sink.Of<streams::Frames>());
  seq.ground_truth = std::move(sink.Of<streams::GroundTruth>());
  for (ingest::MemorySink::Blob& b : sink.blobs)
    seq.blobs[b.member] = std::move(b.bytes);
  return seq;
}

StatusOr<Trajectory> AtTumDepthTimes(const Trajectory& estimate,
                                     const std::filesystem::path& tum_dir) {
  const std::filesystem::path list = tum_dir / "depth.txt";
  std::ifstream in(list);
  if (!in) return NotFoundError("cannot open", list.string());
  std::vector<Time> depth_times;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    RFS_ASSIGN_OR_RETURN(Time t, ParseSeconds(line.substr(0, line.find(' '))));
    depth_times.push_back(t);
  }
  // associate.py's pairing: the closest pairs first, each image once.
  struct Pair {
    int64_t dt_ns;
    size_t pose, depth;
  };
  std::vector<Pair> pairs;
  for (size_t i = 0; i < estimate.size(); ++i) {
    for (size_t j = 0; j < depth_times.size(); ++j) {
      const int64_t dt = std::abs((depth_times[j] - estimate[i].t).ns());
      if (dt < 20'000'000) pairs.push_back({dt, i, j});
    }
  }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return a.dt_ns < b.dt_ns;
  });
  std::vector<bool> pose_done(estimate.size()), depth_done(depth_times.size());
  Trajectory out = estimate;
  for (const Pair& p : pairs) {
    if (pose_done[p.pose] || depth_done[p.depth]) continue;
    pose_done[p.pose] = depth_done[p.depth] = true;
    out[p.pose].t = depth_times[p.depth];
  }
  for (size_t i = 0; i < out.size(); ++i) {
    if (!pose_done[i]) {
      return InvalidArgumentError(
          "pose " + std::to_string(i) + " has no depth image within 20 ms",
          list.string());
    }
  }
  return out;
}

StatusOr<RgbdSequence> LoadTumSequence(const std::filesystem::path& dir,
                                       const std::filesystem::path& work_dir) {
  const std::filesystem::path bundle = work_dir / "tum.tar";
  RFS_RETURN_IF_ERROR(ingest::ImportTum(dir, bundle));
  return LoadRgbdBundle(bundle);
}

StatusOr<RgbdSequence> LoadSevenScenesSequence(
    const std::filesystem::path& dir, const std::filesystem::path& work_dir) {
  const std::filesystem::path bundle = work_dir / "7scenes.tar";
  RFS_RETURN_IF_ERROR(ingest::ImportSevenScenes(dir, bundle));
  return LoadRgbdBundle(bundle);
}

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

PinholeCamera TumFreiburg1Camera() {
  return ingest::TumRgbdSensor(ingest::TumPreset::kFreiburg1).rgb;
}

}  // namespace rfs::slam::testing
