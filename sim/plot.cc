#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace rfs::sim {

namespace {

// The image and its mapping from the building frame (x right, y up) to
// pixels.
struct Canvas {
  cv::Mat img;
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  double s = 1;  // Pixels per metre.
  int margin_px = 0;
  double fs = 1;  // Font scale.

  cv::Point Px(const Eigen::Vector2d& p) const {
    return cv::Point(
        static_cast<int>(std::lround((p.x() - lo.x()) * s + margin_px)),
        static_cast<int>(std::lround((hi.y() - p.y()) * s + margin_px)));
  }

  void Label(const std::string& text,
             const cv::Point& at,
             double scale,
             const cv::Scalar& colour) {
    cv::putText(
        img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
  }
};

// The canvas that holds the floor plan and every access point, old and new;
// InvalidArgument past 16000 px a side.
StatusOr<Canvas> MakeCanvas(const World& world,
                            const std::vector<AccessPoint>& access_points,
                            const PlotOptions& o) {
  if (!(o.pixels_per_m > 0) || o.margin_px < 0)
    return InvalidArgumentError(
        "pixels_per_m must be positive and margin_px >= 0", "plot");
  Canvas c;
  c.lo = world.min_m;
  c.hi = world.max_m;
  for (const AccessPoint& ap : world.access_points) {
    c.lo = c.lo.cwiseMin(ap.position_m.head<2>());
    c.hi = c.hi.cwiseMax(ap.position_m.head<2>());
  }
  for (const AccessPoint& ap : access_points) {
    c.lo = c.lo.cwiseMin(ap.position_m.head<2>());
    c.hi = c.hi.cwiseMax(ap.position_m.head<2>());
  }
  c.s = o.pixels_per_m;
  c.margin_px = o.margin_px;
  const double width = (c.hi.x() - c.lo.x()) * c.s + 2 * o.margin_px;
  const double height = (c.hi.y() - c.lo.y()) * c.s + 2 * o.margin_px + 40;
  if (width > 16000 || height > 16000)
    return InvalidArgumentError("the plan would exceed 16000 px a side",
                                "plot.pixels_per_m");
  c.img = cv::Mat(static_cast<int>(height),
                  static_cast<int>(width),
                  CV_8UC3,
                  cv::Scalar(255, 255, 255));
  c.fs = std::clamp(c.s / 40.0, 0.35, 1.0);
  return c;
}

void DrawPlan(Canvas& c, const World& world, const PlotOptions& o) {
  for (const Region& r : world.open_spaces) {
    cv::rectangle(c.img,
                  c.Px(Eigen::Vector2d(r.min_m.x(), r.max_m.y())),
                  c.Px(Eigen::Vector2d(r.max_m.x(), r.min_m.y())),
                  cv::Scalar(235, 245, 235),
                  cv::FILLED);
    if (o.labels)
      c.Label("open space: " + r.name,
              c.Px(r.min_m) + cv::Point(4, -6),
              c.fs * 0.6,
              cv::Scalar(90, 140, 90));
  }
  for (const Wall& w : world.walls) {
    const bool poor = w.look == WallLook::kFeaturePoor;
    cv::line(c.img,
             c.Px(w.a_m),
             c.Px(w.b_m),
             poor ? cv::Scalar(170, 170, 170) : cv::Scalar(30, 30, 30),
             std::max(2, static_cast<int>(c.s / 8)),
             cv::LINE_AA);
  }
}

// The route, coloured from blue (start) to red (end), with its start pose
// and its end.
void DrawRoute(Canvas& c, const std::vector<TruthSample>& route) {
  for (size_t i = 1; i < route.size(); ++i) {
    const double f = static_cast<double>(i) / route.size();
    cv::line(c.img,
             c.Px(route[i - 1].building_T_base.translation()),
             c.Px(route[i].building_T_base.translation()),
             cv::Scalar(255 * (1 - f), 60, 255 * f),
             2,
             cv::LINE_AA);
  }
  if (route.empty()) return;
  const Rigid2d& p0 = route.front().building_T_base;
  cv::circle(c.img,
             c.Px(p0.translation()),
             static_cast<int>(c.s * 0.4),
             cv::Scalar(200, 80, 0),
             2,
             cv::LINE_AA);
  cv::arrowedLine(
      c.img,
      c.Px(p0.translation()),
      c.Px(p0.translation() +
           1.2 * Eigen::Vector2d(std::cos(p0.theta()), std::sin(p0.theta()))),
      cv::Scalar(200, 80, 0),
      2,
      cv::LINE_AA,
      0,
      0.3);
  cv::circle(c.img,
             c.Px(route.back().building_T_base.translation()),
             static_cast<int>(c.s * 0.25),
             cv::Scalar(0, 0, 220),
             cv::FILLED,
             cv::LINE_AA);
}

void DrawPosters(Canvas& c, const World& world, const PlotOptions& o) {
  for (const Poster& p : world.posters) {
    const Eigen::Vector2d centre(p.landmark.x_m, p.landmark.y_m);
    const Eigen::Vector2d n(std::cos(p.landmark.theta_rad),
                            std::sin(p.landmark.theta_rad));
    const Eigen::Vector2d t(-n.y(), n.x());
    const double half = 0.5 * std::max(p.code_side_m, 0.4);
    cv::line(c.img,
             c.Px(centre - half * t),
             c.Px(centre + half * t),
             cv::Scalar(0, 140, 255),
             std::max(3, static_cast<int>(c.s / 5)));
    cv::arrowedLine(c.img,
                    c.Px(centre),
                    c.Px(centre + 1.0 * n),
                    cv::Scalar(0, 140, 255),
                    2,
                    cv::LINE_AA,
                    0,
                    0.35);
    if (o.labels)
      c.Label("QR" + std::to_string(p.landmark.id.value()),
              c.Px(centre + 1.3 * n) + cv::Point(-10, 4),
              c.fs * 0.55,
              cv::Scalar(0, 100, 200));
  }
}

void DrawTriangle(Canvas& c,
                  const Eigen::Vector2d& p,
                  const cv::Scalar& colour,
                  bool filled) {
  const cv::Point centre = c.Px(p);
  const int r = std::max(4, static_cast<int>(c.s * 0.35));
  std::vector<cv::Point> tri = {centre + cv::Point(0, -r),
                                centre + cv::Point(r, r * 2 / 3),
                                centre + cv::Point(-r, r * 2 / 3)};
  if (filled) {
    cv::fillConvexPoly(c.img, tri, colour, cv::LINE_AA);
  } else {
    cv::polylines(c.img, tri, true, colour, 2, cv::LINE_AA);
  }
}

// The world's access points that `access_points` lacks or moved, hollow,
// then `access_points`, filled and numbered.
void DrawAccessPoints(Canvas& c,
                      const World& world,
                      const std::vector<AccessPoint>& access_points,
                      const PlotOptions& o) {
  for (const AccessPoint& orig : world.access_points) {
    const auto it = std::find_if(
        access_points.begin(), access_points.end(), [&](const AccessPoint& a) {
          return a.bssid == orig.bssid;
        });
    if (it == access_points.end() ||
        (it->position_m - orig.position_m).norm() > 1e-6)
      DrawTriangle(
          c, orig.position_m.head<2>(), cv::Scalar(140, 0, 140), false);
  }
  for (size_t i = 0; i < access_points.size(); ++i) {
    DrawTriangle(c,
                 access_points[i].position_m.head<2>(),
                 cv::Scalar(160, 30, 160),
                 true);
    if (o.labels)
      c.Label("AP" + std::to_string(i + 1),
              c.Px(access_points[i].position_m.head<2>()) + cv::Point(8, -6),
              c.fs * 0.5,
              cv::Scalar(120, 20, 120));
  }
}

// The estimated trajectories, each with its legend line top left.
void DrawTracks(Canvas& c, const PlotOptions& o) {
  for (size_t k = 0; k < o.tracks.size(); ++k) {
    const PlotTrack& t = o.tracks[k];
    const cv::Scalar colour(t.rgb[2], t.rgb[1], t.rgb[0]);
    for (size_t i = 1; i < t.points_m.size(); ++i) {
      cv::line(c.img,
               c.Px(t.points_m[i - 1]),
               c.Px(t.points_m[i]),
               colour,
               2,
               cv::LINE_AA);
    }
    const cv::Point at(o.margin_px, 18 + 18 * static_cast<int>(k));
    cv::line(c.img, at + cv::Point(0, -4), at + cv::Point(24, -4), colour, 3);
    c.Label(t.label, at + cv::Point(30, 0), 0.45, cv::Scalar(0, 0, 0));
  }
}

// The legend and a 10 m scale bar, along the bottom.
void DrawLegend(Canvas& c, const World& world, const PlotOptions& o) {
  const int ly = c.img.rows - 22;
  cv::line(c.img,
           {o.margin_px, ly},
           {o.margin_px + static_cast<int>(10 * c.s), ly},
           cv::Scalar(0, 0, 0),
           3);
  c.Label("10 m", {o.margin_px, ly - 8}, 0.5, cv::Scalar(0, 0, 0));
  c.Label(world.name +
              ": walls (grey: feature-poor), QR posters (orange), APs "
              "(purple; hollow: "
              "changed), route blue -> red",
          {o.margin_px + static_cast<int>(10 * c.s) + 20, ly + 5},
          0.45,
          cv::Scalar(0, 0, 0));
}

}  // namespace

Status WritePlanPng(const World& world,
                    const std::vector<AccessPoint>& access_points,
                    const std::vector<TruthSample>& route,
                    const PlotOptions& o,
                    const std::filesystem::path& output) {
  RFS_ASSIGN_OR_RETURN(Canvas c, MakeCanvas(world, access_points, o));
  DrawPlan(c, world, o);
  DrawRoute(c, route);
  DrawPosters(c, world, o);
  DrawAccessPoints(c, world, access_points, o);
  DrawTracks(c, o);
  DrawLegend(c, world, o);
  try {
    if (!cv::imwrite(output.string(), c.img, {cv::IMWRITE_PNG_COMPRESSION, 6}))
      return IoError("cannot write the plan", output.string());
  } catch (const std::exception& e) {
    return IoError(std::string("OpenCV: ") + e.what(), output.string());
  }
  return Status::Ok();
}

}  // namespace rfs::sim
