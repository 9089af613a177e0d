#include "slam/pose_graph/qr_registration.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <numbers>
#include <vector>

#include "core/angle.h"
#include "slam/evaluation.h"
#include "slam/qr_pose.h"
#include "slam/testing/qr_survey.h"
#include "slam/wheel_odometry.h"

namespace rfs::slam {
namespace {

using testing::DriftingEstimate;
using Survey = testing::QrSurvey;
using Sighting = testing::QrSurveySighting;

// The default simulated office survey (6 minutes, seed 1) with QR sightings
// detected on its frames (slam/testing/qr_survey.h): every 5th frame at 5 Hz
// (1 Hz; the schedule's dense passes around sightings are left out to keep
// the test fast: they would examine 858 of the 1800 frames; the benchmark
// runs them), JPEG-compressed as the simulator's bundles are; frames with no
// code wholly in view within 4.5 m are not rendered (the registration drops
// sightings beyond 4 m). The robot starts in the foot of corridor W facing
// code i006 instead of the world's default start in M, from which the first
// code is read only after 115 s and 26 m, a stretch that can only be
// extrapolated backwards (the benchmark measures that start too).
const Survey& OfficeSurvey() {
  static const Survey* survey = [] {
    testing::QrSurveyOptions options;
    options.schedule.dense_radius_frames = 0;
    auto s = testing::SimulateQrSurvey(options);
    EXPECT_TRUE(s.ok()) << s.status();
    return s.ok() ? s->release() : new Survey;
  }();
  return *survey;
}

std::vector<QrAbsoluteObservation> ObservationsOf(
    const std::vector<Sighting>& sightings) {
  auto o = testing::Observations(sightings);
  EXPECT_TRUE(o.ok()) << o.status();
  return o.ok() ? *o : std::vector<QrAbsoluteObservation>{};
}

Trajectory Truth(const Survey& s) { return testing::TruthTrajectory(s); }

Trajectory Lift(const std::vector<OdometryPose>& poses) {
  return TrajectoryFromPoses2d(poses);
}

double AteRmse(const Trajectory& estimate,
               const Trajectory& truth,
               Alignment a) {
  AteOptions options;
  options.alignment = a;
  options.association.max_difference = Duration::FromMilliseconds(60);
  auto ate = ComputeAte(estimate, truth, options);
  EXPECT_TRUE(ate.ok()) << ate.status();
  return ate.ok() ? ate->translation_m.rmse : 1e9;
}

TEST(QrRegistrationTest, SimulatedSurveyHasSightingsOfSeveralLandmarks) {
  const Survey& s = OfficeSurvey();
  std::map<int, int> per_landmark;
  for (const Sighting& q : s.sightings) ++per_landmark[q.landmark.id.value()];
  std::printf("%zu sightings of %zu landmarks in %d of %d frames examined\n",
              s.sightings.size(),
              per_landmark.size(),
              s.frames_examined,
              s.frames);
  for (const auto& [id, n] : per_landmark) std::printf("  i%03d: %d\n", id, n);
  EXPECT_GE(per_landmark.size(), 4u);
}

// The run's motion noise as the registration should be told it for the
// drifting estimate below (a run's own covariance): tighter than the
// defaults, which suit wheel odometry.
QrRegistrationOptions MatchedToDriftingEstimate() {
  QrRegistrationOptions options;
  options.translation_sigma_per_sqrt_m = 0.02;
  options.heading_sigma_per_sqrt_m = 0.01;
  options.heading_sigma_per_sqrt_rad = 0.01;
  return options;
}

double MaxDisplacement(const std::vector<OdometryPose>& a,
                       const std::vector<OdometryPose>& b,
                       double* rms) {
  double max = 0, sum2 = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d =
        (a[i].odom_T_base.translation() - b[i].odom_T_base.translation())
            .norm();
    max = std::max(max, d);
    sum2 += d * d;
  }
  *rms = std::sqrt(sum2 / static_cast<double>(a.size()));
  return max;
}

// Building-frame ATE over the whole survey under 0.25 m and at least 3 times
// better than the input's best rigid alignment (an oracle the run does not
// have), for drifting SLAM runs (the stand-ins for dpslam and
// odometry+bearing: eight noise seeds) and for the plain wheel odometry.
TEST(QrRegistrationTest, RegistersDriftingRunsToTheBuilding) {
  const Survey& s = OfficeSurvey();
  const Trajectory truth = Truth(s);
  const std::vector<QrAbsoluteObservation> observations =
      ObservationsOf(s.sightings);
  auto odometry = DeadReckonCommands(s.drive.odometry, s.drive.commands);
  ASSERT_TRUE(odometry.ok()) << odometry.status();
  double worst_after = 0, worst_ratio = 1e9, min_before = 1e9, max_before = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const std::vector<OdometryPose> input = DriftingEstimate(s, seed);
    for (const bool matched : {false, true}) {
      auto registered = RegisterTrajectoryWithQr(
          input,
          observations,
          matched ? MatchedToDriftingEstimate() : QrRegistrationOptions{});
      ASSERT_TRUE(registered.ok()) << registered.status();
      EXPECT_EQ(registered->sightings_rejected, 0) << registered->Summary();
      const double before = AteRmse(Lift(input), truth, Alignment::kSe2);
      const double after =
          AteRmse(Lift(registered->building_T_base), truth, Alignment::kNone);
      worst_after = std::max(worst_after, after);
      min_before = std::min(min_before, before);
      max_before = std::max(max_before, before);
      worst_ratio = std::min(worst_ratio, before / after);
      EXPECT_LT(after, 0.25) << "seed " << seed;
      EXPECT_GT(before / after, 3.0) << "seed " << seed;
      if (seed == 1) {
        std::printf(
            "drifting SLAM seed 1 (%s motion model): ATE without QR "
            "%.3f m, with QR %.3f m; %s\n",
            matched ? "matched" : "default",
            before,
            after,
            registered->Summary().c_str());
      }
    }
  }
  std::printf(
      "drifting SLAM, 8 seeds x 2 motion models: ATE without QR "
      "%.3f-%.3f m, worst with QR %.3f m, worst improvement %.1fx\n",
      min_before,
      max_before,
      worst_after,
      worst_ratio);

  auto registered = RegisterTrajectoryWithQr(odometry->poses, observations);
  ASSERT_TRUE(registered.ok()) << registered.status();
  const double before = AteRmse(Lift(odometry->poses), truth, Alignment::kSe2);
  const double after =
      AteRmse(Lift(registered->building_T_base), truth, Alignment::kNone);
  std::printf("wheel odometry: ATE without QR %.3f m, with QR %.3f m; %s\n",
              before,
              after,
              registered->Summary().c_str());
  EXPECT_LT(after, 0.25);
  EXPECT_GT(before / after, 3.0);
}

// A code posted at the wrong place: each landmark in turn reads a text that
// puts it 3 m along its wall from where it hangs. Its sightings disagree with
// the other codes and the run's motion, the robust loss gives them no weight
// and they are rejected: the result is that of the survey without the code
// (within 0.1 m everywhere), and the ATE stays under 0.25 m.
TEST(QrRegistrationTest, ACodePostedAtTheWrongPlaceIsRejected) {
  const Survey& s = OfficeSurvey();
  const Trajectory truth = Truth(s);
  const std::vector<OdometryPose> input = DriftingEstimate(s, 1);
  const QrRegistrationOptions options = MatchedToDriftingEstimate();
  auto clean =
      RegisterTrajectoryWithQr(input, ObservationsOf(s.sightings), options);
  ASSERT_TRUE(clean.ok()) << clean.status();
  std::map<int, int> seen;
  for (const Sighting& q : s.sightings) ++seen[q.landmark.id.value()];
  for (const auto& [victim, count] : seen) {
    if (count < 8) continue;  // i007 is read in passing only.
    std::vector<Sighting> wrong, without;
    for (Sighting q : s.sightings) {
      if (q.landmark.id.value() == victim) {
        // Along the wall: the poster's normal turned by -90 degrees.
        q.landmark.x_m += 3.0 * std::sin(q.landmark.theta_rad);
        q.landmark.y_m -= 3.0 * std::cos(q.landmark.theta_rad);
        wrong.push_back(q);
      } else {
        wrong.push_back(q);
        without.push_back(q);
      }
    }
    auto corrupted =
        RegisterTrajectoryWithQr(input, ObservationsOf(wrong), options);
    auto absent =
        RegisterTrajectoryWithQr(input, ObservationsOf(without), options);
    ASSERT_TRUE(corrupted.ok()) << corrupted.status();
    ASSERT_TRUE(absent.ok()) << absent.status();
    int victim_used = 0, victim_rejected = 0;
    double victim_weight = 0;
    for (const QrFactorReport& f : corrupted->factors) {
      if (s.sightings[f.observation].landmark.id.value() != victim) continue;
      victim_used += f.used ? 1 : 0;
      victim_rejected += f.rejected ? 1 : 0;
      if (f.used || f.rejected)
        victim_weight = std::max(victim_weight, f.weight);
    }
    double rms_absent = 0, rms_clean = 0;
    const double max_absent = MaxDisplacement(
        corrupted->building_T_base, absent->building_T_base, &rms_absent);
    const double max_clean = MaxDisplacement(
        corrupted->building_T_base, clean->building_T_base, &rms_clean);
    const double ate =
        AteRmse(Lift(corrupted->building_T_base), truth, Alignment::kNone);
    std::printf(
        "i%03d 3 m off: %d of its %d sightings used, %d rejected (max weight "
        "%.3f); "
        "moved %.3f m max (%.3f rms) from the survey without it, %.3f "
        "max (%.3f rms) from the clean one; ATE %.3f m\n",
        victim,
        victim_used,
        count,
        victim_rejected,
        victim_weight,
        max_absent,
        rms_absent,
        max_clean,
        rms_clean,
        ate);
    EXPECT_EQ(victim_used, 0) << "i" << victim;
    EXPECT_GT(victim_rejected, 0) << "i" << victim;
    EXPECT_LT(victim_weight, 0.1) << "i" << victim;
    EXPECT_LT(max_absent, 0.1) << "i" << victim;
    EXPECT_LT(ate, 0.25) << "i" << victim;
  }
}

// From the world's default start in M the first code is read after 115 s;
// the survey's known start (its manifest's start_pose) holds that stretch at
// its other end. The comparison without the codes is the run placed by the
// same start (origin alignment), which is what the run alone can say in the
// building frame.
TEST(QrRegistrationTest, AKnownStartHoldsTheStretchBeforeTheFirstCode) {
  testing::QrSurveyOptions options;
  options.start_facing_code = false;
  options.schedule.dense_radius_frames = 0;
  auto survey = testing::SimulateQrSurvey(options);
  ASSERT_TRUE(survey.ok()) << survey.status();
  const Survey& s = **survey;
  const Trajectory truth = Truth(s);
  const auto observations = ObservationsOf(s.sightings);
  const KnownStart start = testing::TrueStart(s);
  auto odometry = DeadReckonCommands(s.drive.odometry, s.drive.commands);
  ASSERT_TRUE(odometry.ok()) << odometry.status();
  const std::pair<const char*, std::vector<OdometryPose>> inputs[] = {
      {"drifting", DriftingEstimate(s, 1)}, {"odometry", odometry->poses}};
  for (const auto& [name, input] : inputs) {
    auto alone = RegisterTrajectoryWithQr(input, observations);
    auto anchored = RegisterTrajectoryWithQr(input, observations, {}, start);
    ASSERT_TRUE(alone.ok() && anchored.ok()) << name;
    EXPECT_EQ(anchored->sightings_used, alone->sightings_used) << name;
    EXPECT_EQ(anchored->summary.priors, alone->summary.priors + 1) << name;
    const double from_start = AteRmse(Lift(input), truth, Alignment::kOrigin);
    const double without =
        AteRmse(Lift(alone->building_T_base), truth, Alignment::kNone);
    const double with =
        AteRmse(Lift(anchored->building_T_base), truth, Alignment::kNone);
    std::printf(
        "%s: from its start %.3f m; registered %.3f m, with the "
        "start %.3f m\n",
        name,
        from_start,
        without,
        with);
    EXPECT_LT(with, 0.25) << name;
    EXPECT_GT(from_start / with, 3.0) << name;
    EXPECT_LT(with, 0.5 * without) << name;
    // The first pose is where the manifest says, within its 5 cm.
    EXPECT_LT((anchored->building_T_base.front().odom_T_base.translation() -
               start.building_T_base.translation())
                  .norm(),
              0.05)
        << name;
  }
  // A start alone is no QR registration; a start that is not a pose fails.
  EXPECT_EQ(
      RegisterTrajectoryWithQr(inputs[0].second, {}, {}, start).status().code(),
      StatusCode::kFailedPrecondition);
  KnownStart bad = start;
  bad.covariance(0, 0) = -1;
  auto refused =
      RegisterTrajectoryWithQr(inputs[0].second, observations, {}, bad);
  EXPECT_EQ(refused.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.status().context(), "start");
}

// The defaults lie inside the schemas' ranges; a bad value is named by its
// struct and field (the solver's under "solver"), an angle by its option in
// degrees.
TEST(QrRegistrationTest, OptionsNameTheirBadField) {
  QrRegistrationOptions options;
  EXPECT_TRUE(options.Validate().ok());
  options.keyframe_angle_rad = 0;
  EXPECT_EQ(options.Validate().context(),
            "QrRegistrationOptions.keyframe_angle_deg");
  EXPECT_EQ(options.Validate().message(), "out of range [0.1, 180.0]: 0.0");
  options = QrRegistrationOptions();
  options.solver.sgd_iterations = 0;
  EXPECT_EQ(options.Validate().context(),
            "solver: PoseGraphOptions.sgd_iterations");
  QrPoseOptions pose;
  EXPECT_TRUE(pose.Validate().ok());
  pose.range_sigma_m = 0;  // A zero covariance has no inverse.
  EXPECT_EQ(pose.Validate().context(), "QrPoseOptions.range_sigma_m");
}

TEST(QrRegistrationTest, SameInputsSameResult) {
  const Survey& s = OfficeSurvey();
  const std::vector<OdometryPose> input = DriftingEstimate(s, 3);
  const auto observations = ObservationsOf(s.sightings);
  auto a = RegisterTrajectoryWithQr(input, observations);
  auto b = RegisterTrajectoryWithQr(input, observations);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->building_T_base.size(), b->building_T_base.size());
  for (size_t i = 0; i < a->building_T_base.size(); ++i) {
    EXPECT_EQ(a->building_T_base[i].odom_T_base.x(),
              b->building_T_base[i].odom_T_base.x());
    EXPECT_EQ(a->building_T_base[i].odom_T_base.theta(),
              b->building_T_base[i].odom_T_base.theta());
  }
}

}  // namespace
}  // namespace rfs::slam
