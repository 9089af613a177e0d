#ifndef RFS_SLAM_CAMERA_CALIBRATION_H_
#define RFS_SLAM_CAMERA_CALIBRATION_H_

#include <Eigen/Core>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/camera.h"
#include "core/image.h"
#include "core/options.h"
#include "core/rigid.h"
#include "core/status.h"

namespace rfs::slam {

// A planar chessboard: its inner corners (where four squares meet) and the
// printed square size.
struct ChessboardSpec {
  int inner_corners_x = 9;  // Along a row.
  int inner_corners_y = 6;
  double square_size_m = 0.025;

  // The board's one description (camera_calibration_options.cc).
  static const OptionSchema<ChessboardSpec>& Schema();
  // InvalidArgument naming the field ("ChessboardSpec.square_size_m"): the
  // schema's ranges, then a board with as many corners along x as along y
  // (context "ChessboardSpec": its orientation would be ambiguous).
  Status Validate() const;
};

// Parses "9x6" (inner corners along x, then y). InvalidArgument otherwise.
StatusOr<ChessboardSpec> ParseBoardSize(std::string_view text,
                                        double square_size_m);

struct CameraCalibrationOptions {
  ChessboardSpec board;
  // Sub-pixel corner refinement (cv::cornerSubPix): the search window's
  // half size (11 gives 23x23 px, OpenCV's calibration sample), the
  // iteration limit and the stopping step. A larger window averages more
  // gradient but may reach the next corner on a small board image.
  int subpixel_half_window_px = 11;
  int subpixel_max_iterations = 30;
  double subpixel_epsilon_px = 0.001;
  // The model: OpenCV's 5-coefficient Brown-Conrady (k1, k2, p1, p2, k3).
  // fix_k3 drops the sixth-order term (13 views of a 640x480 lens fit it
  // poorly); fix_aspect_ratio keeps fx = fy; zero_tangential sets p1 = p2
  // = 0.
  bool fix_k3 = false;
  bool fix_aspect_ratio = false;
  bool zero_tangential = false;
  // Bad views (a blurred photo, a misdetected board) are rejected and the
  // calibration repeated without them: a view is rejected when its RMS
  // reprojection error exceeds both max_view_error_px and
  // max_view_error_factor times the median view error. A misdetected board
  // is off by several pixels; a sound view of a tilted board can reach 1-1.5
  // px (OpenCV's left02.jpg: 1.2 px while the median is 0.3). Lowering them
  // keeps only the cleanest views.
  double max_view_error_px = 2.0;
  double max_view_error_factor = 3.0;
  // Fewer usable views than this is an error (Zhang needs at least 3).
  int min_views = 3;

  // The options' one description, the board's under "board."
  // (camera_calibration_options.cc).
  static const OptionSchema<CameraCalibrationOptions>& Schema();
  // InvalidArgument naming the field: the board's, then
  // "CameraCalibrationOptions.min_views" and the like.
  Status Validate() const;
};

// One input image and what became of it.
struct CalibrationView {
  int index = 0;  // Into the input images.
  int width_px = 0;
  int height_px = 0;
  bool corners_found = false;
  bool used = false;      // In the final calibration.
  std::string rejection;  // Why it is not used (empty when used).
  // The refined corners, row by row as the board is seen.
  std::vector<Eigen::Vector2d> corners_px;
  // RMS reprojection error of this view's corners (in the calibration it
  // last took part in).
  double rms_error_px = 0;
  // The board's pose in the camera (board frame: x along a row, z into the
  // board), for used views.
  Rigid3d camera_T_board;
};

struct CameraCalibrationResult {
  PinholeCamera camera;
  std::vector<CalibrationView> views;
  int views_used = 0;
  // OpenCV's overall RMS over every used corner, and the mean of the used
  // views' RMS errors (what OpenCV's sample prints as the average).
  double rms_error_px = 0;
  double mean_view_error_px = 0;
  int rounds = 0;  // Calibrations run (1 + rejection rounds).

  // "camera 640x480 fx 536.1 fy 536.0 cx 342.4 cy 235.6 k1 -0.27 ...;
  // 13/13 views, rms 0.39 px, mean view error 0.38 px, 1 round".
  std::string Summary() const;
};

// Zhang's calibration ("A flexible new technique for camera calibration",
// PAMI 2000) as OpenCV implements it: chessboard corners
// (cv::findChessboardCorners with adaptive thresholding), refined to
// sub-pixel accuracy (cv::cornerSubPix), then cv::calibrateCamera for the
// intrinsics, distortion and the board poses, with per-view errors and the
// rejection of bad views. Views whose size differs from the first image's,
// or where the board is not found, are reported and left out. Errors:
// InvalidArgument for bad options, an empty or malformed image, or fewer
// than min_views usable views (naming how many had corners); Internal for
// an OpenCV exception.
StatusOr<CameraCalibrationResult> CalibrateCamera(
    std::span<const RgbImage> images, const CameraCalibrationOptions& options);

}  // namespace rfs::slam

#endif  // RFS_SLAM_CAMERA_CALIBRATION_H_
