#include "fingerprint/tracker.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "fingerprint/map_builder.h"
#include "fingerprint/testing/synthetic.h"

namespace rfs::fingerprint {
namespace {

const Time kT0 = Time::FromSeconds(1'336'989'600);
// A slow walk (a person stopping to look, or the robot re-driving the
// route at 0.23 m/s): at 1 m/s and 1 Hz the random-walk motion model lags
// and the gain shrinks to about 5 % (docs/algorithms.md).
constexpr double kSpeed = 0.5;

class TrackerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    radio_ = testing::RandomRadio(15, 60, 6, 21);
    radio_.noise_std_db = 8;  // Noisy single scans: room for smoothing.
    radio_.sensitivity_dbm = -85;
    const auto survey =
        testing::StraightPath({0, 1.2}, {60, 1.2}, 0.23, kT0, 10);
    map_ =
        BuildFingerprintMap(survey, testing::ScansAlong(radio_, survey, 1, 1))
            ->map;
    // A person walking the corridor at 1 m/s the next day, one scan a second.
    walk_ = testing::StraightPath(
        {2, 1.2}, {58, 1.2}, kSpeed, kT0 + Duration::FromSeconds(86400), 10);
    scans_ = testing::ScansAlong(radio_, walk_, 1, 77);
  }
  Eigen::Vector2d TruthAt(Time t) const {
    return Eigen::Vector2d(2 + kSpeed * (t - walk_.front().t).seconds(), 1.2);
  }
  testing::SyntheticRadio radio_;
  FingerprintMap map_;
  std::vector<StampedPose2d> walk_;
  std::vector<WifiScan> scans_;
};

TEST_F(TrackerTest, SmoothingOverTimeBeatsIndependentWindows) {
  auto localizer = Localizer::Create(map_);
  ASSERT_TRUE(localizer.ok());
  auto tracker = Tracker::Create(*localizer);
  ASSERT_TRUE(tracker.ok());
  double alone = 0, tracked = 0;
  for (const WifiScan& scan : scans_) {
    auto a = localizer->Locate({scan}, Method::kKl);
    auto b = tracker->Update({scan});
    ASSERT_TRUE(a.ok() && b.ok());
    alone += (a->position_m - TruthAt(scan.t)).norm();
    tracked += (b->position_m - TruthAt(scan.t)).norm();
  }
  alone /= scans_.size();
  tracked /= scans_.size();
  std::printf(
      "single windows %.3f m, tracked %.3f m (mean error)\n", alone, tracked);
  EXPECT_LT(tracked, 0.85 * alone);
}

TEST_F(TrackerTest, HorusTracksToo) {
  auto localizer = Localizer::Create(map_);
  TrackerOptions options;
  options.method = Method::kHorus;
  auto tracker = Tracker::Create(*localizer, options);
  double tracked = 0;
  for (const WifiScan& scan : scans_) {
    auto b = tracker->Update({scan});
    ASSERT_TRUE(b.ok());
    tracked += (b->position_m - TruthAt(scan.t)).norm();
  }
  EXPECT_LT(tracked / scans_.size(), 3.0);
}

TEST_F(TrackerTest, WindowsOutOfOrderAreRefusedAndTheTrackKept) {
  auto tracker = Tracker::Create(*Localizer::Create(map_));
  ASSERT_TRUE(tracker->Update({scans_[10]}).ok());
  auto late = tracker->Update({scans_[5]});
  EXPECT_EQ(late.status().code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(tracker->Update({scans_[11]}).ok());
  tracker->Reset();
  EXPECT_TRUE(tracker->Update({scans_[5]}).ok());
  TrackerOptions bad;
  bad.reset_fraction = 0;
  EXPECT_EQ(Tracker::Create(*Localizer::Create(map_), bad).status().context(),
            "reset_fraction");
}

}  // namespace
}  // namespace rfs::fingerprint
