#include "ingest/importers/carmen.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <numbers>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::FileBytes;
using testing::ReadBackBundle;
using testing::WriteFile;

const ImportNote* FindNote(const std::vector<ImportNote>& notes,
                           std::string_view starts_with) {
  for (const ImportNote& n : notes)
    if (n.reason.starts_with(starts_with)) return &n;
  return nullptr;
}

class CarmenIntelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto dir = rfs::testing::FindDataset("laser2d-carmen-corrected");
    if (dir.empty()) GTEST_FAIL() << "dataset laser2d-carmen-corrected absent";
    log_ = dir / "intel-corrected.log.gz";
  }
  std::filesystem::path log_;
  rfs::testing::TempDir tmp_;
};

TEST_F(CarmenIntelTest, ScansAndOdometryRoundTripThroughTheReader) {
  const auto out = tmp_.path() / "intel.tar";
  auto summary = ImportCarmen(log_, out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 910);
  EXPECT_EQ(summary->odometry_poses, 910);
  EXPECT_EQ(summary->groundtruth_poses, 0);
  const ImportNote* odom = FindNote(summary->skipped, "ODOM");
  ASSERT_NE(odom, nullptr);
  EXPECT_EQ(odom->count, 14541);
  const ImportNote* neff = FindNote(summary->skipped, "NEFF");
  ASSERT_NE(neff, nullptr);
  EXPECT_EQ(neff->count, 910);
  // Four FLASER messages are stamped a little before their predecessor.
  EXPECT_EQ(summary->adjusted_count(), 4);
  EXPECT_EQ(summary->adjusted[0].examples[0], "intel-corrected.log:5647");

  auto back = ReadBackBundle(out);
  ASSERT_TRUE(back.status.ok()) << back.status;
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.stats->scans, 910);
  EXPECT_EQ(back.stats->odometry_poses, 910);
  EXPECT_EQ(back.stats->groundtruth_poses, 0);

  // Line 175: FLASER 180 1.09 1.08 ... 1.23 0.600266 -0.0320327 -0.354665
  // 0.600266 -0.0320327 -0.354665 32.9068 pippo 32.9068.
  const Scan2d& s = back.sink.scans[0];
  EXPECT_EQ(s.t.ns(), 32'906'800'000);
  ASSERT_EQ(s.ranges_m.size(), 180u);
  EXPECT_EQ(s.ranges_m[0], 1.09f);
  EXPECT_EQ(s.ranges_m[1], 1.08f);
  EXPECT_EQ(s.ranges_m[179], 1.23f);
  EXPECT_EQ(s.angle_min_rad, -std::numbers::pi / 2);
  EXPECT_EQ(s.angle_increment_rad, std::numbers::pi / 180);
  EXPECT_EQ(s.max_range_m, 80.0);
  const OdometryPose& o = back.sink.odometry_poses[0];
  EXPECT_EQ(o.t.ns(), 32'906'800'000);
  EXPECT_EQ(o.odom_T_base.x(), 0.600266);
  EXPECT_EQ(o.odom_T_base.y(), -0.0320327);
  EXPECT_EQ(o.odom_T_base.theta(), -0.354665);
  // The retimed scan sits 1 us after its predecessor (940.654 s).
  EXPECT_EQ(back.sink.scans[295].t.ns(), 940'654'001'000);

  const Manifest& m = back.sink.manifest;
  EXPECT_EQ(m.survey_id.value(), "intel-corrected");
  EXPECT_EQ(m.start_time.ns(), 32'906'800'000);
  ASSERT_TRUE(m.laser.has_value());
  EXPECT_EQ(m.laser->base_T_laser.x(), 0.0);
  EXPECT_FALSE(m.groundtruth.has_value());
}

TEST_F(CarmenIntelTest, ReferencePosesBecomeGroundTruth) {
  const auto out = tmp_.path() / "intel-ref.tar";
  CarmenImportOptions options;
  options.reference_poses = true;
  auto summary = ImportCarmen(log_, out, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  auto back = ReadBackBundle(out);
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.stats->scans, 910);
  EXPECT_EQ(back.stats->odometry_poses, 910);
  EXPECT_EQ(back.stats->groundtruth_poses, 910);
  const Rigid2d g = back.sink.groundtruth[0].reference_T_body.ToRigid2();
  EXPECT_NEAR(g.x(), 0.600266, 1e-12);
  EXPECT_NEAR(g.y(), -0.0320327, 1e-12);
  EXPECT_NEAR(g.theta(), -0.354665, 1e-12);
  ASSERT_TRUE(back.sink.manifest.groundtruth.has_value());
  EXPECT_EQ(back.sink.manifest.groundtruth->frame, "world");
  EXPECT_EQ(back.sink.manifest.groundtruth->body, "base");
  EXPECT_EQ(back.sink.manifest.groundtruth->source, "log reference");
}

TEST_F(CarmenIntelTest, PerturbedOdometryIsDeterministicAndFollowsTheModel) {
  CarmenImportOptions options;
  options.perturb_odometry_seed = 7;
  const auto a = tmp_.path() / "a.tar", b = tmp_.path() / "b.tar",
             c = tmp_.path() / "c.tar";
  ASSERT_TRUE(ImportCarmen(log_, a, options).ok());
  ASSERT_TRUE(ImportCarmen(log_, b, options).ok());
  options.perturb_odometry_seed = 8;
  ASSERT_TRUE(ImportCarmen(log_, c, options).ok());
  EXPECT_EQ(FileBytes(a), FileBytes(b));
  EXPECT_NE(FileBytes(a), FileBytes(c));

  auto back = ReadBackBundle(a);
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  ASSERT_EQ(back.sink.groundtruth.size(), 910u);  // Implied by perturbation.
  ASSERT_EQ(back.sink.odometry_poses.size(), 910u);
  const OdometryNoiseModel model;
  // Normalised residuals of every step: (noisy - reference) / sigma should
  // be standard normal, per component.
  std::vector<double> z_trans, z_rot;
  for (size_t k = 1; k < 910; ++k) {
    const Rigid2d ref_prev =
        back.sink.groundtruth[k - 1].reference_T_body.ToRigid2();
    const Rigid2d ref = back.sink.groundtruth[k].reference_T_body.ToRigid2();
    const Rigid2d ref_delta = ref_prev.inverse() * ref;
    const Rigid2d odo_delta =
        back.sink.odometry_poses[k - 1].odom_T_base.inverse() *
        back.sink.odometry_poses[k].odom_T_base;
    const MotionNoiseStd sigma = NoiseStdFor(model, ref_delta);
    if (sigma.translation_m < 1e-6 || sigma.rotation_rad < 1e-6) continue;
    z_trans.push_back((odo_delta.x() - ref_delta.x()) / sigma.translation_m);
    z_trans.push_back((odo_delta.y() - ref_delta.y()) / sigma.translation_m);
    z_rot.push_back(NormalizeAngle(odo_delta.theta() - ref_delta.theta()) /
                    sigma.rotation_rad);
  }
  ASSERT_GT(z_rot.size(), 800u);
  for (const auto* z : {&z_trans, &z_rot}) {
    double mean = 0, sq = 0;
    for (double v : *z) mean += v;
    mean /= z->size();
    for (double v : *z) sq += (v - mean) * (v - mean);
    const double sd = std::sqrt(sq / (z->size() - 1));
    // About 900 or 1800 samples: the standard errors of the mean and the
    // standard deviation are under 0.035, so these bounds are 4 of them.
    EXPECT_NEAR(mean, 0.0, 0.14);
    EXPECT_NEAR(sd, 1.0, 0.1);
  }
  // The first pose is the reference's own; the last has drifted away.
  const Rigid2d first = back.sink.odometry_poses.front().odom_T_base;
  EXPECT_NEAR(first.x(), 0.600266, 1e-12);
  const Rigid2d last_odo = back.sink.odometry_poses.back().odom_T_base;
  const Rigid2d last_ref =
      back.sink.groundtruth.back().reference_T_body.ToRigid2();
  EXPECT_GT((last_odo.translation() - last_ref.translation()).norm(), 0.05);
}

size_t WordCount(const std::string& words) {
  size_t n = 0;
  bool in_word = false;
  for (char c : words) {
    if (c != ' ' && !in_word) ++n;
    in_word = c != ' ';
  }
  return n;
}

// A FLASER line of 180 beams at 1.5 m unless `ranges` says otherwise.
std::string Flaser(double t, std::string ranges = "") {
  if (ranges.empty()) {
    for (int i = 0; i < 180; ++i) ranges += i == 0 ? "1.5" : " 1.5";
  }
  const auto n = WordCount(ranges);
  return "FLASER " + std::to_string(n) + " " + ranges +
         " 0.1 0.2 0.3 0.1 0.2 0.3 " + std::to_string(t) + " host " +
         std::to_string(t) + "\n";
}

TEST(CarmenSyntheticTest, TruncatedFlaserLineIsRefusedWithItsLine) {
  rfs::testing::TempDir tmp;
  WriteFile(
      tmp.path() / "bad.log",
      "# a comment\n" + Flaser(1.0) + "FLASER 4 1 2 3 4 0.1 0.2 0.3 0.1 0.2\n");
  auto summary = ImportCarmen(tmp.path() / "bad.log", tmp.path() / "out.tar");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(summary.status().context(), "bad.log:3");
  EXPECT_NE(summary.status().message().find("truncated"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "out.tar"));
}

TEST(CarmenSyntheticTest, NonNumericRangeNamesTheBeam) {
  rfs::testing::TempDir tmp;
  WriteFile(tmp.path() / "bad.log", Flaser(1.0) + Flaser(2.0, "1 x 3 4"));
  auto summary = ImportCarmen(tmp.path() / "bad.log", tmp.path() / "out.tar");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "bad.log:2: r2");
}

TEST(CarmenSyntheticTest, GzipLogsAndOtherMessagesAreAccepted) {
  rfs::testing::TempDir tmp;
  const std::string text = "PARAM robot_frontlaser_offset 0.25 nohost 0\n" +
                           Flaser(1.0) +
                           "RLASER 2 1 1 0 0 0 0 0 0 1.5 h 1.5\n" +
                           "ODOM 0 0 0 0 0 0 1.7 h 1.7\n" + Flaser(2.0);
  gzFile f = gzopen((tmp.path() / "small.log.gz").c_str(), "wb");
  ASSERT_NE(f, nullptr);
  gzwrite(f, text.data(), static_cast<unsigned>(text.size()));
  gzclose(f);
  CarmenImportOptions options;
  options.reference_poses = true;
  auto summary = ImportCarmen(
      tmp.path() / "small.log.gz", tmp.path() / "out.tar", options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 2);
  EXPECT_EQ(summary->skipped_count(), 2);  // RLASER and ODOM.
  EXPECT_EQ(summary->manifest.laser->base_T_laser.x(), 0.25);
  auto back = ReadBackBundle(tmp.path() / "out.tar");
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  // FLASER's x y theta is the laser's pose; the ground truth is the base's,
  // 0.25 m behind it along the heading.
  const Rigid2d g = back.sink.groundtruth[0].reference_T_body.ToRigid2();
  EXPECT_NEAR(g.x(), 0.1 - 0.25 * std::cos(0.3), 1e-12);
  EXPECT_NEAR(g.y(), 0.2 - 0.25 * std::sin(0.3), 1e-12);
}

TEST(CarmenSyntheticTest, OutOfOrderScansCanBeSkipped) {
  rfs::testing::TempDir tmp;
  WriteFile(tmp.path() / "o.log", Flaser(2.0) + Flaser(1.5) + Flaser(3.0));
  CarmenImportOptions options;
  options.out_of_order = CarmenOutOfOrder::kSkip;
  auto summary =
      ImportCarmen(tmp.path() / "o.log", tmp.path() / "out.tar", options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 2);
  ASSERT_EQ(summary->skipped.size(), 1u);
  EXPECT_EQ(summary->skipped[0].examples[0], "o.log:2");
}

TEST(CarmenSyntheticTest, TooFewBeamsForTheFormatAreRefused) {
  rfs::testing::TempDir tmp;
  // Four beams over 180 degrees are pi/3 apart; bundles allow 0.5 rad.
  WriteFile(tmp.path() / "few.log", Flaser(1.0, "1 2 3 4"));
  auto summary = ImportCarmen(tmp.path() / "few.log", tmp.path() / "out.tar");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "few.log:1");
  EXPECT_FALSE(std::filesystem::exists(tmp.path() / "out.tar"));
}

TEST(CarmenSyntheticTest, LogWithoutScansIsAnError) {
  rfs::testing::TempDir tmp;
  WriteFile(tmp.path() / "empty.log", "ODOM 0 0 0 0 0 0 1 h 1\n");
  auto summary = ImportCarmen(tmp.path() / "empty.log", tmp.path() / "out.tar");
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
}

TEST(CarmenAngleTest, FollowsCarmensGuess) {
  EXPECT_EQ(CarmenAngleIncrementRad(180), std::numbers::pi / 180);
  EXPECT_EQ(CarmenAngleIncrementRad(361), std::numbers::pi / 360);
  EXPECT_EQ(CarmenAngleIncrementRad(401), std::numbers::pi / 720);
  EXPECT_DOUBLE_EQ(CarmenAngleIncrementRad(91), std::numbers::pi / 90);
}

}  // namespace
}  // namespace rfs::ingest
