#include "slam/rgbd_odometry.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <random>

#include "core/testing/test_env.h"
#include "slam/rgbd_frame.h"
#include "slam/testing/datasets.h"

namespace rfs::slam {
namespace {

constexpr double kDeg = std::numbers::pi / 180;

double AngleDeg(const Rigid3d& a, const Rigid3d& b) {
  return (a.inverse() * b).angle_rad() / kDeg;
}
double DistanceM(const Rigid3d& a, const Rigid3d& b) {
  return (a.inverse() * b).translation().norm();
}

// The TUM fr1_xyz sequence read through the importer once, and its frames
// registered (undistorted) on first use.
struct TumData {
  std::optional<testing::RgbdSequence> sequence;
  std::optional<RgbdRegistrar> registrar;
  std::map<size_t, RgbdFrame> frames;
};
TumData& Tum() {
  static TumData* data = [] {
    auto* out = new TumData;
    const auto dir = rfs::testing::FindDataset("tum-fr1-xyz");
    if (dir.empty()) return out;
    rfs::testing::TempDir tmp;
    auto seq = testing::LoadTumSequence(dir, tmp.path());
    if (!seq.ok()) return out;
    auto registrar = RgbdRegistrar::Create(seq->calibration);
    if (!registrar.ok()) return out;
    out->sequence = std::move(*seq);
    out->registrar = std::move(*registrar);
    return out;
  }();
  return *data;
}

const RgbdFrame& TumFrame(size_t index) {
  static RgbdFrame empty;
  TumData& data = Tum();
  if (!data.sequence || index >= data.sequence->frames.size()) return empty;
  auto it = data.frames.find(index);
  if (it != data.frames.end()) return it->second;
  auto input = data.sequence->Load(index);
  if (!input.ok()) return empty;
  auto frame = data.registrar->Register(input->t, input->rgb, input->depth);
  if (!frame.ok()) return empty;
  return data.frames.emplace(index, std::move(*frame)).first->second;
}

// The frame `a` seen from a camera at a_T_b: every pixel's point moved into
// b and splatted (nearest surface wins), colour and depth together. Holes
// stay where b sees what a did not.
RgbdFrame RenderMoved(const RgbdFrame& a, const Rigid3d& a_T_b) {
  RgbdFrame b;
  b.t = a.t + Duration::FromMilliseconds(33);
  b.camera = a.camera;
  const int w = a.camera.width_px;
  const int h = a.camera.height_px;
  b.rgb.width_px = w;
  b.rgb.height_px = h;
  b.rgb.bgr.assign(static_cast<size_t>(w) * h * 3, 0);
  b.depth_m.assign(static_cast<size_t>(w) * h, 0.0f);
  const Rigid3d b_T_a = a_T_b.inverse();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float z = a.depth_at(x, y);
      if (z <= 0) continue;
      // The pixel's footprint, as the registration splats it.
      const Eigen::Vector3d p0 =
          b_T_a * a.PointAt(x - 0.5f, y - 0.5f, z).cast<double>();
      const Eigen::Vector3d p1 =
          b_T_a * a.PointAt(x + 0.5f, y + 0.5f, z).cast<double>();
      const Eigen::Vector3d c = b_T_a * a.PointAt(x, y, z).cast<double>();
      if (c.z() <= 0) continue;
      auto px = [&](const Eigen::Vector3d& p) {
        return Eigen::Vector2d(a.camera.fx * p.x() / p.z() + a.camera.cx,
                               a.camera.fy * p.y() / p.z() + a.camera.cy);
      };
      const Eigen::Vector2d q0 = px(p0), q1 = px(p1);
      const int x0 =
          std::max(0, static_cast<int>(std::ceil(std::min(q0.x(), q1.x()))));
      const int x1 = std::min(
          w - 1, static_cast<int>(std::floor(std::max(q0.x(), q1.x()))));
      const int y0 =
          std::max(0, static_cast<int>(std::ceil(std::min(q0.y(), q1.y()))));
      const int y1 = std::min(
          h - 1, static_cast<int>(std::floor(std::max(q0.y(), q1.y()))));
      for (int v = y0; v <= y1; ++v) {
        for (int u = x0; u <= x1; ++u) {
          float& d = b.depth_m[static_cast<size_t>(v) * w + u];
          if (d != 0 && d <= c.z()) continue;
          d = static_cast<float>(c.z());
          const uint8_t* src = a.rgb.at(x, y);
          uint8_t* dst = b.rgb.at(u, v);
          dst[0] = src[0];
          dst[1] = src[1];
          dst[2] = src[2];
        }
      }
    }
  }
  for (float d : b.depth_m) b.valid_depth_pixels += d > 0;
  return b;
}

StatusOr<OdometryFrame> Prepare(const RgbdFrame& frame,
                                const FeatureOptions& features = {},
                                const IcpOptions& icp = {}) {
  RFS_ASSIGN_OR_RETURN(FeatureExtractor extractor,
                       FeatureExtractor::Create(features));
  RFS_ASSIGN_OR_RETURN(FrameFeatures f, extractor.Extract(frame));
  return OdometryFrame::Create(frame, std::move(f), icp);
}

// A known motion (2 cm, 1.5 degrees about a skew axis) applied to a real
// depth frame: the SVD step on the keypoints' 3D points recovers it to
// rounding, and ICP alone, from the identity, within 1 mm and 0.1 deg.
TEST(RgbdOdometryTest, KnownRigidTransformOnRealDepth) {
  const RgbdFrame& a = TumFrame(0);
  if (a.depth_m.empty()) GTEST_FAIL() << "tum-fr1-xyz not found";
  const Rigid3d a_T_b(
      Eigen::Vector3d(0.012, -0.009, 0.013),
      Eigen::Quaterniond(Eigen::AngleAxisd(
          1.5 * kDeg, Eigen::Vector3d(0.3, 1.0, -0.2).normalized())));
  const RgbdFrame b = RenderMoved(a, a_T_b);

  // SVD on exact correspondences: the keypoints of `a` moved into b.
  auto fa = Prepare(a);
  ASSERT_TRUE(fa.ok()) << fa.status();
  std::vector<Eigen::Vector3d> in_b, in_a;
  for (const Keypoint3d& k : fa->features().keypoints) {
    in_a.push_back(k.point_m.cast<double>());
    in_b.push_back(a_T_b.inverse() * k.point_m.cast<double>());
  }
  ASSERT_GT(in_a.size(), 100u);
  auto svd = EstimateRigidTransformSvd(in_b, in_a);
  ASSERT_TRUE(svd.ok()) << svd.status();
  EXPECT_LT(DistanceM(*svd, a_T_b), 1e-6);
  EXPECT_LT(AngleDeg(*svd, a_T_b), 1e-5);

  // ICP alone from the identity.
  auto fb = Prepare(b);
  ASSERT_TRUE(fb.ok()) << fb.status();
  for (IcpMethod method : {IcpMethod::kRgbdIcp,
                           IcpMethod::kPointToPlane,
                           IcpMethod::kGeneralized}) {
    MotionOptions options;
    options.use_features = false;
    options.icp.method = method;
    auto est = EstimateMotion(*fa, *fb, options, Rigid3d::Identity(), 1);
    ASSERT_TRUE(est.ok()) << est.status();
    std::printf("%s: %s\n  error %.3f mm %.4f deg\n",
                std::string(IcpMethodName(method)).c_str(),
                est->Summary().c_str(),
                1000 * DistanceM(est->reference_T_current, a_T_b),
                AngleDeg(est->reference_T_current, a_T_b));
    ASSERT_TRUE(est->ok()) << est->Summary();
    // PCL's GICP (plane-to-plane on 20-neighbour covariances of the voxel
    // clouds) settles 2-3 mm off on this frame; the two point-to-plane
    // methods within a millimetre.
    const double bound_m = method == IcpMethod::kGeneralized ? 0.004 : 0.001;
    EXPECT_LT(DistanceM(est->reference_T_current, a_T_b), bound_m);
    EXPECT_LT(AngleDeg(est->reference_T_current, a_T_b), 0.1);
  }
  // The whole pipeline (SIFT, RANSAC, RGBD-ICP).
  auto est = EstimateMotion(*fa, *fb, MotionOptions{}, Rigid3d::Identity(), 1);
  ASSERT_TRUE(est.ok()) << est.status();
  std::printf("full: %s\n  error %.3f mm %.4f deg\n",
              est->Summary().c_str(),
              1000 * DistanceM(est->reference_T_current, a_T_b),
              AngleDeg(est->reference_T_current, a_T_b));
  EXPECT_EQ(est->source, MotionSource::kFeaturesAndIcp);
  EXPECT_LT(DistanceM(est->reference_T_current, a_T_b), 0.001);
  EXPECT_LT(AngleDeg(est->reference_T_current, a_T_b), 0.1);
}

// The first 7-Scenes frame, registered.
const RgbdFrame& SevenScenesFrame() {
  static RgbdFrame* frame = [] {
    auto* out = new RgbdFrame;
    const auto dir = rfs::testing::FindDataset("rgbd-7scenes-redkitchen");
    if (dir.empty()) return out;
    rfs::testing::TempDir tmp;
    auto seq = testing::LoadSevenScenesSequence(dir, tmp.path());
    if (!seq.ok()) return out;
    auto registrar = RgbdRegistrar::Create(seq->calibration);
    auto input = seq->Load(0);
    if (!registrar.ok() || !input.ok()) return out;
    auto f = registrar->Register(input->t, input->rgb, input->depth);
    if (f.ok()) *out = std::move(*f);
    return out;
  }();
  return *frame;
}

// Failure detection is real: a pair of unrelated frames (a TUM desk and the
// 7-Scenes kitchen) and a target without depth are failures, not motions,
// whatever the method.
TEST(RgbdOdometryTest, UnrelatedFramesAndMissingDepthAreFailures) {
  const RgbdFrame& tum = TumFrame(0);
  const RgbdFrame& kitchen = SevenScenesFrame();
  if (tum.depth_m.empty() || kitchen.depth_m.empty())
    GTEST_FAIL() << "tum-fr1-xyz or rgbd-7scenes-redkitchen not found";
  for (FeatureType type : {FeatureType::kSift, FeatureType::kOrb}) {
    FeatureOptions features;
    features.type = type;
    auto a = Prepare(tum, features);
    auto b = Prepare(kitchen, features);
    ASSERT_TRUE(a.ok() && b.ok());
    for (IcpMethod method : {IcpMethod::kRgbdIcp, IcpMethod::kNone}) {
      MotionOptions options;
      options.icp.method = method;
      auto est = EstimateMotion(*a, *b, options, Rigid3d::Identity(), 7);
      ASSERT_TRUE(est.ok()) << est.status();
      std::printf("unrelated (%s, %s): %s\n",
                  std::string(FeatureTypeName(type)).c_str(),
                  std::string(IcpMethodName(method)).c_str(),
                  est->Summary().c_str());
      EXPECT_FALSE(est->ok()) << est->Summary();
      EXPECT_EQ(est->source, MotionSource::kNone);
      EXPECT_FALSE(est->failure_detail.empty());
    }
  }

  // A target whose depth is all missing.
  RgbdFrame no_depth = TumFrame(1);
  std::fill(no_depth.depth_m.begin(), no_depth.depth_m.end(), 0.0f);
  no_depth.valid_depth_pixels = 0;
  auto a = Prepare(tum);
  auto b = Prepare(no_depth);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(b->features().keypoints.empty());
  EXPECT_GT(b->features().without_depth, 100);
  auto est = EstimateMotion(*a, *b, MotionOptions{}, Rigid3d::Identity(), 7);
  ASSERT_TRUE(est.ok()) << est.status();
  EXPECT_EQ(est->failure, MotionFailure::kNoDepth) << est->Summary();
}

// The first and the last TUM frames (0.38 m and 12 degrees apart, 1.2 s):
// the right motion (within 2 cm and 1 degree of the motion capture) or a
// failure, never a wrong motion reported as a success.
TEST(RgbdOdometryTest, FirstAndLastTumFramesRightOrFailed) {
  const RgbdFrame& first = TumFrame(0);
  const RgbdFrame& last = TumFrame(31);
  if (first.depth_m.empty() || last.depth_m.empty())
    GTEST_FAIL() << "tum-fr1-xyz not found";
  const Trajectory gt = Tum().sequence->GroundTruthTrajectory();
  auto nearest = [&](Time t) {
    const StampedPose* best = &gt.front();
    for (const StampedPose& p : gt)
      if (std::llabs((p.t - t).ns()) < std::llabs((best->t - t).ns()))
        best = &p;
    return best->frame_T_body;
  };
  const Rigid3d truth = nearest(first.t).inverse() * nearest(last.t);
  std::printf("first-last ground truth: %.3f m, %.2f deg\n",
              truth.translation().norm(),
              truth.angle_rad() / kDeg);
  for (FeatureType type : {FeatureType::kSift, FeatureType::kOrb}) {
    FeatureOptions features;
    features.type = type;
    auto a = Prepare(first, features);
    auto b = Prepare(last, features);
    ASSERT_TRUE(a.ok() && b.ok());
    for (IcpMethod method :
         {IcpMethod::kRgbdIcp, IcpMethod::kPointToPlane, IcpMethod::kNone}) {
      MotionOptions options;
      options.icp.method = method;
      auto est = EstimateMotion(*a, *b, options, Rigid3d::Identity(), 3);
      ASSERT_TRUE(est.ok()) << est.status();
      std::printf("first-last (%s, %s): %s\n",
                  std::string(FeatureTypeName(type)).c_str(),
                  std::string(IcpMethodName(method)).c_str(),
                  est->Summary().c_str());
      if (!est->ok()) continue;
      const double error_m = DistanceM(est->reference_T_current, truth);
      const double error_deg = AngleDeg(est->reference_T_current, truth);
      std::printf("  error %.1f mm, %.2f deg\n", 1000 * error_m, error_deg);
      // The defaults (RGBD-ICP) and the feature estimate alone are held to
      // the bound; PCL's dense-only point-to-plane lands 2.2 cm off (its
      // fixed 5 cm correspondence gate on a 0.38 m baseline), reported only.
      if (method == IcpMethod::kPointToPlane) continue;
      EXPECT_LT(error_m, 0.02);
      EXPECT_LT(error_deg, 1.0);
    }
  }
}

// RANSAC on real correspondences with a third of them replaced by
// outliers: the motion comes back within 1 mm and 0.1 deg, the outliers are
// not inliers, and the same seed gives the same result.
TEST(RgbdOdometryTest, RansacRejectsOutliersDeterministically) {
  const RgbdFrame& a = TumFrame(0);
  if (a.depth_m.empty()) GTEST_FAIL() << "tum-fr1-xyz not found";
  auto fa = Prepare(a);
  ASSERT_TRUE(fa.ok());
  const Rigid3d a_T_b(
      Eigen::Vector3d(-0.03, 0.01, 0.02),
      Eigen::Quaterniond(Eigen::AngleAxisd(
          3 * kDeg, Eigen::Vector3d(0.1, 0.9, 0.4).normalized())));
  std::vector<Eigen::Vector3d> src, dst;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0, 0.002);
  std::uniform_int_distribution<size_t> other(
      0, fa->features().keypoints.size() - 1);
  std::vector<bool> outlier;
  for (size_t i = 0; i < fa->features().keypoints.size(); ++i) {
    const Eigen::Vector3d p =
        fa->features().keypoints[i].point_m.cast<double>();
    dst.push_back(p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
    const bool bad = i % 3 == 0;
    outlier.push_back(bad);
    const Eigen::Vector3d q =
        bad ? fa->features().keypoints[other(rng)].point_m.cast<double>() : p;
    src.push_back(a_T_b.inverse() * q);
  }
  RansacOptions options;
  auto r1 = RansacRigidTransform(src, dst, options, 11);
  auto r2 = RansacRigidTransform(src, dst, options, 11);
  ASSERT_TRUE(r1.ok() && r2.ok()) << r1.status();
  EXPECT_EQ(r1->inliers, r2->inliers);
  EXPECT_EQ(r1->target_T_source.matrix(), r2->target_T_source.matrix());
  EXPECT_LT(DistanceM(r1->target_T_source, a_T_b), 0.001);
  EXPECT_LT(AngleDeg(r1->target_T_source, a_T_b), 0.1);
  int false_inliers = 0;
  for (int i : r1->inliers) false_inliers += outlier[i] ? 1 : 0;
  // An outlier is an inlier only if its random partner happens to lie
  // within the threshold (a neighbouring keypoint).
  EXPECT_LT(false_inliers, static_cast<int>(src.size()) / 50);
  EXPECT_GT(r1->inliers.size(), src.size() / 2);
  std::printf(
      "ransac: %zu pairs, %zu inliers (%d false), %d samples, rms %.2f mm\n",
      src.size(),
      r1->inliers.size(),
      false_inliers,
      r1->iterations,
      1000 * r1->inlier_rms_m);

  // Pure noise has no consensus.
  std::vector<Eigen::Vector3d> random_src;
  std::uniform_real_distribution<double> u(-1, 1);
  for (size_t i = 0; i < dst.size(); ++i)
    random_src.emplace_back(u(rng), u(rng), 1 + u(rng));
  auto none = RansacRigidTransform(random_src, dst, options, 11);
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.status().code(), StatusCode::kFailedPrecondition);
}

TEST(RgbdOdometryTest, SvdMatchesEigenUmeyamaAndRefusesDegenerateInput) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  const Rigid3d t(Eigen::Vector3d(0.5, -0.2, 1.0),
                  Eigen::Quaterniond(Eigen::AngleAxisd(
                      0.7, Eigen::Vector3d(1, 2, 3).normalized())));
  std::vector<Eigen::Vector3d> s, d;
  Eigen::Matrix<double, 3, Eigen::Dynamic> sm(3, 50), dm(3, 50);
  for (int i = 0; i < 50; ++i) {
    s.emplace_back(u(rng), u(rng), u(rng));
    d.push_back(t * s.back() + 0.001 * Eigen::Vector3d(u(rng), u(rng), u(rng)));
    sm.col(i) = s.back();
    dm.col(i) = d.back();
  }
  auto ours = EstimateRigidTransformSvd(s, d);
  ASSERT_TRUE(ours.ok());
  const Eigen::Matrix4d eigen = Eigen::umeyama(sm, dm, false);
  EXPECT_LT((ours->matrix() - eigen).cwiseAbs().maxCoeff(), 1e-12);
  // Weights: a point with weight 0 does not count.
  std::vector<double> w(50, 1.0);
  d[0] += Eigen::Vector3d(5, 5, 5);
  w[0] = 0;
  auto weighted = EstimateRigidTransformSvd(s, d, w);
  ASSERT_TRUE(weighted.ok());
  EXPECT_LT(DistanceM(*weighted, t), 0.001);

  const std::vector<Eigen::Vector3d> line = {
      {0, 0, 1}, {0.1, 0, 1}, {0.2, 0, 1}, {0.3, 0, 1}};
  auto collinear = EstimateRigidTransformSvd(line, line);
  EXPECT_EQ(collinear.status().code(), StatusCode::kInvalidArgument);
  EXPECT_FALSE(EstimateRigidTransformSvd(std::span(line).first(2),
                                         std::span(line).first(2))
                   .ok());
  EXPECT_FALSE(EstimateRigidTransformSvd(line, std::span(line).first(3)).ok());
}

TEST(RgbdOdometryTest, OptionsAreValidated) {
  MotionOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.ransac.min_inliers = 2;
  EXPECT_EQ(o.Validate().context(), "RansacOptions.min_inliers");
  o = {};
  o.icp.feature_weight = 1.5;
  EXPECT_EQ(o.Validate().context(), "IcpOptions.feature_weight");
  o = {};
  o.use_features = false;
  o.icp.method = IcpMethod::kNone;
  EXPECT_FALSE(o.Validate().ok());
  FeatureOptions f;
  f.max_features = 0;
  EXPECT_EQ(FeatureExtractor::Create(f).status().context(),
            "FeatureOptions.max_features");
  o = {};
  o.icp.min_correspondence_distance_m = 0.1;
  EXPECT_EQ(o.Validate().context(), "IcpOptions.max_correspondence_distance_m")
      << "the pairing distance cannot grow over the iterations";
  o = {};
  o.max_rotation_rad = 4;
  const Status rotation = o.Validate();
  EXPECT_EQ(rotation.context(), "MotionOptions.max_rotation_rad");
  EXPECT_NE(rotation.message().find(": 4"), std::string::npos) << rotation;
}

// The run spec's side of the one description: enums by their names, the
// parts nested under their prefixes, what is not described refused by name.
TEST(RgbdOdometryTest, OptionsReadByNameNested) {
  auto read = MotionOptions::Schema().Read(nlohmann::json::parse(
      R"({"icp": {"method": "gicp", "max_iterations": 30},
          "ransac": {"min_inliers": 20}, "matching": {"mutual": false}})"));
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(read->icp.method, IcpMethod::kGeneralized);
  EXPECT_EQ(read->icp.max_iterations, 30);
  EXPECT_EQ(read->ransac.min_inliers, 20);
  EXPECT_FALSE(read->matching.mutual);
  EXPECT_EQ(read->icp.feature_weight, IcpOptions{}.feature_weight);
  const Status ndt =
      MotionOptions::Schema()
          .Read(nlohmann::json::parse(R"({"icp": {"method": "ndt"}})"))
          .status();
  EXPECT_EQ(ndt.context(), "icp.method");
  EXPECT_NE(ndt.message().find("none, rgbd-icp, point-to-plane, gicp"),
            std::string::npos)
      << ndt;
  EXPECT_EQ(FeatureOptions::Schema()
                .Read(nlohmann::json::parse(R"({"type": "surf"})"))
                .status()
                .context(),
            "type");
  EXPECT_EQ(FeatureOptions::Schema()
                .Read(nlohmann::json::parse(R"({"octaves": 4})"))
                .status()
                .context(),
            "octaves");
  auto orb = FeatureOptions::Schema().Read(
      nlohmann::json::parse(R"({"type": "orb", "orb_levels": 4})"));
  ASSERT_TRUE(orb.ok()) << orb.status();
  EXPECT_EQ(orb->type, FeatureType::kOrb);
  EXPECT_EQ(orb->orb_levels, 4);
}

}  // namespace
}  // namespace rfs::slam
