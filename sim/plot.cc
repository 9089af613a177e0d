#include "sim/plot.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace rfs::sim {

Status WritePlanPng(const World& world,
                    const std::vector<AccessPoint>& access_points,
                    const std::vector<TruthSample>& route,
                    const PlotOptions& o,
                    const std::filesystem::path& output) {
  if (!(o.pixels_per_m > 0) || o.margin_px < 0)
    return InvalidArgumentError(
        "pixels_per_m must be positive and margin_px >= 0", "plot");
  Eigen::Vector2d lo = world.min_m;
  Eigen::Vector2d hi = world.max_m;
  for (const AccessPoint& ap : world.access_points) {
    lo = lo.cwiseMin(ap.position_m.head<2>());
    hi = hi.cwiseMax(ap.position_m.head<2>());
  }
  for (const AccessPoint& ap : access_points) {
    lo = lo.cwiseMin(ap.position_m.head<2>());
    hi = hi.cwiseMax(ap.position_m.head<2>());
  }
  const double s = o.pixels_per_m;
  const double width = (hi.x() - lo.x()) * s + 2 * o.margin_px;
  const double height = (hi.y() - lo.y()) * s + 2 * o.margin_px + 40;
  if (width > 16000 || height > 16000)
    return InvalidArgumentError("the plan would exceed 16000 px a side",
                                "plot.pixels_per_m");
  cv::Mat img(static_cast<int>(height),
              static_cast<int>(width),
              CV_8UC3,
              cv::Scalar(255, 255, 255));
  // Building frame to pixels: x right, y up.
  auto px = [&](const Eigen::Vector2d& p) {
    return cv::Point(
        static_cast<int>(std::lround((p.x() - lo.x()) * s + o.margin_px)),
        static_cast<int>(std::lround((hi.y() - p.y()) * s + o.margin_px)));
  };
  const double fs = std::clamp(s / 40.0, 0.35, 1.0);  // Font scale.
  for (const Region& r : world.open_spaces) {
    cv::rectangle(img,
                  px(Eigen::Vector2d(r.min_m.x(), r.max_m.y())),
                  px(Eigen::Vector2d(r.max_m.x(), r.min_m.y())),
                  cv::Scalar(235, 245, 235),
                  cv::FILLED);
    if (o.labels)
      cv::putText(img,
                  "open space: " + r.name,
                  px(r.min_m) + cv::Point(4, -6),
                  cv::FONT_HERSHEY_SIMPLEX,
                  fs * 0.6,
                  cv::Scalar(90, 140, 90),
                  1,
                  cv::LINE_AA);
  }
  for (const Wall& w : world.walls) {
    const bool poor = w.look == WallLook::kFeaturePoor;
    cv::line(img,
             px(w.a_m),
             px(w.b_m),
             poor ? cv::Scalar(170, 170, 170) : cv::Scalar(30, 30, 30),
             std::max(2, static_cast<int>(s / 8)),
             cv::LINE_AA);
  }
  // Route, coloured from blue (start) to red (end).
  for (size_t i = 1; i < route.size(); ++i) {
    const double f = static_cast<double>(i) / route.size();
    cv::line(img,
             px(route[i - 1].building_T_base.translation()),
             px(route[i].building_T_base.translation()),
             cv::Scalar(255 * (1 - f), 60, 255 * f),
             2,
             cv::LINE_AA);
  }
  if (!route.empty()) {
    const Rigid2d& p0 = route.front().building_T_base;
    cv::circle(img,
               px(p0.translation()),
               static_cast<int>(s * 0.4),
               cv::Scalar(200, 80, 0),
               2,
               cv::LINE_AA);
    cv::arrowedLine(
        img,
        px(p0.translation()),
        px(p0.translation() +
           1.2 * Eigen::Vector2d(std::cos(p0.theta()), std::sin(p0.theta()))),
        cv::Scalar(200, 80, 0),
        2,
        cv::LINE_AA,
        0,
        0.3);
    cv::circle(img,
               px(route.back().building_T_base.translation()),
               static_cast<int>(s * 0.25),
               cv::Scalar(0, 0, 220),
               cv::FILLED,
               cv::LINE_AA);
  }
  for (const Poster& p : world.posters) {
    const Eigen::Vector2d c(p.landmark.x_m, p.landmark.y_m);
    const Eigen::Vector2d n(std::cos(p.landmark.theta_rad),
                            std::sin(p.landmark.theta_rad));
    const Eigen::Vector2d t(-n.y(), n.x());
    const double half = 0.5 * std::max(p.code_side_m, 0.4);
    cv::line(img,
             px(c - half * t),
             px(c + half * t),
             cv::Scalar(0, 140, 255),
             std::max(3, static_cast<int>(s / 5)));
    cv::arrowedLine(img,
                    px(c),
                    px(c + 1.0 * n),
                    cv::Scalar(0, 140, 255),
                    2,
                    cv::LINE_AA,
                    0,
                    0.35);
    if (o.labels)
      cv::putText(img,
                  "QR" + std::to_string(p.landmark.id.value()),
                  px(c + 1.3 * n) + cv::Point(-10, 4),
                  cv::FONT_HERSHEY_SIMPLEX,
                  fs * 0.55,
                  cv::Scalar(0, 100, 200),
                  1,
                  cv::LINE_AA);
  }
  auto triangle =
      [&](const Eigen::Vector2d& p, const cv::Scalar& colour, bool filled) {
        const cv::Point c = px(p);
        const int r = std::max(4, static_cast<int>(s * 0.35));
        std::vector<cv::Point> tri = {c + cv::Point(0, -r),
                                      c + cv::Point(r, r * 2 / 3),
                                      c + cv::Point(-r, r * 2 / 3)};
        if (filled) {
          cv::fillConvexPoly(img, tri, colour, cv::LINE_AA);
        } else {
          cv::polylines(img, tri, true, colour, 2, cv::LINE_AA);
        }
      };
  for (const AccessPoint& orig : world.access_points) {
    const auto it = std::find_if(
        access_points.begin(), access_points.end(), [&](const AccessPoint& a) {
          return a.bssid == orig.bssid;
        });
    if (it == access_points.end() ||
        (it->position_m - orig.position_m).norm() > 1e-6)
      triangle(orig.position_m.head<2>(), cv::Scalar(140, 0, 140), false);
  }
  for (size_t i = 0; i < access_points.size(); ++i) {
    triangle(
        access_points[i].position_m.head<2>(), cv::Scalar(160, 30, 160), true);
    if (o.labels)
      cv::putText(img,
                  "AP" + std::to_string(i + 1),
                  px(access_points[i].position_m.head<2>()) + cv::Point(8, -6),
                  cv::FONT_HERSHEY_SIMPLEX,
                  fs * 0.5,
                  cv::Scalar(120, 20, 120),
                  1,
                  cv::LINE_AA);
  }
  for (size_t k = 0; k < o.tracks.size(); ++k) {
    const PlotTrack& t = o.tracks[k];
    const cv::Scalar colour(t.rgb[2], t.rgb[1], t.rgb[0]);
    for (size_t i = 1; i < t.points_m.size(); ++i) {
      cv::line(img,
               px(t.points_m[i - 1]),
               px(t.points_m[i]),
               colour,
               2,
               cv::LINE_AA);
    }
    const cv::Point at(o.margin_px, 18 + 18 * static_cast<int>(k));
    cv::line(img, at + cv::Point(0, -4), at + cv::Point(24, -4), colour, 3);
    cv::putText(img,
                t.label,
                at + cv::Point(30, 0),
                cv::FONT_HERSHEY_SIMPLEX,
                0.45,
                cv::Scalar(0, 0, 0),
                1,
                cv::LINE_AA);
  }
  // Legend and a 10 m scale bar.
  const int ly = img.rows - 22;
  cv::line(img,
           {o.margin_px, ly},
           {o.margin_px + static_cast<int>(10 * s), ly},
           cv::Scalar(0, 0, 0),
           3);
  cv::putText(img,
              "10 m",
              {o.margin_px, ly - 8},
              cv::FONT_HERSHEY_SIMPLEX,
              0.5,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
  cv::putText(img,
              world.name +
                  ": walls (grey: feature-poor), QR posters (orange), APs "
                  "(purple; hollow: "
                  "changed), route blue -> red",
              {o.margin_px + static_cast<int>(10 * s) + 20, ly + 5},
              cv::FONT_HERSHEY_SIMPLEX,
              0.45,
              cv::Scalar(0, 0, 0),
              1,
              cv::LINE_AA);
  try {
    if (!cv::imwrite(output.string(), img, {cv::IMWRITE_PNG_COMPRESSION, 6}))
      return IoError("cannot write the plan", output.string());
  } catch (const std::exception& e) {
    return IoError(std::string("OpenCV: ") + e.what(), output.string());
  }
  return Status::Ok();
}

}  // namespace rfs::sim
