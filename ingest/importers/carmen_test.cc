#include "ingest/importers/carmen.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <numbers>
#include <sstream>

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
  EXPECT_EQ(back.stats->Of<streams::Scans>().records, 910);
  EXPECT_EQ(back.stats->Of<streams::OdometryPoses>().records, 910);
  EXPECT_EQ(back.stats->Of<streams::GroundTruth>().records, 0);

  // Line 175: FLASER 180 1.09 1.08 ... 1.23 0.600266 -0.0320327 -0.354665
  // 0.600266 -0.0320327 -0.354665 32.9068 pippo 32.9068.
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  EXPECT_EQ(s.t.ns(), 32'906'800'000);
  ASSERT_EQ(s.ranges_m.size(), 180u);
  EXPECT_EQ(s.ranges_m[0], 1.09f);
  EXPECT_EQ(s.ranges_m[1], 1.08f);
  EXPECT_EQ(s.ranges_m[179], 1.23f);
  EXPECT_EQ(s.angle_min_rad, -std::numbers::pi / 2);
  EXPECT_EQ(s.angle_increment_rad, std::numbers::pi / 180);
  EXPECT_EQ(s.max_range_m, 80.0);
  const OdometryPose& o = back.sink.Of<streams::OdometryPoses>()[0];
  EXPECT_EQ(o.t.ns(), 32'906'800'000);
  EXPECT_EQ(o.odom_T_base.x(), 0.600266);
  EXPECT_EQ(o.odom_T_base.y(), -0.0320327);
  EXPECT_EQ(o.odom_T_base.theta(), -0.354665);
  // The retimed scan sits 1 us after its predecessor (940.654 s).
  EXPECT_EQ(back.sink.Of<streams::Scans>()[295].t.ns(), 940'654'001'000);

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
  EXPECT_EQ(back.stats->Of<streams::Scans>().records, 910);
  EXPECT_EQ(back.stats->Of<streams::OdometryPoses>().records, 910);
  EXPECT_EQ(back.stats->Of<streams::GroundTruth>().records, 910);
  const Rigid2d g =
      back.sink.Of<streams::GroundTruth>()[0].reference_T_body.ToRigid2();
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
  ASSERT_EQ(back.sink.Of<streams::GroundTruth>().size(),
            910u);  // Implied by perturbation.
  ASSERT_EQ(back.sink.Of<streams::OdometryPoses>().size(), 910u);
  const OdometryNoiseModel model;
  // Normalised residuals of every step: (noisy - reference) / sigma should
  // be standard normal, per component.
  std::vector<double> z_trans, z_rot;
  for (size_t k = 1; k < 910; ++k) {
    const Rigid2d ref_prev =
        back.sink.Of<streams::GroundTruth>()[k - 1].reference_T_body.ToRigid2();
    const Rigid2d ref =
        back.sink.Of<streams::GroundTruth>()[k].reference_T_body.ToRigid2();
    const Rigid2d ref_delta = ref_prev.inverse() * ref;
    const Rigid2d odo_delta =
        back.sink.Of<streams::OdometryPoses>()[k - 1].odom_T_base.inverse() *
        back.sink.Of<streams::OdometryPoses>()[k].odom_T_base;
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
  const Rigid2d first =
      back.sink.Of<streams::OdometryPoses>().front().odom_T_base;
  EXPECT_NEAR(first.x(), 0.600266, 1e-12);
  const Rigid2d last_odo =
      back.sink.Of<streams::OdometryPoses>().back().odom_T_base;
  const Rigid2d last_ref =
      back.sink.Of<streams::GroundTruth>().back().reference_T_body.ToRigid2();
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
  const Rigid2d g =
      back.sink.Of<streams::GroundTruth>()[0].reference_T_body.ToRigid2();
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

// Freiburg 079: 4791 FLASER scans of 360 beams, its laser 0.04 m behind the
// base (PARAM robot_frontlaser_offset -0.04), the ipc clock orders them.
TEST(CarmenFreiburgTest, ImportsWithItsMountingAndClock) {
  const auto dir = rfs::testing::FindDataset("laser2d-carmen-corrected");
  if (dir.empty()) GTEST_FAIL() << "dataset laser2d-carmen-corrected absent";
  rfs::testing::TempDir tmp;
  CarmenImportOptions options;
  options.reference_poses = true;
  auto summary = ImportCarmen(
      dir / "freiburg-079-corrected.log.gz", tmp.path() / "fr079.tar", options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 4791);
  EXPECT_EQ(summary->odometry_poses, 4791);
  EXPECT_EQ(summary->adjusted_count(), 0);
  EXPECT_EQ(summary->manifest.laser->base_T_laser.x(), -0.04);
  auto back = ReadBackBundle(tmp.path() / "fr079.tar");
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  EXPECT_EQ(s.ranges_m.size(), 360u);
  EXPECT_EQ(s.angle_increment_rad, std::numbers::pi / 360);
  EXPECT_EQ(s.t.ns(), 227'623'000);
  EXPECT_EQ(back.sink.Of<streams::Scans>().back().t.ns(), 1'061'500'000'000);
}

// Real lines of the Intel log (its FLASER messages from line 175 on), for
// rewriting into the other forms CARMEN logs take.
struct RealFlaser {
  std::vector<std::string> ranges;  // As written.
  std::string pose;                 // "x y theta".
  std::string odom;                 // "odom_x odom_y odom_theta".
  std::string ipc;
};

std::vector<RealFlaser> IntelFlasers(const std::filesystem::path& log,
                                     size_t count) {
  std::vector<RealFlaser> out;
  gzFile f = gzopen(log.c_str(), "rb");
  if (f == nullptr) return out;
  char buffer[1 << 16];
  while (out.size() < count && gzgets(f, buffer, sizeof(buffer)) != nullptr) {
    std::istringstream in(buffer);
    std::string type;
    in >> type;
    if (type != "FLASER") continue;
    int n = 0;
    in >> n;
    RealFlaser m;
    m.ranges.resize(static_cast<size_t>(n));
    for (auto& r : m.ranges) in >> r;
    std::string v[6];
    for (auto& x : v) in >> x;
    m.pose = v[0] + " " + v[1] + " " + v[2];
    m.odom = v[3] + " " + v[4] + " " + v[5];
    in >> m.ipc;
    out.push_back(m);
  }
  gzclose(f);
  return out;
}

std::string Join(const std::vector<std::string>& v) {
  std::string out;
  for (const std::string& x : v) out += (out.empty() ? "" : " ") + x;
  return out;
}

class CarmenFormsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto dir = rfs::testing::FindDataset("laser2d-carmen-corrected");
    if (dir.empty()) GTEST_FAIL() << "dataset laser2d-carmen-corrected absent";
    lines_ = IntelFlasers(dir / "intel-corrected.log.gz", 4);
    ASSERT_EQ(lines_.size(), 4u);
    ASSERT_EQ(lines_[0].ranges.size(), 180u);
    ASSERT_EQ(lines_[0].ipc, "32.9068");
  }
  StatusOr<ImportSummary> Import(const std::string& text,
                                 const CarmenImportOptions& options = {}) {
    WriteFile(tmp_.path() / "forms.log", text);
    return ImportCarmen(
        tmp_.path() / "forms.log", tmp_.path() / "forms.tar", options);
  }
  testing::ReadBack Back() { return ReadBackBundle(tmp_.path() / "forms.tar"); }
  std::string Flaser(size_t k, const std::string& tail) const {
    const RealFlaser& m = lines_[k];
    return "FLASER 180 " + Join(m.ranges) + " " + m.pose + " " + m.odom + " " +
           tail + "\n";
  }

  std::vector<RealFlaser> lines_;
  rfs::testing::TempDir tmp_;
};

// CARMEN logs written with %g carry times like 1.13486e+09: six digits,
// the same stamp for hours of messages. They are read exactly, and the scans
// take the order of the file at rate_hz, with a note naming their lines.
TEST_F(CarmenFormsTest, ExponentTimesThatRepeatTakeTheFileOrder) {
  std::string text;
  for (size_t k = 0; k < 4; ++k) {
    text += Flaser(k, "1.13486e+09 nohost 1.13486e+09");
  }
  CarmenImportOptions options;
  options.rate_hz = 4.0;
  auto summary = Import(text, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  ASSERT_EQ(summary->adjusted.size(), 1u);
  EXPECT_EQ(summary->adjusted[0].count, 4);
  EXPECT_NE(summary->adjusted[0].reason.find("order of the file at 4"),
            std::string::npos)
      << summary->adjusted[0].reason;
  EXPECT_NE(summary->adjusted[0].reason.find("repeats or goes back at 3 of 4"),
            std::string::npos);
  EXPECT_EQ(summary->adjusted[0].examples[0], "forms.log:1");
  auto back = Back();
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  ASSERT_EQ(back.sink.Of<streams::Scans>().size(), 4u);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[0].t.ns(),
            1'134'860'000'000'000'000);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[3].t.ns(),
            1'134'860'000'750'000'000);
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[3].t.ns(),
            1'134'860'000'750'000'000);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[1].ranges_m[0],
            std::stof(lines_[1].ranges[0]));
}

// A finer exponent form orders the scans by itself; zeros everywhere do not,
// and a clock asked for that does not order the scans is refused.
TEST_F(CarmenFormsTest, ExponentTimesThatOrderAreUsedAndZerosAreNot) {
  std::string text;
  for (size_t k = 0; k < 3; ++k) {
    text += Flaser(k, "1.1348600" + std::to_string(k) + "e+09 h 0");
  }
  auto summary = Import(text);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->adjusted_count(), 0);
  EXPECT_EQ(Back().sink.Of<streams::Scans>()[2].t.ns(),
            1'134'860'020'000'000'000);

  std::string zeros;
  for (size_t k = 0; k < 3; ++k) zeros += Flaser(k, "0 h 0");
  summary = Import(zeros);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->adjusted_count(), 3);
  EXPECT_EQ(Back().sink.Of<streams::Scans>()[2].t.ns(),
            400'000'000);  // 5 Hz from 0.

  CarmenImportOptions ipc;
  ipc.clock = CarmenClock::kIpc;
  summary = Import(zeros, ipc);
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(summary.status().message().find("ipc_timestamp repeats"),
            std::string::npos);
}

// Old logs end their lines with "ipc_timestamp host" or "ipc_timestamp".
TEST_F(CarmenFormsTest, OldTailsAreAccepted) {
  auto summary =
      Import(Flaser(0, lines_[0].ipc + " pippo") + Flaser(1, lines_[1].ipc));
  ASSERT_TRUE(summary.ok()) << summary.status();
  auto back = Back();
  ASSERT_EQ(back.sink.Of<streams::Scans>().size(), 2u);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[0].t.ns(), 32'906'800'000);
  // A line with a fourth trailing field fits no form: refused at the line.
  summary = Import(Flaser(0, lines_[0].ipc + " h 1 2"));
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "forms.log:1");
}

// ROBOTLASER1 carries its own geometry and both poses.
TEST_F(CarmenFormsTest, RobotLaserMessagesCarryTheirGeometry) {
  std::string text;
  for (size_t k = 0; k < 3; ++k) {
    const RealFlaser& m = lines_[k];
    text += "ROBOTLASER1 0 -1.5708 3.12414 0.0174533 81.9 0.01 0 180 " +
            Join(m.ranges) + " 0 " + m.pose + " " + m.odom +
            " 0 0 0.55 0.055 0.25 " + m.ipc + " pippo " + m.ipc + "\n";
    text += Flaser(k, m.ipc + " pippo " + m.ipc);  // The same scan again.
  }
  CarmenImportOptions options;
  options.reference_poses = true;
  auto summary = Import(text, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 3);
  EXPECT_EQ(summary->skipped_count(), 3);  // The FLASER copies.
  auto back = Back();
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  EXPECT_EQ(s.angle_min_rad, -1.5708);
  EXPECT_EQ(s.angle_increment_rad, 0.0174533);
  EXPECT_EQ(s.max_range_m, 80.0);  // The option's cap below 81.9.
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[0].odom_T_base.x(),
            0.600266);
  EXPECT_NEAR(back.sink.Of<streams::GroundTruth>()[0]
                  .reference_T_body.ToRigid2()
                  .theta(),
              -0.354665,
              1e-12);
  // Asked for the FLASER copies instead, they are imported.
  options.laser = "FLASER";
  summary = Import(text, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(Back().sink.Of<streams::Scans>()[0].angle_increment_rad,
            std::numbers::pi / 180);
}

// RAWLASER1 has no pose: the odometry is the ODOM messages', by their clock,
// or spread between the scans when the times do not order them.
TEST_F(CarmenFormsTest, RawLaserTakesTheOdomMessages) {
  const auto raw = [&](size_t k, const std::string& t) {
    return "RAWLASER1 0 -1.5708 3.14159 0.0174533 81.9 0.01 0 180 " +
           Join(lines_[k].ranges) + " 0 " + t + " pippo " + t + "\n";
  };
  const std::string text = "ODOM 0 0 0 0 0 0 1.0 h 1.0\n" + raw(0, "1.0") +
                           "ODOM 0.5 0 0 0 0 0 1.5 h 1.5\n" + raw(1, "2.0") +
                           "ODOM 1.5 0 0 0 0 0 2.5 h 2.5\n" + raw(2, "3.0");
  auto summary = Import(text);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 3);
  EXPECT_EQ(summary->odometry_poses, 3);
  auto back = Back();
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[1].t.ns(), 1'500'000'000);
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[1].odom_T_base.x(), 0.5);

  // All at 0: scans at 0, 0.2, 0.4 s; the ODOM before the first scan has no
  // time, the others sit halfway between their scans.
  const std::string zeros = "ODOM 0 0 0 0 0 0 0 h 0\n" + raw(0, "0") +
                            "ODOM 0.5 0 0 0 0 0 0 h 0\n" + raw(1, "0") +
                            "ODOM 1.5 0 0 0 0 0 0 h 0\n" + raw(2, "0");
  summary = Import(zeros);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->odometry_poses, 2);
  back = Back();
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[0].t.ns(), 100'000'000);
  EXPECT_EQ(back.sink.Of<streams::OdometryPoses>()[1].t.ns(), 300'000'000);
  // Reference poses need messages that have them.
  CarmenImportOptions reference;
  reference.reference_poses = true;
  summary = Import(text, reference);
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kFailedPrecondition);
}

// A malformed message of the kind imported is refused at its line and
// field; one of a kind not imported only skipped.
TEST_F(CarmenFormsTest, MalformedMessagesAreRefusedOnlyWhenImported) {
  const std::string bad_robot =
      "ROBOTLASER1 0 -1.5708 3.14 0.0175 81.9 0.01 0 180 " +
      Join(lines_[0].ranges) + " 0 " + lines_[0].pose + " x 0 0 0 0 0 0 0 0 " +
      lines_[0].ipc + " h " + lines_[0].ipc + "\n";
  auto summary = Import(bad_robot + Flaser(1, lines_[1].ipc + " h 0"));
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "forms.log:1: robot_pose_x");
  CarmenImportOptions flaser;
  flaser.laser = "FLASER";
  summary = Import(bad_robot + Flaser(1, lines_[1].ipc + " h 0"), flaser);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, 1);
}

// RLASER is the rear laser: it faces backwards from its offset.
TEST_F(CarmenFormsTest, RearLaserFacesBack) {
  std::string text = "PARAM robot_rearlaser_offset 0.2 h 0\n";
  for (size_t k = 0; k < 2; ++k) {
    text += "RLASER 180 " + Join(lines_[k].ranges) + " " + lines_[k].pose +
            " " + lines_[k].odom + " " + lines_[k].ipc + " h 0\n";
  }
  CarmenImportOptions options;
  options.laser = "RLASER";
  auto summary = Import(text, options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->manifest.laser->base_T_laser.x(), -0.2);
  EXPECT_NEAR(std::abs(summary->manifest.laser->base_T_laser.theta()),
              std::numbers::pi,
              1e-12);
}

TEST(CarmenAngleTest, FollowsCarmensGuess) {
  EXPECT_EQ(CarmenAngleIncrementRad(180), std::numbers::pi / 180);
  EXPECT_EQ(CarmenAngleIncrementRad(361), std::numbers::pi / 360);
  EXPECT_EQ(CarmenAngleIncrementRad(401), std::numbers::pi / 720);
  EXPECT_DOUBLE_EQ(CarmenAngleIncrementRad(91), std::numbers::pi / 90);
}

}  // namespace
}  // namespace rfs::ingest
