#include "slam/rgbd_tracking.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>

#include "core/testing/test_env.h"
#include "sim/rgbd_renderer.h"
#include "sim/world.h"
#include "slam/evaluation.h"
#include "slam/testing/datasets.h"

namespace rfs::slam {
namespace {

using ::rfs::slam::testing::RgbdSequence;

struct Accuracy {
  double ate_m = 0;
  double rpe_m = 0;
  double rpe_rad = 0;
};

Accuracy Evaluate(const Trajectory& estimate, const Trajectory& truth) {
  Accuracy a;
  auto ate = ComputeAte(estimate, truth);
  EXPECT_TRUE(ate.ok()) << ate.status();
  if (ate.ok()) a.ate_m = ate->translation_m.rmse;
  RpeOptions rpe_options;
  rpe_options.delta = 1;
  rpe_options.unit = DeltaUnit::kFrames;
  auto rpe = ComputeRpe(estimate, truth, rpe_options);
  EXPECT_TRUE(rpe.ok()) << rpe.status();
  if (rpe.ok()) {
    a.rpe_m = rpe->translation_m.rmse;
    a.rpe_rad = rpe->rotation_rad.rmse;
  }
  return a;
}

StatusOr<RgbdTrackingResult> Track(const RgbdSequence& seq,
                                   const RgbdTrackingOptions& options) {
  return TrackRgbd(
      seq.frames.size(),
      seq.calibration,
      [&seq](size_t i) { return seq.Load(i); },
      {},
      options);
}

void Print(const char* name, const RgbdTrackingResult& r, const Accuracy& a) {
  std::printf("%s: ATE %.2f mm, RPE %.2f mm %.3f deg per frame\n  %s\n",
              name,
              a.ate_m * 1000,
              a.rpe_m * 1000,
              a.rpe_rad * 180 / M_PI,
              r.Summary().c_str());
}

TEST(RgbdTrackingTest, TumFr1Xyz) {
  RFS_REQUIRE_DATASET(dir, "tum-fr1-xyz");
  rfs::testing::TempDir tmp;
  auto seq = testing::LoadTumSequence(dir, tmp.path());
  ASSERT_TRUE(seq.ok()) << seq.status();
  ASSERT_EQ(seq->frames.size(), 32u);
  for (FeatureType type : {FeatureType::kSift, FeatureType::kOrb}) {
    RgbdTrackingOptions options;
    options.features.type = type;
    auto result = Track(*seq, options);
    ASSERT_TRUE(result.ok()) << result.status();
    const Accuracy rgb_times =
        Evaluate(result->trajectory, seq->GroundTruthTrajectory());
    auto at_depth = testing::AtTumDepthTimes(result->trajectory, dir);
    ASSERT_TRUE(at_depth.ok()) << at_depth.status();
    const Accuracy a = Evaluate(*at_depth, seq->GroundTruthTrajectory());
    std::printf("at the RGB times: ATE %.2f mm, RPE %.2f mm per frame\n",
                rgb_times.ate_m * 1000,
                rgb_times.rpe_m * 1000);
    Print(type == FeatureType::kSift ? "TUM sift" : "TUM orb", *result, a);
    EXPECT_EQ(result->failed_steps, 0);
    EXPECT_LT(a.ate_m, 0.010);
    EXPECT_LT(a.rpe_m, 0.005);
  }
}

// ATE alone is not enough on a short stretch: the true chain of TUM
// motions with every step inverted is Horn-aligned back near the truth (the
// stretch is nearly a line), while RPE sees each step's error.
TEST(RgbdTrackingTest, InvertedTumChainIsCaughtByRpe) {
  RFS_REQUIRE_DATASET(dir, "tum-fr1-xyz");
  rfs::testing::TempDir tmp;
  auto seq = testing::LoadTumSequence(dir, tmp.path());
  ASSERT_TRUE(seq.ok()) << seq.status();
  const Trajectory truth = seq->GroundTruthTrajectory();
  const auto nearest = [&](Time t) {
    return std::min_element(truth.begin(),
                            truth.end(),
                            [&](const StampedPose& a, const StampedPose& b) {
                              return std::abs((a.t - t).ns()) <
                                     std::abs((b.t - t).ns());
                            })
        ->frame_T_body;
  };
  Trajectory inverted;
  Rigid3d previous_truth;
  for (const RgbdFrameRef& f : seq->frames) {
    const Rigid3d g = nearest(f.t);
    if (inverted.empty()) {
      inverted.push_back({f.t, g});
    } else {
      const Rigid3d step = previous_truth.inverse() * g;
      inverted.push_back({f.t, inverted.back().frame_T_body * step.inverse()});
    }
    previous_truth = g;
  }
  const Accuracy a = Evaluate(inverted, truth);
  std::printf("inverted chain: ATE %.2f mm, RPE %.2f mm per frame\n",
              a.ate_m * 1000,
              a.rpe_m * 1000);
  // Measured: ATE 3.4 mm, inside the 1 cm bar; RPE 27 mm per frame.
  EXPECT_LT(a.ate_m, 0.010);
  EXPECT_GT(a.rpe_m, 0.015);
}

TEST(RgbdTrackingTest, SevenScenesRedKitchen) {
  RFS_REQUIRE_DATASET(dir, "rgbd-7scenes-redkitchen");
  rfs::testing::TempDir tmp;
  auto seq = testing::LoadSevenScenesSequence(dir, tmp.path());
  ASSERT_TRUE(seq.ok()) << seq.status();
  ASSERT_EQ(seq->frames.size(), 120u);
  for (FeatureType type : {FeatureType::kSift, FeatureType::kOrb}) {
    RgbdTrackingOptions options;
    options.features.type = type;
    auto result = Track(*seq, options);
    ASSERT_TRUE(result.ok()) << result.status();
    const Accuracy a =
        Evaluate(result->trajectory, seq->GroundTruthTrajectory());
    Print(type == FeatureType::kSift ? "7-Scenes sift" : "7-Scenes orb",
          *result,
          a);
    EXPECT_EQ(result->failed_steps, 0);
    EXPECT_LT(a.ate_m, 0.020);
    EXPECT_LT(a.rpe_m, 0.0035);
  }
}

// A TUM fr1_xyz loader over the first `count` frames, with frame `blank`'s
// depth wiped out when given.
struct TumLoader {
  const RgbdSequence* seq;
  std::optional<size_t> blank;
  StatusOr<RgbdTrackingInput> operator()(size_t i) const {
    auto input = seq->Load(i);
    if (input.ok() && blank && i == *blank)
      std::fill(input->depth.units.begin(), input->depth.units.end(), 0);
    return input;
  }
};

const RgbdSequence* Tum() {
  static RgbdSequence* seq = [] {
    const auto dir = rfs::testing::FindDataset("tum-fr1-xyz");
    if (dir.empty()) return static_cast<RgbdSequence*>(nullptr);
    rfs::testing::TempDir tmp;
    auto loaded = testing::LoadTumSequence(dir, tmp.path());
    return loaded.ok() ? new RgbdSequence(std::move(*loaded)) : nullptr;
  }();
  return seq;
}

// The same inputs, options and seed give the same trajectory, bit for bit,
// with the frames prepared on the calling thread or on two workers; the
// progress callback counts up to 1 on the calling thread.
TEST(RgbdTrackingTest, DeterministicWhateverTheThreads) {
  const RgbdSequence* seq = Tum();
  if (seq == nullptr) GTEST_FAIL() << "tum-fr1-xyz not found";
  const size_t n = 12;
  std::vector<Trajectory> runs;
  for (int threads : {1, 2, 2}) {
    RgbdTrackingOptions options;
    options.threads = threads;
    options.features.type = FeatureType::kOrb;
    std::vector<double> fractions;
    const std::thread::id caller = std::this_thread::get_id();
    bool on_caller = true;
    auto result = TrackRgbd(n,
                            seq->calibration,
                            TumLoader{seq, {}},
                            {},
                            options,
                            RunHooks{[&](double f, std::string_view stage) {
                              fractions.push_back(f);
                              on_caller = on_caller &&
                                          std::this_thread::get_id() == caller;
                              EXPECT_EQ(stage, "tracking");
                            }});
    ASSERT_TRUE(result.ok()) << result.status();
    EXPECT_EQ(result->threads, threads);
    ASSERT_EQ(fractions.size(), n);
    EXPECT_DOUBLE_EQ(fractions.back(), 1.0);
    EXPECT_TRUE(std::is_sorted(fractions.begin(), fractions.end()));
    EXPECT_TRUE(on_caller);
    runs.push_back(result->trajectory);
  }
  for (size_t r = 1; r < runs.size(); ++r) {
    ASSERT_EQ(runs[r].size(), runs[0].size());
    for (size_t i = 0; i < runs[0].size(); ++i) {
      EXPECT_EQ(runs[r][i].t, runs[0][i].t);
      EXPECT_EQ(runs[r][i].frame_T_body.matrix(),
                runs[0][i].frame_T_body.matrix())
          << "run " << r << " frame " << i;
    }
  }
}

// A step whose vision fails is marked, never passed off as a motion: with
// no fallback it keeps the previous pose as kUnestimated; with one, it takes
// the fallback's motion as kFallback; tracking resumes on the next frame.
TEST(RgbdTrackingTest, FailedStepsAreMarked) {
  const RgbdSequence* seq = Tum();
  if (seq == nullptr) GTEST_FAIL() << "tum-fr1-xyz not found";
  const size_t n = 8, blank = 4;
  RgbdTrackingOptions options;
  options.features.type = FeatureType::kOrb;
  auto unestimated =
      TrackRgbd(n, seq->calibration, TumLoader{seq, blank}, {}, options);
  ASSERT_TRUE(unestimated.ok()) << unestimated.status();
  const RgbdTrackingStep& failed = unestimated->steps[blank];
  EXPECT_EQ(failed.source, PoseSource::kUnestimated);
  EXPECT_EQ(failed.failure, MotionFailure::kNoDepth);
  ASSERT_TRUE(failed.estimate.has_value());
  EXPECT_FALSE(failed.estimate->ok());
  EXPECT_EQ(failed.map_T_camera.matrix(),
            unestimated->steps[blank - 1].map_T_camera.matrix());
  EXPECT_EQ(unestimated->failed_steps, 1);
  EXPECT_EQ(unestimated->unestimated_steps, 1);
  EXPECT_EQ(
      unestimated
          ->failures_by_reason[static_cast<size_t>(MotionFailure::kNoDepth)],
      1);
  EXPECT_NE(unestimated->Summary().find("no-depth 1"), std::string::npos)
      << unestimated->Summary();
  // The blank frame cannot be a keyframe: the next frame is matched
  // against the last good one again.
  EXPECT_FALSE(failed.keyframe);
  EXPECT_EQ(unestimated->steps[blank + 1].source, PoseSource::kKeyframe);
  EXPECT_EQ(unestimated->steps[blank + 1].reference_index,
            unestimated->steps[blank].reference_index);

  const Rigid3d odometry(Eigen::Vector3d(0.01, 0, 0),
                         Eigen::Quaterniond::Identity());
  auto fallback = [&](size_t from, size_t to) -> std::optional<Rigid3d> {
    EXPECT_EQ(to, from + 1);
    return odometry;
  };
  auto with_fallback =
      TrackRgbd(n, seq->calibration, TumLoader{seq, blank}, fallback, options);
  ASSERT_TRUE(with_fallback.ok()) << with_fallback.status();
  const RgbdTrackingStep& fell_back = with_fallback->steps[blank];
  EXPECT_EQ(fell_back.source, PoseSource::kFallback);
  EXPECT_LT(
      ((with_fallback->steps[blank - 1].map_T_camera * odometry).inverse() *
       fell_back.map_T_camera)
          .translation()
          .norm(),
      1e-12);
  EXPECT_EQ(with_fallback->fallback_steps, 1);
  for (size_t i = 1; i < n; ++i) {
    if (i == blank) continue;
    EXPECT_NE(with_fallback->steps[i].source, PoseSource::kFallback) << i;
  }
}

TEST(RgbdTrackingTest, ACancelStopsTheRunBeforeTheNextFrame) {
  const RgbdSequence* seq = Tum();
  if (seq == nullptr) GTEST_FAIL() << "tum-fr1-xyz not found";
  RgbdTrackingOptions options;
  options.features.type = FeatureType::kOrb;
  size_t reported = 0;
  RunHooks hooks;
  hooks.progress = [&](double, std::string_view) { ++reported; };
  hooks.cancelled = [&] { return reported >= 3; };
  auto r =
      TrackRgbd(8, seq->calibration, TumLoader{seq, {}}, {}, options, hooks);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kCancelled);
  EXPECT_NE(r.status().message().find("frame 3"), std::string::npos)
      << r.status();
  EXPECT_EQ(reported, 3u);
}

TEST(RgbdTrackingTest, LoaderAndInputErrorsStopTheRunWithTheFrame) {
  const RgbdSequence* seq = Tum();
  if (seq == nullptr) GTEST_FAIL() << "tum-fr1-xyz not found";
  auto failing = [&](size_t i) -> StatusOr<RgbdTrackingInput> {
    if (i == 3) return DataLossError("checksum mismatch", "rgb/000003.png");
    return seq->Load(i);
  };
  for (int threads : {1, 2}) {
    RgbdTrackingOptions options;
    options.threads = threads;
    options.features.type = FeatureType::kOrb;
    auto r = TrackRgbd(6, seq->calibration, failing, {}, options);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    EXPECT_EQ(r.status().context(), "frame 3: rgb/000003.png");
  }
  auto wrong_size = [&](size_t i) -> StatusOr<RgbdTrackingInput> {
    auto input = seq->Load(i);
    if (input.ok() && i == 1) input->depth.units.resize(100);
    return input;
  };
  auto r = TrackRgbd(3, seq->calibration, wrong_size, {}, {});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().context(), "frame 1");
  EXPECT_FALSE(TrackRgbd(0, seq->calibration, TumLoader{seq, {}}, {}, {}).ok());
  RgbdTrackingOptions bad;
  bad.threads = 0;
  EXPECT_EQ(TrackRgbd(3, seq->calibration, TumLoader{seq, {}}, {}, bad)
                .status()
                .context(),
            "RgbdTrackingOptions.threads");
}

// The one description of the options: the rgbd variant's names, defaults
// within their ranges that read back unchanged, bad values named.
TEST(RgbdTrackingTest, OptionsAreDescribedOnce) {
  const OptionSchema<RgbdTrackingOptions>& schema =
      RgbdTrackingOptions::Schema();
  std::set<std::string> names;
  for (const OptionInfo& info : schema.info()) names.insert(info.name);
  EXPECT_EQ(names.size(), schema.size()) << "every name once";
  for (const char* name : {"features.type",
                           "features.max_features",
                           "icp.method",
                           "icp.feature_weight",
                           "ransac.min_inliers",
                           "keyframes.max_rotation_rad",
                           "max_depth_m",
                           "threads",
                           "cloud.max_voxels"}) {
    EXPECT_TRUE(names.contains(name)) << name;
  }
  EXPECT_FALSE(names.contains("seed"));
  const RgbdTrackingOptions defaults;
  EXPECT_TRUE(defaults.Validate().ok()) << defaults.Validate();
  auto values = schema.Parse(schema.Write(schema.ValuesOf(defaults)));
  ASSERT_TRUE(values.ok()) << values.status();
  EXPECT_EQ(*values, schema.ValuesOf(defaults));

  RgbdTrackingOptions bad;
  bad.keyframes.max_rotation_rad = 2;
  EXPECT_EQ(bad.Validate().context(), "KeyframeOptions.max_rotation_rad");
  bad = {};
  bad.cloud.max_voxels = 10;
  EXPECT_EQ(bad.Validate().context(), "PointCloudMapOptions.max_voxels");
  bad = {};
  bad.registration.min_depth_m = 6;
  EXPECT_EQ(bad.Validate().context(), "RgbdRegistrationOptions.max_depth_m");
  bad = {};
  bad.lookahead_frames = -1;
  EXPECT_EQ(bad.Validate().context(), "RgbdTrackingOptions.lookahead_frames");
  const Status spec = schema
                          .Read(nlohmann::json::parse(
                              R"({"keyframes": {"max_rotation_rad": 2}})"))
                          .status();
  EXPECT_EQ(spec.context(), "keyframes.max_rotation_rad");
  EXPECT_NE(spec.message().find("[0.01, 1.5]"), std::string::npos) << spec;
}

// The model of a run: the keyframes fused on the voxel grid, within its
// bound, in the map frame (the first camera: the desk lies 0.5-2 m ahead).
TEST(RgbdTrackingTest, FusesKeyframesIntoTheModel) {
  const RgbdSequence* seq = Tum();
  if (seq == nullptr) GTEST_FAIL() << "tum-fr1-xyz not found";
  RgbdTrackingOptions options;
  options.features.type = FeatureType::kOrb;
  options.build_cloud = true;
  options.cloud.max_voxels = 20000;
  auto r = TrackRgbd(16, seq->calibration, TumLoader{seq, {}}, {}, options);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_GE(r->keyframes.size(), 2u);
  EXPECT_LE(r->cloud.size(), 20000u);
  EXPECT_GT(r->cloud.size(), 5000u);
  EXPECT_GE(r->cloud_voxel_size_m, options.cloud.voxel_size_m);
  int ahead = 0;
  for (const ColoredPoint& p : r->cloud)
    ahead += p.position_m.z() > 0.3 && p.position_m.z() < 4.0;
  EXPECT_GT(ahead, static_cast<int>(r->cloud.size() * 0.95));
  const std::string ply = EncodePly(r->cloud);
  EXPECT_NE(ply.find("element vertex " + std::to_string(r->cloud.size())),
            std::string::npos);
}

// A 12 m x 2.4 m corridor: the south wall textured, the north wall
// textured except a blank (plain paint) stretch at x 5-8 m, end walls
// textured. Front faces look into the corridor (left of a -> b).
StatusOr<sim::World> BlankWallCorridor() {
  sim::World w;
  w.name = "blank-wall corridor";
  w.texture_seed = 5;
  using V = Eigen::Vector2d;
  constexpr sim::WallLook kRich = sim::WallLook::kFeatureRich;
  w.walls = {{V(0, 0), V(12, 0), kRich, 3.5},
             {V(12, 2.4), V(8, 2.4), kRich, 3.5},
             {V(8, 2.4), V(5, 2.4), sim::WallLook::kFeaturePoor, 3.5},
             {V(5, 2.4), V(0, 2.4), kRich, 3.5},
             {V(0, 2.4), V(0, 0), kRich, 3.5},
             {V(12, 0), V(12, 2.4), kRich, 3.5}};
  w.corridors.push_back({"C", V(0, 1.2), V(12, 1.2), 2.4});
  w.building_T_start = Rigid2d(5.5, 1.2, 0);
  return sim::CompleteWorld(std::move(w));
}

// On the simulator: the robot drives 1 m east along the corridor, turns on
// the spot to face the blank wall 1 m away (where the camera sees nothing
// but plain paint), turns back and drives on. The blank stretch must be
// reported as failures and follow the wheel-odometry fallback exactly;
// the first frame that sees texture again re-anchors on the last good
// keyframe (within 1 cm of it); everywhere else the per-step translation
// error stays under 1 cm.
TEST(RgbdTrackingTest, SimulatedCorridorWithBlankWall) {
  auto world = BlankWallCorridor();
  ASSERT_TRUE(world.ok()) << world.status();
  sim::RgbdOptions camera;
  auto renderer = sim::RgbdRenderer::Create(*world, camera);
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  constexpr double kDeg = M_PI / 180;
  std::vector<Rigid2d> path;
  for (int i = 0; i <= 20; ++i) path.emplace_back(5.5 + 0.05 * i, 1.2, 0.0);
  for (int i = 1; i <= 12; ++i) path.emplace_back(6.5, 1.2, 7.5 * i * kDeg);
  path.emplace_back(6.5, 1.2, 90 * kDeg);
  for (int i = 11; i >= 0; --i) path.emplace_back(6.5, 1.2, 7.5 * i * kDeg);
  for (int i = 1; i <= 10; ++i) path.emplace_back(6.5 + 0.05 * i, 1.2, 0.0);
  const Rigid3d base_T_camera = (*renderer)->base_T_camera();
  std::vector<Rigid3d> truth;
  for (const Rigid2d& p : path)
    truth.push_back(Rigid3d::FromRigid2(p) * base_T_camera);

  RgbdCalibration calibration;
  calibration.rgb = camera.rgb;
  calibration.depth = camera.depth;
  calibration.depth_registered = false;
  calibration.camera_T_depth = (*renderer)->camera_T_depth();
  const Time start = Time::FromNs(1'000'000'000);
  auto loader = [&](size_t i) -> StatusOr<RgbdTrackingInput> {
    RgbdTrackingInput in;
    in.t = start + Duration::FromMilliseconds(200 * static_cast<int64_t>(i));
    in.rgb = (*renderer)->RenderRgb(path[i], 2 * i + 1);
    in.depth = (*renderer)->RenderDepth(path[i], 2 * i + 2);
    return in;
  };
  // Wheel odometry: the true increment with the turn rate 4 % off (the
  // paper's base turns by command timing) and a millimetre of slip.
  auto fallback = [&](size_t from, size_t to) -> std::optional<Rigid3d> {
    const Rigid2d delta = path[from].inverse() * path[to];
    const Rigid2d odometry(delta.x() + 0.001, delta.y(), 1.04 * delta.theta());
    return base_T_camera.inverse() * Rigid3d::FromRigid2(odometry) *
           base_T_camera;
  };
  // The simulator renders colour and depth at the same instant, so its
  // keypoints' 3D points are as consistent as the dense cloud (the default
  // weight is low for the Kinect's unsynchronised streams), while its far
  // depth is quantised in centimetre steps, a structured error along the
  // corridor the dense term cannot tell from motion: here the features earn
  // more weight (0.02 gives 20 mm steps, 0.1 8.5 mm, 0.2 7.0 mm). Its
  // rendered textures are sharp down to the pixel, unlike a Kinect's, so
  // SIFT's doubled first octave finds the keypoints that carry them (without
  // it the worst step is 28 mm).
  RgbdTrackingOptions corridor_options;
  corridor_options.motion.icp.feature_weight = 0.2;
  corridor_options.features.sift_double_image = true;
  auto result =
      TrackRgbd(path.size(), calibration, loader, fallback, corridor_options);
  ASSERT_TRUE(result.ok()) << result.status();
  std::printf("%s\n", result->Summary().c_str());

  int blank_frames = 0, vision_steps = 0, reanchored = 0;
  double worst_m = 0;
  for (size_t i = 1; i < path.size(); ++i) {
    const RgbdTrackingStep& step = result->steps[i];
    const Rigid3d estimated = result->trajectory[i - 1].frame_T_body.inverse() *
                              result->trajectory[i].frame_T_body;
    const Rigid3d actual = truth[i - 1].inverse() * truth[i];
    const double error_m = (actual.inverse() * estimated).translation().norm();
    const double heading_deg = path[i].theta() / kDeg;
    // Facing the blank wall (the whole view within x 5.5-7.5 m of plain
    // paint): a failure, and the pose follows the fallback exactly.
    if (heading_deg > 70) {
      ++blank_frames;
      EXPECT_EQ(step.source, PoseSource::kFallback) << "frame " << i;
      EXPECT_NE(step.failure, MotionFailure::kNone) << "frame " << i;
      const Rigid3d odometry = *fallback(i - 1, i);
      EXPECT_LT((odometry.inverse() * estimated).translation().norm(), 1e-9);
      EXPECT_LT((odometry.inverse() * estimated).angle_rad(), 1e-9);
      continue;
    }
    if (step.source == PoseSource::kFallback) continue;
    ++vision_steps;
    if (result->steps[i - 1].source == PoseSource::kFallback) {
      // Re-anchoring on the last good keyframe: this step also undoes the
      // fallback's error, so it is checked against the keyframe instead.
      const size_t k = step.reference_index;
      const Rigid3d from_keyframe =
          result->trajectory[k].frame_T_body.inverse() *
          result->trajectory[i].frame_T_body;
      const Rigid3d true_from_keyframe = truth[k].inverse() * truth[i];
      const double anchor_m =
          (true_from_keyframe.inverse() * from_keyframe).translation().norm();
      std::printf("re-anchored frame %zu on keyframe %zu: %.1f mm\n",
                  i,
                  k,
                  1000 * anchor_m);
      EXPECT_LT(anchor_m, 0.01) << "frame " << i;
      ++reanchored;
      continue;
    }
    worst_m = std::max(worst_m, error_m);
    EXPECT_LT(error_m, 0.01) << "frame " << i << ": "
                             << (step.estimate ? step.estimate->Summary() : "");
  }
  EXPECT_GE(blank_frames, 5);
  EXPECT_GT(result->failed_steps, 0);
  EXPECT_EQ(result->failed_steps, result->fallback_steps);
  EXPECT_EQ(reanchored, 1);
  // Vision carries every step that sees texture: along the corridor and
  // until the turn reaches the blank stretch.
  EXPECT_GE(vision_steps, 35);
  std::printf(
      "blank-wall corridor: %d blank frames, %d failed steps, %d vision steps, "
      "worst per-step error %.1f mm\n",
      blank_frames,
      result->failed_steps,
      vision_steps,
      1000 * worst_m);
}

}  // namespace
}  // namespace rfs::slam
