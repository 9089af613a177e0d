// The one description of the camera calibration's options (core/options.h):
// the ranges Validate() checks, and the names, units and docs. The header
// says why each default is what it is.

#include <string>

#include "slam/camera_calibration.h"

namespace rfs::slam {

const OptionSchema<ChessboardSpec>& ChessboardSpec::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<ChessboardSpec>();
    s->Add("inner_corners_x",
           RFS_OPTION_FIELD(inner_corners_x),
           {.min = 2,
            .max = 100,
            .doc = "Inner corners (where four squares meet) along a row."})
        .Add("inner_corners_y",
             RFS_OPTION_FIELD(inner_corners_y),
             {.min = 2,
              .max = 100,
              .doc = "Inner corners along a column (not as many as along a "
                     "row: a square board's orientation is ambiguous)."})
        .Add("square_size_m",
             RFS_OPTION_FIELD(square_size_m),
             {.unit = "m",
              .min = 0.001,
              .max = 10,
              .doc = "The printed squares' side."});
    return s;
  }();
  return *schema;
}

Status ChessboardSpec::Validate() const {
  RFS_RETURN_IF_ERROR(Schema().Validate(*this, "ChessboardSpec"));
  if (inner_corners_x == inner_corners_y) {
    // A square board's orientation is ambiguous: the corner order could
    // turn by 90 degrees between views.
    return InvalidArgumentError(
        "a board with as many inner corners along x as along y is ambiguous "
        "(use e.g. 9x6)",
        "ChessboardSpec");
  }
  return Status::Ok();
}

const OptionSchema<CameraCalibrationOptions>&
CameraCalibrationOptions::Schema() {
  static const auto* schema = [] {
    auto* s = new OptionSchema<CameraCalibrationOptions>();
    s->Include("board", RFS_OPTION_FIELD(board), ChessboardSpec::Schema())
        .Add("subpixel_half_window_px",
             RFS_OPTION_FIELD(subpixel_half_window_px),
             {.unit = "px",
              .min = 1,
              .max = 50,
              .doc = "Half size of the sub-pixel corner search window (11: "
                     "23x23 px); larger averages more gradient but may reach "
                     "the next corner of a small board image."})
        .Add("subpixel_max_iterations",
             RFS_OPTION_FIELD(subpixel_max_iterations),
             {.min = 1,
              .max = 1000,
              .doc = "Iteration limit of the corner refinement."})
        .Add("subpixel_epsilon_px",
             RFS_OPTION_FIELD(subpixel_epsilon_px),
             {.unit = "px",
              .min = 1e-6,
              .max = 1,
              .doc = "The refinement stops when a corner moves less than "
                     "this."})
        .Add("fix_k3",
             RFS_OPTION_FIELD(fix_k3),
             {.doc = "Drop the sixth-order radial term (few views fit it "
                     "poorly)."})
        .Add("fix_aspect_ratio",
             RFS_OPTION_FIELD(fix_aspect_ratio),
             {.doc = "Keep fx = fy."})
        .Add("zero_tangential",
             RFS_OPTION_FIELD(zero_tangential),
             {.doc = "Set the tangential distortion p1 = p2 = 0."})
        .Add("max_view_error_px",
             RFS_OPTION_FIELD(max_view_error_px),
             {.unit = "px",
              .min = 0.01,
              .max = 100,
              .doc = "A view whose RMS reprojection error exceeds this and "
                     "max_view_error_factor x the median is rejected and the "
                     "calibration repeated; lowering it keeps only the "
                     "cleanest views."})
        .Add("max_view_error_factor",
             RFS_OPTION_FIELD(max_view_error_factor),
             {.min = 1,
              .max = 100,
              .doc = "The rejection's multiple of the median view error."})
        .Add("min_views",
             RFS_OPTION_FIELD(min_views),
             {.min = 3,
              .max = 10000,
              .doc = "Fewer usable views is an error (Zhang's method needs "
                     "3)."});
    return s;
  }();
  return *schema;
}

Status CameraCalibrationOptions::Validate() const {
  RFS_RETURN_IF_ERROR(board.Validate());
  return Schema().Validate(*this, "CameraCalibrationOptions");
}

}  // namespace rfs::slam
