#include "slam/rgbd_frame.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace rfs::slam {
namespace {

// A footprint whose projected extent just misses a pixel centre because of
// rounding (or the parallax of a slightly different depth next door) would
// leave a one-pixel hole; this margin closes such hairline gaps without
// fattening edges visibly.
constexpr float kFootprintMarginPx = 0.05f;

cv::Mat CameraMatrix(const PinholeCamera& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

cv::Mat DistortionVector(const PinholeCamera& c) {
  const BrownConrady& d = c.distortion;
  return (cv::Mat_<double>(1, 5) << d.k1, d.k2, d.p1, d.p2, d.k3);
}

Status CheckRgb(const RgbImage& image, const PinholeCamera& camera) {
  if (image.width_px != camera.width_px ||
      image.height_px != camera.height_px) {
    return InvalidArgumentError(
        "the colour image is " + std::to_string(image.width_px) + "x" +
        std::to_string(image.height_px) + ", the RGB camera " +
        std::to_string(camera.width_px) + "x" +
        std::to_string(camera.height_px));
  }
  if (image.bgr.size() != static_cast<size_t>(image.width_px) *
                              static_cast<size_t>(image.height_px) * 3) {
    return InvalidArgumentError(
        "the colour image's buffer does not match its size");
  }
  return Status::Ok();
}

Status CheckDepth(const DepthImage& image, const PinholeCamera& camera) {
  if (image.width_px != camera.width_px ||
      image.height_px != camera.height_px) {
    return InvalidArgumentError(
        "the depth image is " + std::to_string(image.width_px) + "x" +
        std::to_string(image.height_px) + ", its camera " +
        std::to_string(camera.width_px) + "x" +
        std::to_string(camera.height_px));
  }
  if (image.units.size() != static_cast<size_t>(image.width_px) *
                                static_cast<size_t>(image.height_px)) {
    return InvalidArgumentError(
        "the depth image's buffer does not match its size");
  }
  if (!(image.scale_m_per_unit > 0) || !std::isfinite(image.scale_m_per_unit))
    return InvalidArgumentError("the depth scale must be positive");
  return Status::Ok();
}

}  // namespace

Status RgbdFrame::CheckSizes(std::string_view context) const {
  const int w = camera.width_px;
  const int h = camera.height_px;
  if (rgb.width_px != w || rgb.height_px != h ||
      rgb.bgr.size() != static_cast<size_t>(w) * h * 3 ||
      depth_m.size() != static_cast<size_t>(w) * h) {
    return InvalidArgumentError(
        "the frame's images do not match its camera's size",
        std::string(context));
  }
  return Status::Ok();
}

Status RgbdCalibration::Validate() const {
  Status s = rgb.Validate();
  if (!s.ok()) return s.WithContext("rgbd calibration: rgb");
  if (!depth_registered) {
    s = depth.Validate();
    if (!s.ok()) return s.WithContext("rgbd calibration: depth");
  }
  const Eigen::Vector3d& t = camera_T_depth.translation();
  if (!t.allFinite() || !camera_T_depth.rotation().coeffs().allFinite())
    return InvalidArgumentError("not finite",
                                "rgbd calibration: camera_T_depth");
  return Status::Ok();
}

struct RgbdRegistrar::Impl {
  RgbdCalibration calibration;
  RgbdRegistrationOptions options;
  PinholeCamera ideal;
  bool undistort_rgb = false;
  // RGB: fixed-point maps for bilinear remapping; float maps for depth's
  // nearest-neighbour remapping (the fixed-point form would floor).
  cv::Mat map_fixed, map_interp, map_x, map_y;
  // Unregistered depth: the rays through the corners of the depth pixels
  // ((W + 1) x (H + 1), corner (i, j) at pixel (i - 0.5, j - 0.5)), already
  // rotated into the RGB frame, and the depth camera's origin there.
  std::vector<Eigen::Vector3f> corner_rays;
  Eigen::Vector3f depth_origin = Eigen::Vector3f::Zero();

  void ForwardWarp(const DepthImage& depth, RgbdFrame& frame) const;
};

RgbdRegistrar::RgbdRegistrar(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
RgbdRegistrar::RgbdRegistrar(RgbdRegistrar&&) noexcept = default;
RgbdRegistrar& RgbdRegistrar::operator=(RgbdRegistrar&&) noexcept = default;
RgbdRegistrar::~RgbdRegistrar() = default;

const PinholeCamera& RgbdRegistrar::camera() const { return impl_->ideal; }

StatusOr<RgbdRegistrar> RgbdRegistrar::Create(
    const RgbdCalibration& calibration,
    const RgbdRegistrationOptions& options) {
  RFS_RETURN_IF_ERROR(calibration.Validate());
  RFS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->calibration = calibration;
  impl->options = options;
  impl->ideal = calibration.rgb;
  impl->ideal.distortion = {};
  impl->undistort_rgb = !calibration.rgb.distortion.IsZero();
  try {
    if (impl->undistort_rgb) {
      const cv::Mat k = CameraMatrix(calibration.rgb);
      const cv::Mat d = DistortionVector(calibration.rgb);
      const cv::Size size(calibration.rgb.width_px, calibration.rgb.height_px);
      cv::initUndistortRectifyMap(k,
                                  d,
                                  cv::Mat(),
                                  k,
                                  size,
                                  CV_16SC2,
                                  impl->map_fixed,
                                  impl->map_interp);
      if (calibration.depth_registered) {
        cv::initUndistortRectifyMap(
            k, d, cv::Mat(), k, size, CV_32FC1, impl->map_x, impl->map_y);
      }
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  if (!calibration.depth_registered) {
    const PinholeCamera& dc = calibration.depth;
    const Eigen::Matrix3f r =
        calibration.camera_T_depth.rotation().toRotationMatrix().cast<float>();
    impl->depth_origin = calibration.camera_T_depth.translation().cast<float>();
    const int w = dc.width_px + 1;
    const int h = dc.height_px + 1;
    impl->corner_rays.resize(static_cast<size_t>(w) * h);
    for (int j = 0; j < h; ++j) {
      for (int i = 0; i < w; ++i) {
        const Eigen::Vector3d ray = dc.Unproject({i - 0.5, j - 0.5});
        impl->corner_rays[static_cast<size_t>(j) * w + i] =
            r * ray.cast<float>();
      }
    }
  }
  return RgbdRegistrar(std::move(impl));
}

void RgbdRegistrar::Impl::ForwardWarp(const DepthImage& depth,
                                      RgbdFrame& frame) const {
  const int dw = depth.width_px;
  const int dh = depth.height_px;
  const int rw = ideal.width_px;
  const int rh = ideal.height_px;
  const float fx = static_cast<float>(ideal.fx);
  const float fy = static_cast<float>(ideal.fy);
  const float cx = static_cast<float>(ideal.cx);
  const float cy = static_cast<float>(ideal.cy);
  const float scale = static_cast<float>(depth.scale_m_per_unit);
  const float min_z = static_cast<float>(options.min_depth_m);
  const float max_z = static_cast<float>(options.max_depth_m);
  const int cw = dw + 1;
  for (int v = 0; v < dh; ++v) {
    for (int u = 0; u < dw; ++u) {
      const uint16_t raw = depth.units[static_cast<size_t>(v) * dw + u];
      if (raw == 0) continue;
      const float z = raw * scale;
      const Eigen::Vector3f a =
          corner_rays[static_cast<size_t>(v) * cw + u] * z + depth_origin;
      const Eigen::Vector3f b =
          corner_rays[static_cast<size_t>(v + 1) * cw + u + 1] * z +
          depth_origin;
      if (!(a.z() > 0) || !(b.z() > 0)) continue;
      const float out_z = 0.5f * (a.z() + b.z());
      if (out_z < min_z || out_z > max_z) continue;
      const float xa = fx * a.x() / a.z() + cx;
      const float ya = fy * a.y() / a.z() + cy;
      const float xb = fx * b.x() / b.z() + cx;
      const float yb = fy * b.y() / b.z() + cy;
      // The RGB pixel centres inside the footprint.
      const int x0 = std::max(
          0,
          static_cast<int>(std::ceil(std::min(xa, xb) - kFootprintMarginPx)));
      const int x1 = std::min(
          rw - 1,
          static_cast<int>(std::floor(std::max(xa, xb) + kFootprintMarginPx)));
      const int y0 = std::max(
          0,
          static_cast<int>(std::ceil(std::min(ya, yb) - kFootprintMarginPx)));
      const int y1 = std::min(
          rh - 1,
          static_cast<int>(std::floor(std::max(ya, yb) + kFootprintMarginPx)));
      for (int y = y0; y <= y1; ++y) {
        float* row = frame.depth_m.data() + static_cast<size_t>(y) * rw;
        for (int x = x0; x <= x1; ++x) {
          if (row[x] == 0 || out_z < row[x]) row[x] = out_z;
        }
      }
    }
  }
}

StatusOr<RgbdFrame> RgbdRegistrar::Register(Time t,
                                            const RgbImage& rgb,
                                            const DepthImage& depth) const {
  const Impl& m = *impl_;
  RFS_RETURN_IF_ERROR(CheckRgb(rgb, m.calibration.rgb));
  RFS_RETURN_IF_ERROR(CheckDepth(depth,
                                 m.calibration.depth_registered
                                     ? m.calibration.rgb
                                     : m.calibration.depth));
  RgbdFrame frame;
  frame.t = t;
  frame.camera = m.ideal;
  const int w = m.ideal.width_px;
  const int h = m.ideal.height_px;
  frame.depth_m.assign(static_cast<size_t>(w) * h, 0.0f);
  try {
    if (m.undistort_rgb) {
      frame.rgb.width_px = w;
      frame.rgb.height_px = h;
      frame.rgb.bgr.resize(static_cast<size_t>(w) * h * 3);
      const cv::Mat in(h, w, CV_8UC3, const_cast<uint8_t*>(rgb.bgr.data()));
      cv::Mat out(h, w, CV_8UC3, frame.rgb.bgr.data());
      cv::remap(in,
                out,
                m.map_fixed,
                m.map_interp,
                cv::INTER_LINEAR,
                cv::BORDER_CONSTANT,
                cv::Scalar(0, 0, 0));
    } else {
      frame.rgb = rgb;
    }
    const float scale = static_cast<float>(depth.scale_m_per_unit);
    const float min_z = static_cast<float>(m.options.min_depth_m);
    const float max_z = static_cast<float>(m.options.max_depth_m);
    auto convert = [&](const uint16_t* units) {
      for (size_t i = 0; i < frame.depth_m.size(); ++i) {
        const float z = units[i] * scale;
        frame.depth_m[i] = (units[i] != 0 && z >= min_z && z <= max_z) ? z : 0;
      }
    };
    if (m.calibration.depth_registered) {
      if (m.undistort_rgb) {
        const cv::Mat in(
            h, w, CV_16UC1, const_cast<uint16_t*>(depth.units.data()));
        cv::Mat out;
        cv::remap(in,
                  out,
                  m.map_x,
                  m.map_y,
                  cv::INTER_NEAREST,
                  cv::BORDER_CONSTANT,
                  cv::Scalar(0));
        convert(out.ptr<uint16_t>());
      } else {
        convert(depth.units.data());
      }
    } else {
      m.ForwardWarp(depth, frame);
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what());
  }
  frame.valid_depth_pixels = static_cast<int>(
      std::count_if(frame.depth_m.begin(), frame.depth_m.end(), [](float z) {
        return z > 0;
      }));
  return frame;
}

}  // namespace rfs::slam
