#include "slam/camera_calibration.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace rfs::slam {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

StatusOr<ChessboardSpec> ParseBoardSize(std::string_view text,
                                        double square_size_m) {
  const size_t x = text.find_first_of("xX");
  auto parse = [](std::string_view s, int& out) {
    if (s.empty() || s.size() > 3) return false;
    int v = 0;
    for (char c : s) {
      if (c < '0' || c > '9') return false;
      v = v * 10 + (c - '0');
    }
    out = v;
    return true;
  };
  ChessboardSpec spec;
  spec.square_size_m = square_size_m;
  if (x == std::string_view::npos ||
      !parse(text.substr(0, x), spec.inner_corners_x) ||
      !parse(text.substr(x + 1), spec.inner_corners_y)) {
    return InvalidArgumentError(
        "'" + std::string(text) +
            "' is not COLSxROWS of inner corners (such as 9x6)",
        "--board");
  }
  RFS_RETURN_IF_ERROR(spec.Validate());
  return spec;
}

std::string CameraCalibrationResult::Summary() const {
  const PinholeCamera& c = camera;
  const BrownConrady& d = c.distortion;
  char buffer[512];
  std::snprintf(buffer,
                sizeof(buffer),
                "camera %dx%d fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f "
                "p1 %.5f p2 %.5f k3 %.4f; %d/%zu views, rms %.3f px, mean "
                "view error %.3f px, %d round%s",
                c.width_px,
                c.height_px,
                c.fx,
                c.fy,
                c.cx,
                c.cy,
                d.k1,
                d.k2,
                d.p1,
                d.p2,
                d.k3,
                views_used,
                views.size(),
                rms_error_px,
                mean_view_error_px,
                rounds,
                rounds == 1 ? "" : "s");
  return buffer;
}

StatusOr<CameraCalibrationResult> CalibrateCamera(
    std::span<const RgbImage> images, const CameraCalibrationOptions& options) {
  RFS_RETURN_IF_ERROR(options.Validate());
  if (images.empty()) return InvalidArgumentError("no images", "calibration");
  const ChessboardSpec& board = options.board;
  const cv::Size pattern(board.inner_corners_x, board.inner_corners_y);
  std::vector<cv::Point3f> object;
  for (int j = 0; j < board.inner_corners_y; ++j) {
    for (int i = 0; i < board.inner_corners_x; ++i) {
      object.emplace_back(static_cast<float>(i * board.square_size_m),
                          static_cast<float>(j * board.square_size_m),
                          0.0f);
    }
  }
  CameraCalibrationResult result;
  std::vector<std::vector<cv::Point2f>> corners(images.size());
  cv::Size size;
  try {
    for (size_t k = 0; k < images.size(); ++k) {
      const RgbImage& image = images[k];
      CalibrationView view;
      view.index = static_cast<int>(k);
      view.width_px = image.width_px;
      view.height_px = image.height_px;
      if (image.width_px <= 0 || image.height_px <= 0 ||
          image.bgr.size() !=
              static_cast<size_t>(image.width_px) * image.height_px * 3) {
        return InvalidArgumentError(
            "the image's buffer does not match its size",
            "calibration image " + std::to_string(k));
      }
      if (size.width == 0) size = cv::Size(image.width_px, image.height_px);
      if (image.width_px != size.width || image.height_px != size.height) {
        view.rejection = "size " + std::to_string(image.width_px) + "x" +
                         std::to_string(image.height_px) +
                         " differs from the first image's " +
                         std::to_string(size.width) + "x" +
                         std::to_string(size.height);
        result.views.push_back(std::move(view));
        continue;
      }
      const cv::Mat bgr(image.height_px,
                        image.width_px,
                        CV_8UC3,
                        const_cast<uint8_t*>(image.bgr.data()));
      cv::Mat grey;
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      std::vector<cv::Point2f> found;
      view.corners_found = cv::findChessboardCorners(
          grey,
          pattern,
          found,
          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (!view.corners_found) {
        view.rejection = "the " + std::to_string(board.inner_corners_x) + "x" +
                         std::to_string(board.inner_corners_y) +
                         " board was not found";
        result.views.push_back(std::move(view));
        continue;
      }
      cv::cornerSubPix(
          grey,
          found,
          cv::Size(options.subpixel_half_window_px,
                   options.subpixel_half_window_px),
          cv::Size(-1, -1),
          cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT,
                           options.subpixel_max_iterations,
                           options.subpixel_epsilon_px));
      for (const cv::Point2f& p : found) view.corners_px.emplace_back(p.x, p.y);
      corners[k] = std::move(found);
      view.used = true;
      result.views.push_back(std::move(view));
    }

    int flags = 0;
    if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
    if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
    if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
    while (true) {
      std::vector<int> active;
      for (const CalibrationView& v : result.views)
        if (v.used) active.push_back(v.index);
      if (static_cast<int>(active.size()) < options.min_views) {
        int with_corners = 0;
        for (const CalibrationView& v : result.views)
          with_corners += v.corners_found ? 1 : 0;
        return InvalidArgumentError(std::to_string(active.size()) +
                                        " usable views (the board was "
                                        "found in " +
                                        std::to_string(with_corners) + " of " +
                                        std::to_string(images.size()) +
                                        " images), need " +
                                        std::to_string(options.min_views),
                                    "calibration");
      }
      std::vector<std::vector<cv::Point3f>> object_points(active.size(),
                                                          object);
      std::vector<std::vector<cv::Point2f>> image_points;
      for (int k : active) image_points.push_back(corners[k]);
      cv::Mat k_matrix = cv::Mat::eye(3, 3, CV_64F);
      cv::Mat distortion = cv::Mat::zeros(1, 5, CV_64F);
      std::vector<cv::Mat> rvecs, tvecs;
      result.rms_error_px = cv::calibrateCamera(object_points,
                                                image_points,
                                                size,
                                                k_matrix,
                                                distortion,
                                                rvecs,
                                                tvecs,
                                                flags);
      ++result.rounds;
      std::vector<double> errors;
      for (size_t a = 0; a < active.size(); ++a) {
        std::vector<cv::Point2f> projected;
        cv::projectPoints(
            object, rvecs[a], tvecs[a], k_matrix, distortion, projected);
        double sum_sq = 0;
        for (size_t p = 0; p < projected.size(); ++p) {
          const cv::Point2f d = projected[p] - image_points[a][p];
          sum_sq += d.x * d.x + d.y * d.y;
        }
        CalibrationView& view = result.views[active[a]];
        view.rms_error_px =
            std::sqrt(sum_sq / static_cast<double>(projected.size()));
        errors.push_back(view.rms_error_px);
        cv::Mat r;
        cv::Rodrigues(rvecs[a], r);
        Eigen::Matrix3d rotation;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) rotation(i, j) = r.at<double>(i, j);
        view.camera_T_board = Rigid3d(Eigen::Vector3d(tvecs[a].at<double>(0),
                                                      tvecs[a].at<double>(1),
                                                      tvecs[a].at<double>(2)),
                                      Eigen::Quaterniond(rotation));
      }
      const double limit =
          std::max(options.max_view_error_px,
                   options.max_view_error_factor * Median(errors));
      const auto worst = std::max_element(errors.begin(), errors.end());
      if (*worst > limit) {
        // One view at a time: a bad view distorts the others' errors too.
        CalibrationView& view = result.views[active[worst - errors.begin()]];
        view.used = false;
        char why[160];
        std::snprintf(why,
                      sizeof(why),
                      "reprojection error %.3f px above %.3f px (max of "
                      "%.2f px and %.1f x the median view)",
                      *worst,
                      limit,
                      options.max_view_error_px,
                      options.max_view_error_factor);
        view.rejection = why;
        continue;
      }
      PinholeCamera& c = result.camera;
      c.width_px = size.width;
      c.height_px = size.height;
      c.fx = k_matrix.at<double>(0, 0);
      c.fy = k_matrix.at<double>(1, 1);
      c.cx = k_matrix.at<double>(0, 2);
      c.cy = k_matrix.at<double>(1, 2);
      c.distortion = {distortion.at<double>(0),
                      distortion.at<double>(1),
                      distortion.at<double>(2),
                      distortion.at<double>(3),
                      distortion.at<double>(4)};
      result.views_used = static_cast<int>(active.size());
      double sum = 0;
      for (double e : errors) sum += e;
      result.mean_view_error_px = sum / static_cast<double>(errors.size());
      break;
    }
  } catch (const cv::Exception& e) {
    return InternalError(std::string("OpenCV: ") + e.what(), "calibration");
  }
  RFS_RETURN_IF_ERROR(
      result.camera.Validate().WithContext("calibration result"));
  return result;
}

}  // namespace rfs::slam
