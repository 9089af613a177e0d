#ifndef RFS_SLAM_POINT_CLOUD_MAP_H_
#define RFS_SLAM_POINT_CLOUD_MAP_H_

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"
#include "slam/rgbd_frame.h"

namespace rfs::slam {

// A point of the 3D model: a position in the map frame and a colour.
struct ColoredPoint {
  Eigen::Vector3f position_m = Eigen::Vector3f::Zero();
  uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const ColoredPoint&, const ColoredPoint&) = default;
};

struct PointCloudMapOptions {
  // Edge of the fusion voxels. Every voxel keeps the mean position and
  // colour of all the points that fell in it (what pcl::VoxelGrid computes
  // for one cloud, kept incrementally over frames). Smaller voxels keep
  // finer detail and cost memory as the inverse square (surfaces).
  double voxel_size_m = 0.02;
  // The memory bound: when the map would hold more voxels, the voxel edge
  // doubles and every voxel is merged into its coarser parent (sums add,
  // so the means stay exact). About 64 bytes per voxel (hash map node and
  // sums): the default caps the model near 64 MB whatever the survey's
  // length; a 56 m office corridor at 2 cm needs about 1.4 M voxels.
  size_t max_voxels = 1'000'000;
  // Every pixel_stride-th pixel of each row and column of a frame is added.
  int pixel_stride = 2;
  // Depth beyond this is left out of the model: the Kinect's error grows
  // with z^2 (2.5 cm at 4 m) and far points would blur near surfaces.
  double max_depth_m = 4.0;

  // The options a run spec sets, with their ranges (rgbd_options.cc).
  static const OptionSchema<PointCloudMapOptions>& Schema();
  // InvalidArgument naming the field ("PointCloudMapOptions.voxel_size_m").
  Status Validate() const;
};

// A coloured point cloud fused from registered frames (the keyframes of an
// RGB-D tracking run) on a voxel grid, with a bounded footprint. Not
// thread-safe. Deterministic: the same frames and poses give the same points
// in the same order.
class PointCloudMap {
 public:
  // Errors: InvalidArgument for bad options.
  static StatusOr<PointCloudMap> Create(const PointCloudMapOptions& options);
  PointCloudMap(PointCloudMap&&) noexcept;
  PointCloudMap& operator=(PointCloudMap&&) noexcept;
  ~PointCloudMap();

  // Adds the frame's points moved by map_T_camera. Errors: InvalidArgument
  // for a frame whose buffers do not match its camera or a pose that is not
  // finite.
  Status AddFrame(const RgbdFrame& frame, const Rigid3d& map_T_camera);

  // One point per voxel, in voxel order.
  std::vector<ColoredPoint> Points() const;
  size_t voxel_count() const;
  // The current voxel edge (grows when the bound is hit).
  double voxel_size_m() const;
  int coarsenings() const;
  int frames_added() const;
  int64_t points_added() const;
  // Estimated bytes held (voxels times the per-voxel cost).
  size_t memory_bytes() const;

 private:
  struct Impl;
  explicit PointCloudMap(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

enum class PlyFormat {
  kBinaryLittleEndian,  // 15 bytes per point.
  kAscii,
};

// The points as a PLY file (Turk's polygon file format, vertices only:
// float x, y, z and uchar red, green, blue), ready to be written or served;
// `comment` lines go into the header (newlines in it are replaced).
std::string EncodePly(std::span<const ColoredPoint> points,
                      PlyFormat format = PlyFormat::kBinaryLittleEndian,
                      std::string_view comment = {});

}  // namespace rfs::slam

#endif  // RFS_SLAM_POINT_CLOUD_MAP_H_
