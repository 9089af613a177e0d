#include "slam/qr_pose.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "core/angle.h"
#include "sim/rgbd_renderer.h"
#include "sim/world.h"
#include "slam/qr_detection.h"

namespace rfs::slam {
namespace {

using Eigen::Vector2d;

const sim::World& Office() {
  static const sim::World* world = [] {
    auto w = sim::MakeWorld("office");
    EXPECT_TRUE(w.ok()) << w.status();
    return new sim::World(*w);
  }();
  return *world;
}

const sim::RgbdRenderer& OfficeRenderer() {
  static const sim::RgbdRenderer* renderer = [] {
    auto made = sim::RgbdRenderer::Create(Office(), sim::RgbdOptions{});
    EXPECT_TRUE(made.ok()) << made.status();
    return made->release();
  }();
  return *renderer;
}

RgbdGeometry GeometryOf(const sim::RgbdRenderer& r) {
  RgbdGeometry g;
  g.rgb = r.options().rgb;
  g.depth = r.options().depth;
  g.camera_T_depth = r.camera_T_depth();
  g.base_T_camera = r.base_T_camera();
  return g;
}

// The base pose whose camera sees the poster's centre from `distance_m`
// (camera to code centre), `angle_deg` off its normal, the camera turned
// `yaw_deg` away from looking straight at it.
Rigid2d ViewOf(const sim::Poster& poster,
               const sim::RgbdRenderer& r,
               double distance_m,
               double angle_deg,
               double yaw_deg) {
  const Vector2d c(poster.landmark.x_m, poster.landmark.y_m);
  const double a = poster.landmark.theta_rad + DegToRad(angle_deg);
  const Vector2d dir(std::cos(a), std::sin(a));
  const double lift = poster.center_height_m - r.options().camera_height_m;
  const double horizontal = std::sqrt(distance_m * distance_m - lift * lift);
  const Vector2d camera = c + horizontal * dir;
  const double yaw = std::atan2(-dir.y(), -dir.x()) + DegToRad(yaw_deg);
  return Rigid2d(camera - r.options().camera_forward_m *
                              Vector2d(std::cos(yaw), std::sin(yaw)),
                 yaw);
}

struct Trial {
  double distance_m;
  double angle_deg;
  double position_error_m;
  double heading_error_deg;
  double mahalanobis2;
};

// Robot pose from one sighting on simulator frames (Kinect-like depth noise
// and quantisation, unregistered depth 2.5 cm beside the RGB camera, JPEG-free
// RGB with sensor noise): within 5 cm and 2 degrees up to 2.5 m, from depth
// alone and fused with PnP; PnP alone is looser.
TEST(QrPoseTest, RobotPoseFromOneSightingOnSimulatorFrames) {
  const sim::RgbdRenderer& r = OfficeRenderer();
  const RgbdGeometry geometry = GeometryOf(r);
  std::vector<Trial> fused, depth_only, pnp_only;
  int views = 0;
  uint64_t seed = 100;
  for (const int poster_index : {7, 1, 4}) {
    const sim::Poster& poster =
        Office().posters[static_cast<size_t>(poster_index)];
    for (const double d : {0.9, 1.5, 2.0, 2.5}) {
      for (const double angle : {-40.0, -20.0, 0.0, 20.0, 40.0}) {
        for (const double yaw : {0.0, 12.0}) {
          const Rigid2d truth = ViewOf(poster, r, d, angle, yaw);
          bool in_view = false;
          for (const sim::PosterView& v : r.VisiblePosters(truth)) {
            in_view = in_view || v.poster_index == poster_index;
          }
          if (!in_view) continue;
          ++views;
          const RgbImage rgb = r.RenderRgb(truth, ++seed);
          const DepthImage depth = r.RenderDepth(truth, ++seed);
          auto detections = DetectQrCodes(rgb);
          ASSERT_TRUE(detections.ok()) << detections.status();
          const QrSighting* sighting = nullptr;
          for (const QrSighting& s : detections->sightings) {
            if (s.landmark && s.landmark->id == poster.landmark.id)
              sighting = &s;
          }
          ASSERT_NE(sighting, nullptr)
              << "poster " << poster_index << " at " << d << " m, " << angle
              << " deg: " << detections->Summary();
          auto run = [&](const DepthImage* depth_image,
                         std::optional<double> side,
                         std::vector<Trial>& out) {
            auto rel =
                EstimateQrRelativePose(*sighting, depth_image, geometry, side);
            ASSERT_TRUE(rel.ok()) << rel.status();
            auto abs = AbsoluteFromSighting(*sighting->landmark, *rel, Time());
            ASSERT_TRUE(abs.ok()) << abs.status();
            const Vector2d dp =
                abs->building_T_base.translation() - truth.translation();
            const double dth =
                NormalizeAngle(abs->building_T_base.theta() - truth.theta());
            const Eigen::Vector3d e(dp.x(), dp.y(), dth);
            out.push_back({d,
                           angle,
                           dp.norm(),
                           std::abs(RadToDeg(dth)),
                           e.dot(abs->covariance.inverse() * e)});
          };
          run(&depth, poster.code_side_m, fused);
          run(&depth, std::nullopt, depth_only);
          run(nullptr, poster.code_side_m, pnp_only);
        }
      }
    }
  }
  ASSERT_GT(views, 50);
  auto report = [](const char* name, const std::vector<Trial>& trials) {
    double max_p = 0, max_h = 0, mean_m2 = 0;
    for (const Trial& t : trials) {
      max_p = std::max(max_p, t.position_error_m);
      max_h = std::max(max_h, t.heading_error_deg);
      mean_m2 += t.mahalanobis2 / trials.size();
    }
    std::printf(
        "%-10s %zu views: max position error %.3f m, max heading error "
        "%.2f deg, mean squared Mahalanobis %.2f (3 dof)\n",
        name,
        trials.size(),
        max_p,
        max_h,
        mean_m2);
    return std::array<double, 3>{max_p, max_h, mean_m2};
  };
  const auto f = report("depth+pnp", fused);
  const auto dd = report("depth", depth_only);
  const auto p = report("pnp", pnp_only);
  EXPECT_LT(f[0], 0.05);
  EXPECT_LT(f[1], 2.0);
  EXPECT_LT(dd[0], 0.05);
  EXPECT_LT(dd[1], 2.0);
  // The covariance is not overconfident: the errors' mean squared
  // Mahalanobis distance stays near or below its 3 degrees of freedom.
  EXPECT_LT(f[2], 6.0);
  EXPECT_LT(dd[2], 6.0);
  EXPECT_LT(p[2], 6.0);
}

// Codes at the edge of legibility: poster i008 straight ahead to 30 degrees
// off, 6 to 7 m away (a 0.4 m code spans 34-39 px, 1.4-1.6 px per module):
// the upscaled pyramid level decodes views the native resolution misses.
TEST(QrPoseTest, ThePyramidReadsFarCodes) {
  const sim::RgbdRenderer& r = OfficeRenderer();
  const sim::Poster& poster = Office().posters[7];
  QrDetectionOptions native;
  native.upscale_factors.clear();
  int views = 0, flat = 0, pyramid = 0;
  uint64_t seed = 500;
  for (const double d : {6.0, 6.5, 7.0}) {
    for (const double angle : {-30.0, -15.0, 0.0, 15.0, 30.0}) {
      const Rigid2d pose = ViewOf(poster, r, d, angle, 0);
      const RgbImage rgb = r.RenderRgb(pose, ++seed);
      auto a = DetectQrCodes(rgb, native);
      auto b = DetectQrCodes(rgb);
      ASSERT_TRUE(a.ok() && b.ok());
      ++views;
      flat += a->sightings.empty() ? 0 : 1;
      pyramid += b->sightings.empty() ? 0 : 1;
      for (const QrSighting& s : b->sightings) {
        EXPECT_EQ(s.text, "i008 x40 y18 t-90");
      }
    }
  }
  std::printf(
      "6-7 m: %d views, %d decode at native resolution, %d with the "
      "pyramid\n",
      views,
      flat,
      pyramid);
  EXPECT_GE(pyramid, flat + 3);
  EXPECT_LT(flat, views);
}

// The covariance grows with distance and obliquity; the same inputs and seed
// give the same estimate; without depth and size there is none.
TEST(QrPoseTest, CovarianceGrowsWithDistanceAndObliquity) {
  const sim::RgbdRenderer& r = OfficeRenderer();
  const RgbdGeometry geometry = GeometryOf(r);
  const sim::Poster& poster = Office().posters[7];
  auto estimate = [&](double d, double angle) {
    const Rigid2d pose = ViewOf(poster, r, d, angle, 0);
    const RgbImage rgb = r.RenderRgb(pose, 7);
    const DepthImage depth = r.RenderDepth(pose, 8);
    auto found = DetectQrCodes(rgb);
    EXPECT_TRUE(found.ok() && found->sightings.size() == 1u);
    auto rel = EstimateQrRelativePose(
        found->sightings.at(0), &depth, geometry, poster.code_side_m);
    EXPECT_TRUE(rel.ok()) << rel.status();
    auto abs =
        AbsoluteFromSighting(*found->sightings[0].landmark, *rel, Time());
    EXPECT_TRUE(abs.ok());
    return std::pair{*rel, *abs};
  };
  auto sigma_xy = [](const Eigen::Matrix3d& c) {
    return std::sqrt(c.topLeftCorner<2, 2>().trace());
  };
  const auto near_front = estimate(1.0, 0);
  const auto far_front = estimate(2.5, 0);
  const auto far_oblique = estimate(2.5, 40);
  EXPECT_GT(sigma_xy(far_front.second.covariance),
            1.5 * sigma_xy(near_front.second.covariance));
  EXPECT_GT(sigma_xy(far_oblique.second.covariance),
            1.3 * sigma_xy(far_front.second.covariance));
  EXPECT_GT(far_oblique.first.covariance(2, 2),
            far_front.first.covariance(2, 2));
  EXPECT_NEAR(RadToDeg(far_oblique.first.obliquity_rad), 40, 3);
  EXPECT_NEAR(far_front.first.distance_m, 2.5, 0.03);
  EXPECT_TRUE(far_front.first.from_depth && far_front.first.from_pnp);
  EXPECT_TRUE(far_front.first.consistent);

  // Determinism (the RANSAC draws come from the seed).
  const auto again = estimate(2.5, 40);
  EXPECT_EQ(again.first.base_T_qr.x(), far_oblique.first.base_T_qr.x());
  EXPECT_EQ(again.first.plane_inliers, far_oblique.first.plane_inliers);

  QrSighting sighting;
  sighting.text = "i008 x40 y18 t-90";
  sighting.corners_px = {Vector2d(300, 200),
                         Vector2d(340, 200),
                         Vector2d(340, 240),
                         Vector2d(300, 240)};
  const Status none =
      EstimateQrRelativePose(sighting, nullptr, geometry, std::nullopt)
          .status();
  EXPECT_EQ(none.code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(none.message().find("no depth image and no printed size"),
            std::string::npos)
      << none;
  DepthImage small;
  small.width_px = 10;
  small.height_px = 10;
  small.units.assign(100, 0);
  EXPECT_EQ(
      EstimateQrRelativePose(sighting, &small, geometry, 0.4).status().code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateQrRelativePose(sighting, nullptr, geometry, -1.0)
                .status()
                .context(),
            "code_side_m");
}

}  // namespace
}  // namespace rfs::slam
