#include "sim/rgbd_renderer.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "core/angle.h"
#include "sim/internal/random.h"
#include "sim/internal/texture.h"

namespace rfs::sim {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;
using internal::HashUniform;
using internal::Texture;

constexpr double kMaxRayM = 100.0;
constexpr int kMaxTaps = 4;

// A level camera in the building: optical centre, optical axis (forward) and
// the image's right direction, both horizontal unit vectors.
struct LevelCamera {
  Vector2d c = Vector2d::Zero();
  double height_m = 0;
  Vector2d f = Vector2d::UnitX();
  Vector2d r = -Vector2d::UnitY();
};

struct Intrinsics {
  int width = 0;
  int height = 0;
  double fx = 1, fy = 1, cx = 0, cy = 0;
};

Intrinsics FromCamera(const PinholeCamera& c) {
  return {c.width_px, c.height_px, c.fx, c.fy, c.cx, c.cy};
}

// The ideal pinhole image that a distorted camera is resampled from, and for
// every distorted pixel where it looks in that image.
struct Undistortion {
  bool active = false;
  Intrinsics ideal;
  cv::Mat map_x;  // CV_32F, size of the distorted image.
  cv::Mat map_y;
};

Undistortion MakeUndistortion(const PinholeCamera& camera) {
  Undistortion u;
  if (camera.distortion.IsZero()) return u;
  const int w = camera.width_px;
  const int h = camera.height_px;
  auto ideal_normalized = [&](double px, double py) {
    return camera.Undistort(
        Vector2d((px - camera.cx) / camera.fx, (py - camera.cy) / camera.fy));
  };
  Vector2d lo = Vector2d::Constant(std::numeric_limits<double>::infinity());
  Vector2d hi = -lo;
  for (int x = 0; x < w; ++x) {
    for (const int y : {0, h - 1}) {
      const Vector2d n = ideal_normalized(x, y);
      lo = lo.cwiseMin(n);
      hi = hi.cwiseMax(n);
    }
  }
  for (int y = 0; y < h; ++y) {
    for (const int x : {0, w - 1}) {
      const Vector2d n = ideal_normalized(x, y);
      lo = lo.cwiseMin(n);
      hi = hi.cwiseMax(n);
    }
  }
  constexpr double kMarginPx = 2;
  u.ideal.fx = camera.fx;
  u.ideal.fy = camera.fy;
  u.ideal.cx = -lo.x() * camera.fx + kMarginPx;
  u.ideal.cy = -lo.y() * camera.fy + kMarginPx;
  u.ideal.width = std::min(3 * w,
                           static_cast<int>(std::ceil(
                               (hi.x() - lo.x()) * camera.fx + 2 * kMarginPx)) +
                               1);
  u.ideal.height =
      std::min(3 * h,
               static_cast<int>(
                   std::ceil((hi.y() - lo.y()) * camera.fy + 2 * kMarginPx)) +
                   1);
  u.map_x.create(h, w, CV_32F);
  u.map_y.create(h, w, CV_32F);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Vector2d n = ideal_normalized(x, y);
      u.map_x.at<float>(y, x) =
          static_cast<float>(n.x() * u.ideal.fx + u.ideal.cx);
      u.map_y.at<float>(y, x) =
          static_cast<float>(n.y() * u.ideal.fy + u.ideal.cy);
    }
  }
  u.active = true;
  return u;
}

// 2^20 standard normal numbers drawn once. Row r of a frame reads a
// contiguous run of them from an offset hashed from (seed, r): rows get
// independent-looking noise, any pixel order gives the same numbers, and the
// inner loops read memory in order.
const std::vector<float>& NormalTable() {
  static const std::vector<float> table = [] {
    internal::Rng rng(0x6e6f697365ULL);
    std::vector<float> t(size_t{1} << 20);
    for (float& v : t) v = static_cast<float>(rng.Normal());
    return t;
  }();
  return table;
}

class NoiseRows {
 public:
  explicit NoiseRows(uint64_t seed) : table_(NormalTable()), seed_(seed) {}
  // `length` standard normal numbers for row `row` (length <= 2^19).
  const float* Row(int row, int length) const {
    const uint64_t span = table_.size() - static_cast<size_t>(length) + 1;
    const uint64_t h =
        internal::Mix64(seed_ ^ internal::Mix64(static_cast<uint64_t>(row)));
    return table_.data() + h % span;
  }

 private:
  const std::vector<float>& table_;
  uint64_t seed_;
};

// Texture sampling. Coordinates are in level-0 texels, texel centres at
// integer + 0.5.
inline int Fold(int i, int n, bool wrap) {
  if (wrap) {
    if ((n & (n - 1)) == 0) return i & (n - 1);  // Powers of two: a mask.
    i %= n;
    return i < 0 ? i + n : i;
  }
  return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

inline void Bilinear(const Texture::Level& l,
                     bool wrap_u,
                     bool wrap_v,
                     float u,
                     float v,
                     float weight,
                     float* acc) {
  const float x = u - 0.5f;
  const float y = v - 0.5f;
  const float xf = std::floor(x);
  const float yf = std::floor(y);
  const float ax = x - xf;
  const float ay = y - yf;
  const int x0 = Fold(static_cast<int>(xf), l.width, wrap_u);
  const int x1 = Fold(static_cast<int>(xf) + 1, l.width, wrap_u);
  const int y0 = Fold(static_cast<int>(yf), l.height, wrap_v);
  const int y1 = Fold(static_cast<int>(yf) + 1, l.height, wrap_v);
  const uint8_t* r0 = l.bgrx.data() + static_cast<size_t>(y0) * l.width * 4;
  const uint8_t* r1 = l.bgrx.data() + static_cast<size_t>(y1) * l.width * 4;
  const float w00 = (1 - ax) * (1 - ay) * weight;
  const float w10 = ax * (1 - ay) * weight;
  const float w01 = (1 - ax) * ay * weight;
  const float w11 = ax * ay * weight;
  for (int c = 0; c < 4; ++c) {
    acc[c] += w00 * r0[x0 * 4 + c] + w10 * r0[x1 * 4 + c] +
              w01 * r1[x0 * 4 + c] + w11 * r1[x1 * 4 + c];
  }
}

// A floor or ceiling row's texture lookups: one level of detail for the whole
// row (its depth is constant), so the two mip levels and their scales are
// worked out once per row.
struct PlaneSampler {
  struct Tap {
    const Texture::Level* level = nullptr;
    float su = 1;  // Level texels per level-0 texel.
    float sv = 1;
    float weight = 0;
  };
  std::array<Tap, 2> taps;
  int count = 0;
  bool wrap_u = true;
  bool wrap_v = true;
};

// The mip levels a level of detail `lod` reads: `level` (floor(lod), within
// [0, last]) with weight 1 - frac and the next with frac; frac is 0 at or
// below level 0 and at the last level.
struct MipBlend {
  int level = 0;
  int last = 0;
  float frac = 0;
};

MipBlend BlendOf(const Texture& t, float lod) {
  MipBlend m;
  m.last = static_cast<int>(t.levels.size()) - 1;
  m.level = lod <= 0 ? 0 : std::min(static_cast<int>(lod), m.last);
  m.frac = (lod <= 0 || m.level >= m.last) ? 0.0f
                                           : lod - static_cast<float>(m.level);
  return m;
}

void PreparePlane(const Texture& t, float lod, PlaneSampler& out) {
  out.count = 0;
  out.wrap_u = t.wrap_u;
  out.wrap_v = t.wrap_v;
  const Texture::Level& base = t.levels[0];
  const MipBlend mip = BlendOf(t, lod);
  for (int j = 0; j < 2; ++j) {
    const float w = j == 0 ? 1 - mip.frac : mip.frac;
    if (w <= 0) continue;
    const Texture::Level& lv = t.levels[std::min(mip.level + j, mip.last)];
    out.taps[static_cast<size_t>(out.count++)] = {
        &lv,
        static_cast<float>(lv.width) / base.width,
        static_cast<float>(lv.height) / base.height,
        w};
  }
}

inline void SamplePlane(const PlaneSampler& s, float u0, float v0, float* acc) {
  for (int k = 0; k < s.count; ++k) {
    const PlaneSampler::Tap& tap = s.taps[static_cast<size_t>(k)];
    Bilinear(*tap.level,
             s.wrap_u,
             s.wrap_v,
             u0 * tap.su,
             v0 * tap.sv,
             tap.weight,
             acc);
  }
}

// A column's texture lookups with everything that depends on u alone worked
// out once: for each tap and mip level, the two texel columns, the weight
// between them and the level's row scale. Walls are vertical, so a column of
// pixels reads one column of texels.
struct ColumnTap {
  const Texture::Level* level = nullptr;
  int x0 = 0;  // Byte offsets of the two texel columns.
  int x1 = 0;
  float ax = 0;
  float weight = 0;
  float v_scale = 1;  // Level rows per level-0 row.
};
struct ColumnSampler {
  std::array<ColumnTap, 2 * kMaxTaps> taps;
  int count = 0;
  bool wrap_v = false;
};

void PrepareColumn(const Texture& t,
                   float u0,
                   float du,
                   int taps,
                   float lod,
                   ColumnSampler& out) {
  out.count = 0;
  out.wrap_v = t.wrap_v;
  const Texture::Level& base = t.levels[0];
  const MipBlend mip = BlendOf(t, lod);
  for (int k = 0; k < taps; ++k) {
    const float u = u0 + (k - 0.5f * (taps - 1)) * du;
    for (int j = 0; j < 2; ++j) {
      const float w = (j == 0 ? 1 - mip.frac : mip.frac) / taps;
      if (w <= 0) continue;
      const Texture::Level& lv = t.levels[std::min(mip.level + j, mip.last)];
      const float x = u * static_cast<float>(lv.width) / base.width - 0.5f;
      const float xf = std::floor(x);
      ColumnTap& tap = out.taps[static_cast<size_t>(out.count++)];
      tap.level = &lv;
      tap.x0 = 4 * Fold(static_cast<int>(xf), lv.width, t.wrap_u);
      tap.x1 = 4 * Fold(static_cast<int>(xf) + 1, lv.width, t.wrap_u);
      tap.ax = x - xf;
      tap.weight = w;
      tap.v_scale = static_cast<float>(lv.height) / base.height;
    }
  }
}

inline void SampleColumn(const ColumnSampler& s, float v0, float* acc) {
  for (int k = 0; k < s.count; ++k) {
    const ColumnTap& tap = s.taps[static_cast<size_t>(k)];
    const Texture::Level& lv = *tap.level;
    const float y = v0 * tap.v_scale - 0.5f;
    const float yf = std::floor(y);
    const float ay = y - yf;
    const int y0 = Fold(static_cast<int>(yf), lv.height, s.wrap_v);
    const int y1 = Fold(static_cast<int>(yf) + 1, lv.height, s.wrap_v);
    const uint8_t* r0 = lv.bgrx.data() + static_cast<size_t>(y0) * lv.width * 4;
    const uint8_t* r1 = lv.bgrx.data() + static_cast<size_t>(y1) * lv.width * 4;
    const float w00 = (1 - tap.ax) * (1 - ay) * tap.weight;
    const float w10 = tap.ax * (1 - ay) * tap.weight;
    const float w01 = (1 - tap.ax) * ay * tap.weight;
    const float w11 = tap.ax * ay * tap.weight;
    for (int c = 0; c < 4; ++c) {
      acc[c] += w00 * r0[tap.x0 + c] + w10 * r0[tap.x1 + c] +
                w01 * r1[tap.x0 + c] + w11 * r1[tap.x1 + c];
    }
  }
}

float Log2Clamped(double x) {
  return x <= 1.0 ? 0.0f : static_cast<float>(std::log2(x));
}

}  // namespace

Status DepthNoiseOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& why) {
    return InvalidArgumentError(why, "rgbd.depth_noise." + field);
  };
  if (!(min_range_m > 0 && min_range_m < max_range_m))
    return bad("min_range_m", "must be positive and below max_range_m");
  if (!(max_range_m <= 20)) return bad("max_range_m", "must be at most 20 m");
  if (!(baseline_m > 0 && baseline_m < 1))
    return bad("baseline_m", "must be within (0, 1) m");
  if (!(disparity_focal_px > 10 && disparity_focal_px < 10000))
    return bad("disparity_focal_px", "must be within (10, 10000) px");
  if (!(disparity_noise_px >= 0 && disparity_noise_px <= 5))
    return bad("disparity_noise_px", "must be within [0, 5] px");
  if (!(disparity_step_px >= 0 && disparity_step_px <= 2))
    return bad("disparity_step_px", "must be within [0, 2] px");
  if (!(grazing_start_deg >= 0 && grazing_start_deg < grazing_full_deg &&
        grazing_full_deg <= 90))
    return bad("grazing_start_deg",
               "need 0 <= grazing_start_deg < grazing_full_deg <= 90");
  if (!(edge_jump_fraction > 0 && edge_jump_fraction < 1))
    return bad("edge_jump_fraction", "must be within (0, 1)");
  if (edge_width_px < 0 || edge_width_px > 8)
    return bad("edge_width_px", "must be within [0, 8]");
  if (!(edge_dropout_probability >= 0 && edge_dropout_probability <= 1))
    return bad("edge_dropout_probability", "must be within [0, 1]");
  return Status::Ok();
}

Status RgbdOptions::Validate() const {
  for (const auto& [name, cam] :
       {std::pair<const char*, const PinholeCamera*>{"rgb", &rgb},
        {"depth", &depth}}) {
    RFS_RETURN_IF_ERROR(
        cam->Validate().WithContext(std::string("rgbd.") + name));
    if (cam->width_px < 8 || cam->height_px < 8 || cam->width_px > 4096 ||
        cam->height_px > 4096) {
      return InvalidArgumentError("image size must be within 8..4096 px",
                                  std::string("rgbd.") + name);
    }
    const double hfov = 2 * std::atan(cam->width_px / (2 * cam->fx));
    if (hfov > DegToRad(150.0))
      return InvalidArgumentError("horizontal field of view above 150 deg",
                                  std::string("rgbd.") + name + ".fx");
  }
  if (!depth_origin_in_camera_m.allFinite() ||
      depth_origin_in_camera_m.norm() > 0.5) {
    return InvalidArgumentError("must be finite and within 0.5 m",
                                "rgbd.depth_origin_in_camera_m");
  }
  if (!(camera_height_m > 0.1 && camera_height_m < 5))
    return InvalidArgumentError("must be within (0.1, 5) m",
                                "rgbd.camera_height_m");
  if (!(std::abs(camera_forward_m) < 2))
    return InvalidArgumentError("must be within (-2, 2) m",
                                "rgbd.camera_forward_m");
  RFS_RETURN_IF_ERROR(depth_noise.Validate());
  if (!(rgb_noise_std >= 0 && rgb_noise_std <= 50))
    return InvalidArgumentError("must be within [0, 50] levels",
                                "rgbd.rgb_noise_std");
  if (!(wall_texels_per_m >= 10 && wall_texels_per_m <= 400))
    return InvalidArgumentError("must be within [10, 400]",
                                "rgbd.wall_texels_per_m");
  if (poster_texels_per_module < 2 || poster_texels_per_module > 32)
    return InvalidArgumentError("must be within [2, 32]",
                                "rgbd.poster_texels_per_module");
  return Status::Ok();
}

PinholeCamera ScaleCamera(const PinholeCamera& camera,
                          int width_px,
                          int height_px) {
  PinholeCamera out = camera;
  const double sx = static_cast<double>(width_px) / camera.width_px;
  const double sy = static_cast<double>(height_px) / camera.height_px;
  out.width_px = width_px;
  out.height_px = height_px;
  out.fx = camera.fx * sx;
  out.fy = camera.fy * sy;
  // Pixel centres sit at integers: scale the image edge (-0.5), not pixel 0.
  out.cx = (camera.cx + 0.5) * sx - 0.5;
  out.cy = (camera.cy + 0.5) * sy - 0.5;
  return out;
}

struct RgbdRenderer::Impl {
  struct PosterRender {
    internal::PosterTexture tex;
    double top_m = 0;     // Sheet top above the floor.
    double bottom_m = 0;  // Sheet bottom.
    Vector2d center = Vector2d::Zero();
    Vector2d normal = Vector2d::Zero();
    Vector2d right = Vector2d::Zero();  // The reader's right, along the wall.
  };

  // What one image column sees of the walls.
  struct Column {
    int wall = -1;
    double s = 0;  // Depth (optical axis) of the wall hit.
    bool front = true;
    double along = 0;
    double cos_xy = 0;  // |n . h|: horizontal part of the incidence cosine.
    float tpm = 0;      // Texels per metre of the column's wall texture.
    ColumnSampler wall_sampler;
    float shade = 1;
    int poster = -1;
    ColumnSampler poster_sampler;
  };

  World world;
  RgbdOptions options;
  std::vector<Texture> wall_front;
  Texture back, floor, ceiling;
  std::vector<PosterRender> posters;
  std::vector<std::vector<int>> posters_on_wall;
  Undistortion rgb_undistortion;
  Undistortion depth_undistortion;
  Rigid3d base_T_camera;
  Rigid3d camera_T_depth;

  LevelCamera CameraAt(const Rigid2d& building_T_base,
                       const Vector3d& offset_in_camera) const {
    const Vector3d base_p = base_T_camera * offset_in_camera;
    LevelCamera cam;
    cam.c = building_T_base * Vector2d(base_p.x(), base_p.y());
    cam.height_m = base_p.z();
    const double th = building_T_base.theta();
    cam.f = Vector2d(std::cos(th), std::sin(th));
    cam.r = Vector2d(cam.f.y(), -cam.f.x());
    return cam;
  }

  void CastColumns(const LevelCamera& cam,
                   const Intrinsics& in,
                   bool with_textures,
                   std::vector<Column>& cols) const {
    cols.assign(static_cast<size_t>(in.width), Column{});
    for (int u = 0; u < in.width; ++u) {
      Column& col = cols[static_cast<size_t>(u)];
      const double xn = (u - in.cx) / in.fx;
      const Vector2d h = cam.f + xn * cam.r;
      const auto hit = CastRay(world, cam.c, h, kMaxRayM);
      if (!hit) continue;
      const Wall& wall = world.walls[static_cast<size_t>(hit->wall_index)];
      const Vector2d e = wall.b_m - wall.a_m;
      const double len = e.norm();
      const Vector2d dir = e / len;
      const Vector2d n_front(-dir.y(), dir.x());
      const Vector2d n = hit->front ? n_front : Vector2d(-n_front);
      col.wall = hit->wall_index;
      col.s = hit->s;
      col.front = hit->front;
      col.along = hit->along_m;
      col.cos_xy = std::abs(n.dot(h));
      if (!with_textures) continue;
      // How far along the wall one pixel column reaches:
      // dP/du = (s / fx) (r - (n.r / n.h) h).
      const double nh = n.dot(h);
      const double nr = n.dot(cam.r);
      const Vector2d dpdu =
          (col.s / in.fx) * (cam.r - (std::abs(nh) > 1e-6 ? nr / nh : 1e6) * h);
      const double fu_m = std::min(std::abs(dir.dot(dpdu)), 10.0);
      const double fv_m = col.s / in.fy;
      const double ratio = fu_m / std::max(fv_m, 1e-9);
      const int taps =
          std::clamp(static_cast<int>(std::ceil(ratio - 0.25)), 1, kMaxTaps);
      const Texture& tex =
          hit->front ? wall_front[static_cast<size_t>(hit->wall_index)] : back;
      col.tpm = static_cast<float>(tex.texels_per_m);
      // The front face is read with `a` on the right, the back with `a` on
      // the left, so text is never mirrored.
      PrepareColumn(
          tex,
          static_cast<float>((hit->front ? len - col.along : col.along) *
                             tex.texels_per_m),
          static_cast<float>(fu_m / taps * tex.texels_per_m),
          taps,
          Log2Clamped(std::max(fu_m / taps, fv_m) * tex.texels_per_m),
          col.wall_sampler);
      // Lambertian shading from a fixed light direction.
      const Vector2d light(0.6, 0.8);
      col.shade = static_cast<float>(0.8 + 0.2 * std::abs(n.dot(light)));
      for (const int pi :
           posters_on_wall[static_cast<size_t>(hit->wall_index)]) {
        const PosterRender& p = posters[static_cast<size_t>(pi)];
        if (world.posters[static_cast<size_t>(pi)].on_front != hit->front)
          continue;
        const Vector2d hit_p = wall.a_m + col.along * dir;
        const double x =
            (hit_p - p.center).dot(p.right) + 0.5 * p.tex.sheet.width_m;
        if (x < 0 || x > p.tex.sheet.width_m) continue;
        const double ptpm = p.tex.texture.texels_per_m;
        col.poster = pi;
        PrepareColumn(p.tex.texture,
                      static_cast<float>(x * ptpm),
                      static_cast<float>(fu_m / taps * ptpm),
                      taps,
                      Log2Clamped(std::max(fu_m / taps, fv_m) * ptpm),
                      col.poster_sampler);
        break;
      }
    }
  }

  // The ideal (undistorted) RGB image, no noise.
  cv::Mat RenderRgbIdeal(const LevelCamera& cam, const Intrinsics& in) const {
    std::vector<Column> cols;
    CastColumns(cam, in, /*with_textures=*/true, cols);
    cv::Mat img(in.height, in.width, CV_8UC3);
    const double H = world.wall_height_m;
    const double pz = cam.height_m;
    for (int v = 0; v < in.height; ++v) {
      uint8_t* out = img.ptr<uint8_t>(v);
      const double yn = (v - in.cy) / in.fy;
      // The floor or ceiling along this row: P(u) = base + u * step.
      const bool is_floor = yn > 0;
      double z = 1e4;
      if (yn > 1e-6) {
        z = pz / yn;
      } else if (yn < -1e-6) {
        z = (H - pz) / -yn;
      }
      const Texture& plane = is_floor ? floor : ceiling;
      const double ptpm = plane.texels_per_m;
      const Vector2d base = cam.c + z * cam.f - z * in.cx / in.fx * cam.r;
      const Vector2d step = z / in.fx * cam.r;
      const double foot_m =
          std::max(z / in.fx, z / (std::max(std::abs(yn), 1e-6) * in.fy));
      PlaneSampler plane_sampler;
      PreparePlane(plane, Log2Clamped(foot_m * ptpm), plane_sampler);
      const float plane_shade = is_floor ? 0.85f : 1.0f;
      for (int u = 0; u < in.width; ++u) {
        const Column& col = cols[static_cast<size_t>(u)];
        float acc[4] = {0, 0, 0, 0};
        float shade = plane_shade;
        const double height = pz - col.s * yn;
        if (col.wall >= 0 && height >= 0 && height <= H) {
          const PosterRender* p =
              col.poster >= 0 ? &posters[static_cast<size_t>(col.poster)]
                              : nullptr;
          if (p != nullptr && height >= p->bottom_m && height <= p->top_m) {
            const float tv = static_cast<float>((p->top_m - height) *
                                                p->tex.texture.texels_per_m);
            SampleColumn(col.poster_sampler, tv, acc);
          } else {
            const float tv = static_cast<float>((H - height) * col.tpm);
            SampleColumn(col.wall_sampler, tv, acc);
          }
          shade = col.shade * static_cast<float>(0.93 + 0.07 * height / H);
        } else {
          const Vector2d P = base + static_cast<double>(u) * step;
          SamplePlane(plane_sampler,
                      static_cast<float>(P.x() * ptpm),
                      static_cast<float>(-P.y() * ptpm),
                      acc);
        }
        for (int c = 0; c < 3; ++c) {
          out[u * 3 + c] = static_cast<uint8_t>(
              std::clamp(acc[c] * shade + 0.5f, 0.0f, 255.0f));
        }
      }
    }
    return img;
  }

  // Noise-free depth (z along the optical axis) and incidence cosine.
  void RenderDepthIdeal(const LevelCamera& cam,
                        const Intrinsics& in,
                        cv::Mat& z_out,
                        cv::Mat& cos_out) const {
    std::vector<Column> cols;
    CastColumns(cam, in, /*with_textures=*/false, cols);
    z_out.create(in.height, in.width, CV_32F);
    cos_out.create(in.height, in.width, CV_32F);
    const double H = world.wall_height_m;
    const double pz = cam.height_m;
    for (int v = 0; v < in.height; ++v) {
      float* zr = z_out.ptr<float>(v);
      float* cr = cos_out.ptr<float>(v);
      const double yn = (v - in.cy) / in.fy;
      double plane_z = 0;
      if (yn > 1e-9) {
        plane_z = pz / yn;
      } else if (yn < -1e-9) {
        plane_z = (H - pz) / -yn;
      }
      for (int u = 0; u < in.width; ++u) {
        const Column& col = cols[static_cast<size_t>(u)];
        const double xn = (u - in.cx) / in.fx;
        const double norm = std::sqrt(1 + xn * xn + yn * yn);
        const double height = pz - col.s * yn;
        if (col.wall >= 0 && height >= 0 && height <= H) {
          zr[u] = static_cast<float>(col.s);
          cr[u] = static_cast<float>(col.cos_xy / norm);
        } else if (plane_z > 0) {
          zr[u] = static_cast<float>(plane_z);
          cr[u] = static_cast<float>(std::abs(yn) / norm);
        } else {
          zr[u] = 0;
          cr[u] = 0;
        }
      }
    }
  }

  DepthImage DepthFrom(const cv::Mat& z,
                       const cv::Mat& cos_inc,
                       uint64_t seed) const {
    const DepthNoiseOptions& o = options.depth_noise;
    const int w = z.cols;
    const int h = z.rows;
    DepthImage out;
    out.width_px = w;
    out.height_px = h;
    out.scale_m_per_unit = 0.001;
    out.units.assign(static_cast<size_t>(w) * h, 0);
    // The nearest valid depth within edge_width_px along the row and the
    // column (a cross-shaped erosion, missing pixels counting as far).
    cv::Mat nearest;
    const bool edges = o.edge_width_px > 0 && o.edge_dropout_probability > 0;
    if (edges) {
      cv::Mat valid_z;
      cv::Mat missing = z <= 0;
      z.copyTo(valid_z);
      valid_z.setTo(1e9f, missing);
      const int k = 2 * o.edge_width_px + 1;
      cv::erode(valid_z,
                nearest,
                cv::getStructuringElement(cv::MORPH_CROSS, cv::Size(k, k)),
                cv::Point(-1, -1),
                1,
                cv::BORDER_REPLICATE);
    }
    const NoiseRows noise(internal::StreamSeed(seed, "disparity"));
    const uint64_t edge_seed = internal::StreamSeed(seed, "edge");
    const uint64_t graze_seed = internal::StreamSeed(seed, "grazing");
    const float cos_start =
        static_cast<float>(std::cos(DegToRad(o.grazing_start_deg)));
    const double start_rad = DegToRad(o.grazing_start_deg);
    const double span_rad = DegToRad(o.grazing_full_deg) - start_rad;
    const double fb = o.disparity_focal_px * o.baseline_m;
    const float keep = static_cast<float>(1 - o.edge_jump_fraction);
    const float zmin = static_cast<float>(o.min_range_m);
    const float zmax = static_cast<float>(o.max_range_m);
    const double step = o.disparity_step_px;
    for (int y = 0; y < h; ++y) {
      const float* zr = z.ptr<float>(y);
      const float* cr = cos_inc.ptr<float>(y);
      const float* nr = edges ? nearest.ptr<float>(y) : nullptr;
      const float* gauss = noise.Row(y, w);
      uint16_t* dst = out.units.data() + static_cast<size_t>(y) * w;
      for (int x = 0; x < w; ++x) {
        const float zt = zr[x];
        if (!(zt >= zmin && zt <= zmax)) continue;
        const size_t idx = static_cast<size_t>(y) * w + x;
        // Grazing incidence.
        if (cr[x] < cos_start) {
          const double angle =
              std::acos(std::clamp(static_cast<double>(cr[x]), 0.0, 1.0));
          if (HashUniform(graze_seed, idx) < (angle - start_rad) / span_rad)
            continue;
        }
        // Depth edges: a nearer neighbour shadows this pixel.
        if (edges && nr[x] < keep * zt &&
            HashUniform(edge_seed, idx) < o.edge_dropout_probability) {
          continue;
        }
        // Disparity noise and quantisation.
        double d = fb / zt + o.disparity_noise_px * gauss[x];
        if (step > 0) d = std::floor(d / step + 0.5) * step;
        if (d <= 0) continue;
        const double zm = fb / d;
        if (zm < o.min_range_m || zm > o.max_range_m) continue;
        dst[x] = static_cast<uint16_t>(
            std::min(65535.0, zm / out.scale_m_per_unit + 0.5));
      }
    }
    return out;
  }
};

RgbdRenderer::RgbdRenderer(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
RgbdRenderer::~RgbdRenderer() = default;

StatusOr<std::unique_ptr<RgbdRenderer>> RgbdRenderer::Create(
    const World& world, const RgbdOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  const Vector3d depth_origin = options.depth_origin_in_camera_m;
  const double depth_height = options.camera_height_m - depth_origin.y();
  for (const double h : {options.camera_height_m, depth_height}) {
    if (!(h > 0.05 && h < world.wall_height_m - 0.05)) {
      return InvalidArgumentError(
          "the cameras must sit between the floor and the ceiling (" +
              std::to_string(world.wall_height_m) + " m)",
          "rgbd.camera_height_m");
    }
  }
  auto impl = std::make_unique<Impl>();
  impl->world = world;
  impl->options = options;
  // Optical frame (x right, y down, z forward) in base (x forward, y left, z
  // up).
  Eigen::Matrix3d base_R_camera;
  base_R_camera << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  impl->base_T_camera =
      Rigid3d(Vector3d(options.camera_forward_m, 0, options.camera_height_m),
              Eigen::Quaterniond(base_R_camera));
  impl->camera_T_depth = Rigid3d(depth_origin, Eigen::Quaterniond::Identity());
  impl->posters_on_wall.assign(world.walls.size(), {});
  std::vector<std::vector<internal::Interval>> keep_clear(world.walls.size());
  for (size_t i = 0; i < world.posters.size(); ++i) {
    const Poster& p = world.posters[i];
    if (p.wall_index < 0 ||
        p.wall_index >= static_cast<int>(world.walls.size()))
      return InvalidArgumentError(
          "poster is not attached to a wall (use CompleteWorld)",
          "world.posters[" + std::to_string(i) + "]");
    RFS_ASSIGN_OR_RETURN(
        internal::PosterTexture tex,
        internal::MakePosterTexture(p, options.poster_texels_per_module));
    Impl::PosterRender r;
    r.center = Vector2d(p.landmark.x_m, p.landmark.y_m);
    r.normal = Vector2d(std::cos(p.landmark.theta_rad),
                        std::sin(p.landmark.theta_rad));
    r.right = Vector2d(-r.normal.y(), r.normal.x());
    r.top_m = p.center_height_m + tex.sheet.above_center_m;
    r.bottom_m = p.center_height_m - tex.sheet.below_center_m;
    if (p.on_front) {
      // Front texture u runs from the wall's b end.
      const Wall& w = world.walls[static_cast<size_t>(p.wall_index)];
      const double u = (w.b_m - w.a_m).norm() - p.along_m;
      keep_clear[static_cast<size_t>(p.wall_index)].push_back(
          {u - 0.5 * tex.sheet.width_m, u + 0.5 * tex.sheet.width_m});
    }
    r.tex = std::move(tex);
    impl->posters.push_back(std::move(r));
    impl->posters_on_wall[static_cast<size_t>(p.wall_index)].push_back(
        static_cast<int>(i));
  }
  impl->wall_front.reserve(world.walls.size());
  for (size_t i = 0; i < world.walls.size(); ++i) {
    const Wall& w = world.walls[i];
    impl->wall_front.push_back(internal::MakeWallTexture(
        w.look,
        (w.b_m - w.a_m).norm(),
        world.wall_height_m,
        options.wall_texels_per_m,
        keep_clear[i],
        internal::StreamSeed(world.texture_seed, "wall", i)));
  }
  impl->back = internal::MakeBackFaceTexture(
      world.wall_height_m, internal::StreamSeed(world.texture_seed, "back"));
  impl->floor = internal::MakeFloorTexture(
      internal::StreamSeed(world.texture_seed, "floor"));
  impl->ceiling = internal::MakeCeilingTexture(
      internal::StreamSeed(world.texture_seed, "ceiling"));
  try {
    impl->rgb_undistortion = MakeUndistortion(options.rgb);
    impl->depth_undistortion = MakeUndistortion(options.depth);
  } catch (const std::exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  return std::unique_ptr<RgbdRenderer>(new RgbdRenderer(std::move(impl)));
}

RgbImage RgbdRenderer::RenderRgb(const Rigid2d& building_T_base,
                                 uint64_t noise_seed) const {
  const Impl& m = *impl_;
  const LevelCamera cam = m.CameraAt(building_T_base, Vector3d::Zero());
  cv::Mat img;
  if (m.rgb_undistortion.active) {
    const cv::Mat ideal = m.RenderRgbIdeal(cam, m.rgb_undistortion.ideal);
    cv::remap(ideal,
              img,
              m.rgb_undistortion.map_x,
              m.rgb_undistortion.map_y,
              cv::INTER_LINEAR,
              cv::BORDER_CONSTANT,
              cv::Scalar(0, 0, 0));
  } else {
    img = m.RenderRgbIdeal(cam, FromCamera(m.options.rgb));
  }
  RgbImage out;
  out.width_px = img.cols;
  out.height_px = img.rows;
  out.bgr.resize(static_cast<size_t>(img.cols) * img.rows * 3);
  const NoiseRows noise(internal::StreamSeed(noise_seed, "rgb"));
  const float sigma = static_cast<float>(m.options.rgb_noise_std);
  const int n = img.cols * 3;
  for (int y = 0; y < img.rows; ++y) {
    const uint8_t* row = img.ptr<uint8_t>(y);
    uint8_t* dst = out.bgr.data() + static_cast<size_t>(y) * n;
    if (sigma <= 0) {
      std::copy(row, row + n, dst);
      continue;
    }
    const float* z = noise.Row(y, n);
    for (int x = 0; x < n; ++x) {
      const float v = row[x] + sigma * z[x] + 0.5f;
      dst[x] = static_cast<uint8_t>(v <= 0 ? 0.0f : (v >= 255 ? 255.0f : v));
    }
  }
  return out;
}

DepthImage RgbdRenderer::RenderDepth(const Rigid2d& building_T_base,
                                     uint64_t noise_seed) const {
  const Impl& m = *impl_;
  const LevelCamera cam =
      m.CameraAt(building_T_base, m.options.depth_origin_in_camera_m);
  cv::Mat z, c;
  if (m.depth_undistortion.active) {
    cv::Mat zi, ci;
    m.RenderDepthIdeal(cam, m.depth_undistortion.ideal, zi, ci);
    cv::remap(zi,
              z,
              m.depth_undistortion.map_x,
              m.depth_undistortion.map_y,
              cv::INTER_NEAREST,
              cv::BORDER_CONSTANT,
              cv::Scalar(0));
    cv::remap(ci,
              c,
              m.depth_undistortion.map_x,
              m.depth_undistortion.map_y,
              cv::INTER_NEAREST,
              cv::BORDER_CONSTANT,
              cv::Scalar(0));
  } else {
    m.RenderDepthIdeal(cam, FromCamera(m.options.depth), z, c);
  }
  return m.DepthFrom(z, c, noise_seed);
}

DepthImage RgbdRenderer::RenderDepthWith(const PinholeCamera& camera,
                                         const Rigid2d& building_T_base,
                                         uint64_t noise_seed) const {
  const Impl& m = *impl_;
  const LevelCamera cam =
      m.CameraAt(building_T_base, m.options.depth_origin_in_camera_m);
  cv::Mat z, c;
  m.RenderDepthIdeal(cam, FromCamera(camera), z, c);
  return m.DepthFrom(z, c, noise_seed);
}

double RgbdRenderer::TrueDepthM(const Rigid2d& building_T_base,
                                const Vector2d& normalized) const {
  const Impl& m = *impl_;
  const LevelCamera cam =
      m.CameraAt(building_T_base, m.options.depth_origin_in_camera_m);
  const double H = m.world.wall_height_m;
  const double yn = normalized.y();
  double z = 0;
  if (yn > 1e-12) {
    z = cam.height_m / yn;
  } else if (yn < -1e-12) {
    z = (H - cam.height_m) / -yn;
  }
  const auto hit =
      CastRay(m.world, cam.c, cam.f + normalized.x() * cam.r, kMaxRayM);
  if (hit) {
    const double height = cam.height_m - hit->s * yn;
    if (height >= 0 && height <= H) z = hit->s;
  }
  return z > kMaxRayM ? 0.0 : z;
}

std::vector<PosterView> RgbdRenderer::VisiblePosters(
    const Rigid2d& building_T_base) const {
  const Impl& m = *impl_;
  const LevelCamera cam = m.CameraAt(building_T_base, Vector3d::Zero());
  const PinholeCamera& rgb = m.options.rgb;
  std::vector<PosterView> out;
  for (size_t i = 0; i < m.posters.size(); ++i) {
    const Impl::PosterRender& p = m.posters[i];
    const Poster& poster = m.world.posters[i];
    const Vector2d to_cam = cam.c - p.center;
    if (to_cam.dot(p.normal) <= 0) continue;  // Behind the poster's wall.
    const double half = 0.5 * poster.code_side_m;
    const double hc = poster.center_height_m;
    const Vector3d centre(p.center.x(), p.center.y(), hc);
    const Vector3d right(p.right.x(), p.right.y(), 0);
    const Vector3d up = Vector3d::UnitZ();
    const std::array<Vector3d, 4> corners = {centre - half * right + half * up,
                                             centre + half * right + half * up,
                                             centre + half * right - half * up,
                                             centre - half * right - half * up};
    PosterView view;
    view.poster_index = static_cast<int>(i);
    bool ok = true;
    for (size_t k = 0; k < 4 && ok; ++k) {
      const Vector3d& P = corners[k];
      const Vector2d d = P.head<2>() - cam.c;
      const Vector3d in_camera(
          d.dot(cam.r), cam.height_m - P.z(), d.dot(cam.f));
      if (in_camera.z() < 0.05) {
        ok = false;
        break;
      }
      const auto px = rgb.Project(in_camera);
      if (!px || px->x() < 0 || px->y() < 0 || px->x() > rgb.width_px - 1 ||
          px->y() > rgb.height_px - 1) {
        ok = false;
        break;
      }
      view.corners_px[k] = *px;
    }
    if (!ok) continue;
    // Unoccluded: the first wall along the floor-plane ray to each corner and
    // to the centre is the poster's own.
    std::array<Vector2d, 5> targets = {corners[0].head<2>(),
                                       corners[1].head<2>(),
                                       corners[2].head<2>(),
                                       corners[3].head<2>(),
                                       p.center};
    for (const Vector2d& t : targets) {
      const auto hit = CastRay(m.world, cam.c, t - cam.c, 1.0 + 1e-6);
      if (hit && hit->s < 1.0 - 1e-4 && hit->wall_index != poster.wall_index) {
        ok = false;
        break;
      }
    }
    if (!ok) continue;
    const Vector3d cam3(cam.c.x(), cam.c.y(), cam.height_m);
    const Vector3d v = cam3 - centre;
    view.distance_m = v.norm();
    const Vector3d n3(p.normal.x(), p.normal.y(), 0);
    view.facing_angle_rad =
        std::acos(std::clamp(n3.dot(v) / v.norm(), -1.0, 1.0));
    out.push_back(view);
  }
  return out;
}

Rigid3d RgbdRenderer::base_T_camera() const { return impl_->base_T_camera; }
Rigid3d RgbdRenderer::camera_T_depth() const { return impl_->camera_T_depth; }
const RgbdOptions& RgbdRenderer::options() const { return impl_->options; }
const World& RgbdRenderer::world() const { return impl_->world; }

}  // namespace rfs::sim
