#include "slam/camera_calibration.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "slam/internal/cv_image.h"

namespace rfs::slam {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The board's inner corners in the board frame, row by row.
std::vector<cv::Point3f> BoardCorners(const ChessboardSpec& board) {
  std::vector<cv::Point3f> object;
  for (int j = 0; j < board.inner_corners_y; ++j) {
    for (int i = 0; i < board.inner_corners_x; ++i) {
      object.emplace_back(static_cast<float>(i * board.square_size_m),
                          static_cast<float>(j * board.square_size_m),
                          0.0f);
    }
  }
  return object;
}

// Every image's view, and the refined corners of those the board was found
// in.
struct BoardDetections {
  std::vector<CalibrationView> views;
  std::vector<std::vector<cv::Point2f>> corners;  // Per image; empty if unused.
  cv::Size size;                                  // The first image's.
};

// Finds the board in one image of the calibration's size and refines its
// corners; `corners` is left empty when the view is not used.
CalibrationView DetectBoard(const RgbImage& image,
                            int index,
                            const cv::Size& size,
                            const CameraCalibrationOptions& options,
                            std::vector<cv::Point2f>& corners) {
  const ChessboardSpec& board = options.board;
  CalibrationView view;
  view.index = index;
  view.width_px = image.width_px;
  view.height_px = image.height_px;
  if (image.width_px != size.width || image.height_px != size.height) {
    view.rejection =
        "size " + std::to_string(image.width_px) + "x" +
        std::to_string(image.height_px) + " differs from the first image's " +
        std::to_string(size.width) + "x" + std::to_string(size.height);
    return view;
  }
  const cv::Mat grey = internal::GreyOf(image);
  std::vector<cv::Point2f> found;
  view.corners_found = cv::findChessboardCorners(
      grey,
      cv::Size(board.inner_corners_x, board.inner_corners_y),
      found,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!view.corners_found) {
    view.rejection = "the " + std::to_string(board.inner_corners_x) + "x" +
                     std::to_string(board.inner_corners_y) +
                     " board was not found";
    return view;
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
  corners = std::move(found);
  view.used = true;
  return view;
}

StatusOr<BoardDetections> DetectBoards(
    std::span<const RgbImage> images, const CameraCalibrationOptions& options) {
  BoardDetections detections;
  detections.corners.resize(images.size());
  for (size_t k = 0; k < images.size(); ++k) {
    const RgbImage& image = images[k];
    if (image.width_px <= 0 || image.height_px <= 0 ||
        image.bgr.size() !=
            static_cast<size_t>(image.width_px) * image.height_px * 3) {
      return InvalidArgumentError("the image's buffer does not match its size",
                                  "calibration image " + std::to_string(k));
    }
    if (detections.size.width == 0) {
      detections.size = cv::Size(image.width_px, image.height_px);
    }
    detections.views.push_back(DetectBoard(image,
                                           static_cast<int>(k),
                                           detections.size,
                                           options,
                                           detections.corners[k]));
  }
  return detections;
}

int CalibrationFlags(const CameraCalibrationOptions& options) {
  int flags = 0;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  return flags;
}

Status TooFewViewsError(const std::vector<CalibrationView>& views,
                        size_t usable,
                        size_t images,
                        int min_views) {
  int with_corners = 0;
  for (const CalibrationView& v : views)
    with_corners += v.corners_found ? 1 : 0;
  return InvalidArgumentError(std::to_string(usable) +
                                  " usable views (the board was "
                                  "found in " +
                                  std::to_string(with_corners) + " of " +
                                  std::to_string(images) + " images), need " +
                                  std::to_string(min_views),
                              "calibration");
}

// One calibration over the active views.
struct CalibrationRound {
  double rms_error_px = 0;  // OpenCV's, over every corner.
  cv::Mat k_matrix;
  cv::Mat distortion;
  std::vector<double> errors;  // Per active view, its RMS error.
};

// Stores an active view's RMS reprojection error and board pose in the
// round's calibration; returns the error.
double ScoreView(const std::vector<cv::Point3f>& object,
                 const std::vector<cv::Point2f>& image_points,
                 const cv::Mat& rvec,
                 const cv::Mat& tvec,
                 const CalibrationRound& round,
                 CalibrationView& view) {
  std::vector<cv::Point2f> projected;
  cv::projectPoints(
      object, rvec, tvec, round.k_matrix, round.distortion, projected);
  double sum_sq = 0;
  for (size_t p = 0; p < projected.size(); ++p) {
    const cv::Point2f d = projected[p] - image_points[p];
    sum_sq += d.x * d.x + d.y * d.y;
  }
  view.rms_error_px = std::sqrt(sum_sq / static_cast<double>(projected.size()));
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) rotation(i, j) = r.at<double>(i, j);
  view.camera_T_board =
      Rigid3d(Eigen::Vector3d(
                  tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)),
              Eigen::Quaterniond(rotation));
  return view.rms_error_px;
}

CalibrationRound CalibrateViews(const std::vector<cv::Point3f>& object,
                                const BoardDetections& detections,
                                const std::vector<int>& active,
                                int flags,
                                std::vector<CalibrationView>& views) {
  std::vector<std::vector<cv::Point3f>> object_points(active.size(), object);
  std::vector<std::vector<cv::Point2f>> image_points;
  for (int k : active) image_points.push_back(detections.corners[k]);
  CalibrationRound round;
  round.k_matrix = cv::Mat::eye(3, 3, CV_64F);
  round.distortion = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  round.rms_error_px = cv::calibrateCamera(object_points,
                                           image_points,
                                           detections.size,
                                           round.k_matrix,
                                           round.distortion,
                                           rvecs,
                                           tvecs,
                                           flags);
  for (size_t a = 0; a < active.size(); ++a) {
    round.errors.push_back(ScoreView(
        object, image_points[a], rvecs[a], tvecs[a], round, views[active[a]]));
  }
  return round;
}

// Drops the worst active view when its error is an outlier; returns whether
// it did. One view at a time: a bad view distorts the others' errors too.
bool RejectWorstView(const std::vector<double>& errors,
                     const std::vector<int>& active,
                     const CameraCalibrationOptions& options,
                     std::vector<CalibrationView>& views) {
  const double limit = std::max(options.max_view_error_px,
                                options.max_view_error_factor * Median(errors));
  const auto worst = std::max_element(errors.begin(), errors.end());
  if (*worst <= limit) return false;
  CalibrationView& view = views[active[worst - errors.begin()]];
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
  return true;
}

void StoreCamera(const CalibrationRound& round,
                 const cv::Size& size,
                 CameraCalibrationResult& result) {
  const cv::Mat& k_matrix = round.k_matrix;
  const cv::Mat& distortion = round.distortion;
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
  double sum = 0;
  for (double e : round.errors) sum += e;
  result.mean_view_error_px = sum / static_cast<double>(round.errors.size());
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
  const std::vector<cv::Point3f> object = BoardCorners(options.board);
  CameraCalibrationResult result;
  try {
    RFS_ASSIGN_OR_RETURN(BoardDetections detections,
                         DetectBoards(images, options));
    result.views = std::move(detections.views);
    const int flags = CalibrationFlags(options);
    while (true) {
      std::vector<int> active;
      for (const CalibrationView& v : result.views)
        if (v.used) active.push_back(v.index);
      if (static_cast<int>(active.size()) < options.min_views) {
        return TooFewViewsError(
            result.views, active.size(), images.size(), options.min_views);
      }
      const CalibrationRound round =
          CalibrateViews(object, detections, active, flags, result.views);
      result.rms_error_px = round.rms_error_px;
      ++result.rounds;
      if (RejectWorstView(round.errors, active, options, result.views)) {
        continue;
      }
      StoreCamera(round, detections.size, result);
      result.views_used = static_cast<int>(active.size());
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
