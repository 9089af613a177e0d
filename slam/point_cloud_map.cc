#include "slam/point_cloud_map.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <unordered_map>

namespace rfs::slam {
namespace {

// Voxel coordinates are packed 21 bits per axis, offset so that they are
// non-negative: +-2^20 voxels, 20 km at 2 cm.
constexpr int64_t kOffset = int64_t{1} << 20;
constexpr int64_t kMask = (int64_t{1} << 21) - 1;

struct Sums {
  double x = 0, y = 0, z = 0;
  uint64_t r = 0, g = 0, b = 0;
  uint32_t n = 0;
};

// What one voxel costs: the node (key, sums, next pointer, cached hash),
// allocator overhead and its bucket slot.
constexpr size_t kBytesPerVoxel = sizeof(uint64_t) + sizeof(Sums) + 32;

bool Pack(int64_t ix, int64_t iy, int64_t iz, uint64_t& key) {
  if (std::abs(ix) >= kOffset || std::abs(iy) >= kOffset ||
      std::abs(iz) >= kOffset)
    return false;
  key = (static_cast<uint64_t>(ix + kOffset) << 42) |
        (static_cast<uint64_t>(iy + kOffset) << 21) |
        static_cast<uint64_t>(iz + kOffset);
  return true;
}

void Unpack(uint64_t key, int64_t& ix, int64_t& iy, int64_t& iz) {
  ix = static_cast<int64_t>((key >> 42) & kMask) - kOffset;
  iy = static_cast<int64_t>((key >> 21) & kMask) - kOffset;
  iz = static_cast<int64_t>(key & kMask) - kOffset;
}

int64_t FloorDiv2(int64_t v) { return v >= 0 ? v / 2 : -((-v + 1) / 2); }

void AppendFloat(std::string& out, float v) {
  uint32_t bits = std::bit_cast<uint32_t>(v);
  if constexpr (std::endian::native == std::endian::big) {
    bits = ((bits & 0xff) << 24) | ((bits & 0xff00) << 8) |
           ((bits >> 8) & 0xff00) | (bits >> 24);
  }
  char bytes[4];
  std::memcpy(bytes, &bits, 4);
  out.append(bytes, 4);
}

}  // namespace

struct PointCloudMap::Impl {
  PointCloudMapOptions options;
  double voxel_m = 0;
  std::unordered_map<uint64_t, Sums> voxels;
  int coarsenings = 0;
  int frames = 0;
  int64_t points = 0;

  void Coarsen() {
    std::unordered_map<uint64_t, Sums> merged;
    merged.reserve(voxels.size() / 3 + 1);
    for (const auto& [key, s] : voxels) {
      int64_t ix, iy, iz;
      Unpack(key, ix, iy, iz);
      uint64_t parent = 0;
      Pack(FloorDiv2(ix), FloorDiv2(iy), FloorDiv2(iz), parent);
      Sums& m = merged[parent];
      m.x += s.x;
      m.y += s.y;
      m.z += s.z;
      m.r += s.r;
      m.g += s.g;
      m.b += s.b;
      m.n += s.n;
    }
    voxels = std::move(merged);
    voxel_m *= 2;
    ++coarsenings;
  }
};

PointCloudMap::PointCloudMap(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
PointCloudMap::PointCloudMap(PointCloudMap&&) noexcept = default;
PointCloudMap& PointCloudMap::operator=(PointCloudMap&&) noexcept = default;
PointCloudMap::~PointCloudMap() = default;

StatusOr<PointCloudMap> PointCloudMap::Create(
    const PointCloudMapOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->voxel_m = options.voxel_size_m;
  return PointCloudMap(std::move(impl));
}

Status PointCloudMap::AddFrame(const RgbdFrame& frame,
                               const Rigid3d& map_T_camera) {
  Impl& m = *impl_;
  const int w = frame.camera.width_px;
  const int h = frame.camera.height_px;
  RFS_RETURN_IF_ERROR(frame.CheckSizes("point cloud map"));
  if (!map_T_camera.translation().allFinite() ||
      !map_T_camera.rotation().coeffs().allFinite()) {
    return InvalidArgumentError("the pose is not finite", "point cloud map");
  }
  const Eigen::Matrix3d r = map_T_camera.rotation().toRotationMatrix();
  const Eigen::Vector3d t = map_T_camera.translation();
  const double inv = 1.0 / m.voxel_m;
  const int s = m.options.pixel_stride;
  const float max_z = static_cast<float>(m.options.max_depth_m);
  for (int y = 0; y < h; y += s) {
    for (int x = 0; x < w; x += s) {
      const float z = frame.depth_at(x, y);
      if (z <= 0 || z > max_z) continue;
      const Eigen::Vector3d p =
          r * frame.PointAt(static_cast<float>(x), static_cast<float>(y), z)
                  .cast<double>() +
          t;
      uint64_t key = 0;
      if (!Pack(static_cast<int64_t>(std::floor(p.x() * inv)),
                static_cast<int64_t>(std::floor(p.y() * inv)),
                static_cast<int64_t>(std::floor(p.z() * inv)),
                key))
        continue;
      const uint8_t* bgr = frame.rgb.at(x, y);
      Sums& v = m.voxels[key];
      v.x += p.x();
      v.y += p.y();
      v.z += p.z();
      v.b += bgr[0];
      v.g += bgr[1];
      v.r += bgr[2];
      ++v.n;
      ++m.points;
    }
  }
  ++m.frames;
  while (m.voxels.size() > m.options.max_voxels) m.Coarsen();
  return Status::Ok();
}

std::vector<ColoredPoint> PointCloudMap::Points() const {
  std::vector<uint64_t> keys;
  keys.reserve(impl_->voxels.size());
  for (const auto& [key, sums] : impl_->voxels) keys.push_back(key);
  std::sort(keys.begin(), keys.end());
  std::vector<ColoredPoint> out;
  out.reserve(keys.size());
  for (uint64_t key : keys) {
    const Sums& s = impl_->voxels.at(key);
    const double n = s.n;
    ColoredPoint p;
    p.position_m = Eigen::Vector3f(static_cast<float>(s.x / n),
                                   static_cast<float>(s.y / n),
                                   static_cast<float>(s.z / n));
    p.r = static_cast<uint8_t>(std::lround(static_cast<double>(s.r) / n));
    p.g = static_cast<uint8_t>(std::lround(static_cast<double>(s.g) / n));
    p.b = static_cast<uint8_t>(std::lround(static_cast<double>(s.b) / n));
    out.push_back(p);
  }
  return out;
}

size_t PointCloudMap::voxel_count() const { return impl_->voxels.size(); }
double PointCloudMap::voxel_size_m() const { return impl_->voxel_m; }
int PointCloudMap::coarsenings() const { return impl_->coarsenings; }
int PointCloudMap::frames_added() const { return impl_->frames; }
int64_t PointCloudMap::points_added() const { return impl_->points; }
size_t PointCloudMap::memory_bytes() const {
  return impl_->voxels.size() * kBytesPerVoxel +
         impl_->voxels.bucket_count() * sizeof(void*);
}

std::string EncodePly(std::span<const ColoredPoint> points,
                      PlyFormat format,
                      std::string_view comment) {
  std::string out = "ply\n";
  out += format == PlyFormat::kAscii ? "format ascii 1.0\n"
                                     : "format binary_little_endian 1.0\n";
  if (!comment.empty()) {
    std::string line(comment);
    std::replace(line.begin(), line.end(), '\n', ' ');
    std::replace(line.begin(), line.end(), '\r', ' ');
    out += "comment " + line + "\n";
  }
  out += "element vertex " + std::to_string(points.size()) + "\n";
  out +=
      "property float x\nproperty float y\nproperty float z\n"
      "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      "end_header\n";
  if (format == PlyFormat::kAscii) {
    char line[96];
    for (const ColoredPoint& p : points) {
      const int n = std::snprintf(line,
                                  sizeof(line),
                                  "%.9g %.9g %.9g %u %u %u\n",
                                  p.position_m.x(),
                                  p.position_m.y(),
                                  p.position_m.z(),
                                  p.r,
                                  p.g,
                                  p.b);
      out.append(line, static_cast<size_t>(n));
    }
  } else {
    out.reserve(out.size() + points.size() * 15);
    for (const ColoredPoint& p : points) {
      AppendFloat(out, p.position_m.x());
      AppendFloat(out, p.position_m.y());
      AppendFloat(out, p.position_m.z());
      out.push_back(static_cast<char>(p.r));
      out.push_back(static_cast<char>(p.g));
      out.push_back(static_cast<char>(p.b));
    }
  }
  return out;
}

}  // namespace rfs::slam
