#include "ingest/importers/dpslam_log.h"

#include <gtest/gtest.h>

#include <numbers>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::ReadBackBundle;
using testing::WriteFile;

TEST(DpSlamImportTest, Loop5RoundTripsThroughTheReader) {
  RFS_REQUIRE_DATASET(data, "laser2d-dpslam-loop5");
  rfs::testing::TempDir tmp;
  const auto out = tmp.path() / "loop5.tar";
  auto summary = ImportDpSlamLog(data / "loop5.log.gz", out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 551);
  EXPECT_EQ(summary->odometry_poses, 551);
  EXPECT_EQ(summary->skipped_count(), 0);
  EXPECT_EQ(summary->lines_read, 1102);

  auto back = ReadBackBundle(out);
  ASSERT_TRUE(back.status.ok()) << back.status;
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.stats->Of<streams::Scans>().records, 551);
  EXPECT_EQ(back.stats->Of<streams::OdometryPoses>().records, 551);
  EXPECT_EQ(back.stats->Of<streams::GroundTruth>().records, 0);
  // The odometry path the PROVENANCE states: about 56 m.
  EXPECT_NEAR(back.stats->distance_m, 56.08, 0.01);

  // Line 1: Odometry -2.424026 4.800517 2.590948.
  const OdometryPose& o = back.sink.Of<streams::OdometryPoses>()[0];
  EXPECT_EQ(o.t.ns(), 0);
  EXPECT_EQ(o.odom_T_base.x(), -2.424026);
  EXPECT_EQ(o.odom_T_base.y(), 4.800517);
  EXPECT_EQ(o.odom_T_base.theta(), 2.590948);
  // Line 2: Laser 181 0.642000 0.645000 ... (beam 90 is a max reading).
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  ASSERT_EQ(s.ranges_m.size(), 181u);
  EXPECT_EQ(s.ranges_m[0], 0.642f);
  EXPECT_EQ(s.ranges_m[1], 0.645f);
  EXPECT_EQ(s.ranges_m[90], 8.183001f);
  EXPECT_EQ(s.ranges_m[180], 1.264f);
  EXPECT_GE(s.ranges_m[90], s.max_range_m);
  EXPECT_EQ(s.max_range_m, 8.18);
  EXPECT_EQ(s.angle_min_rad, -std::numbers::pi / 2);
  EXPECT_EQ(s.angle_increment_rad, std::numbers::pi / 180);
  // Synthesized at 5 Hz.
  EXPECT_EQ(back.sink.Of<streams::Scans>()[1].t.ns(), 200'000'000);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[550].t.ns(), 110'000'000'000);
  EXPECT_EQ(back.sink.manifest.survey_id.value(), "loop5");
  EXPECT_EQ(back.sink.manifest.created_by, "rfsurvey import dpslam");
}

// "Laser 181 1 1 ... 1" with `count` readings (181 unless a test cuts the
// line short), reading 1 replaced by `second`.
std::string Laser(int count = 181, const std::string& second = "1") {
  std::string s = "Laser 181";
  for (int i = 0; i < count; ++i) s += " " + (i == 1 ? second : "1");
  return s + "\n";
}

class DpSlamSyntheticTest : public ::testing::Test {
 protected:
  StatusOr<ImportSummary> Import(const std::string& text) {
    WriteFile(tmp_.path() / "loop5.log", text);
    return ImportDpSlamLog(tmp_.path() / "loop5.log", tmp_.path() / "out.tar");
  }
  rfs::testing::TempDir tmp_;
};

TEST_F(DpSlamSyntheticTest, TruncatedLaserLineNamesItsLine) {
  auto summary =
      Import("Odometry 0 0 0\n" + Laser() + "Odometry 0.1 0 0\n" + Laser(180));
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:4");
  EXPECT_NE(summary.status().message().find("truncated"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(tmp_.path() / "out.tar"));
}

TEST_F(DpSlamSyntheticTest, NonNumericReadingNamesTheBeam) {
  auto summary = Import("Odometry 0 0 0\n" + Laser(181, "2,5"));
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:2: r_1");
}

TEST_F(DpSlamSyntheticTest, LaserWithoutOdometryIsRefused) {
  auto summary = Import("Odometry 0 0 0\n" + Laser() + Laser());
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:3");
}

TEST_F(DpSlamSyntheticTest, TwoOdometryLinesInARowAreRefused) {
  auto summary = Import("Odometry 0 0 0\nOdometry 1 0 0\n" + Laser());
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:2");
}

TEST_F(DpSlamSyntheticTest, UnknownKeywordIsRefused) {
  auto summary = Import("Odometry 0 0 0\nSonar 2 1 2\n");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:2: keyword");
}

TEST_F(DpSlamSyntheticTest, TooFewBeamsForTheFormatAreRefused) {
  // Three readings over 180 degrees are pi/2 apart; bundles allow 0.5 rad.
  auto summary = Import("Odometry 0 0 0\nLaser 3 1 2 3\n");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "loop5.log:2");
}

TEST_F(DpSlamSyntheticTest, UppercaseKeywordsAndADanglingOdometry) {
  std::string upper = Laser();
  upper.replace(0, 5, "LASER");
  auto summary = Import("ODOMETRY 0 0 0\n" + upper + "ODOMETRY 1 0 0\n");
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 1);
  ASSERT_EQ(summary->skipped.size(), 1u);
  EXPECT_EQ(summary->skipped[0].examples[0], "loop5.log:3");
  auto back = ReadBackBundle(tmp_.path() / "out.tar");
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
}

}  // namespace
}  // namespace rfs::ingest
