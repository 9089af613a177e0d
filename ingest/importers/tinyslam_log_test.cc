#include "ingest/importers/tinyslam_log.h"

#include <gtest/gtest.h>

#include "core/angle.h"
#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::ReadBackBundle;
using testing::WriteFile;

struct ExpectedRun {
  const char* file;
  int64_t scans;
  int64_t first_us;
  int64_t first_left, first_right;
  int64_t error_codes;
};

void PrintTo(const ExpectedRun& run, std::ostream* os) { *os << run.file; }

class TinySlamRealTest : public ::testing::TestWithParam<ExpectedRun> {};

TEST_P(TinySlamRealTest, RoundTripsThroughTheReader) {
  RFS_REQUIRE_DATASET(data, "laser2d-tinyslam-mines");
  const ExpectedRun& run = GetParam();
  rfs::testing::TempDir tmp;
  const auto out = tmp.path() / "run.tar";
  auto summary = ImportTinySlamLog(data / run.file, out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->scans, run.scans);
  EXPECT_EQ(summary->wheel_encoder_samples, run.scans);
  EXPECT_EQ(summary->adjusted_count(), run.error_codes);

  auto back = ReadBackBundle(out);
  ASSERT_TRUE(back.status.ok()) << back.status;
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.stats->Of<streams::Scans>().records, run.scans);
  EXPECT_EQ(back.stats->Of<streams::WheelEncoders>().records, run.scans);
  const WheelEncoderSample& w = back.sink.Of<streams::WheelEncoders>()[0];
  EXPECT_EQ(w.t.ns(), run.first_us * 1000);
  EXPECT_EQ(w.left_ticks, run.first_left);
  EXPECT_EQ(w.right_ticks, run.first_right);
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  ASSERT_EQ(s.ranges_m.size(), 682u);
  EXPECT_EQ(s.angle_min_rad, DegToRad(-120.0));
  EXPECT_DOUBLE_EQ(s.angle_min_rad + 681 * s.angle_increment_rad,
                   DegToRad(120.0));
  EXPECT_EQ(s.max_range_m, 5.6);
  const Manifest& m = back.sink.manifest;
  ASSERT_TRUE(m.wheels.has_value());
  EXPECT_EQ(m.wheels->ticks_per_turn, 2000);
  EXPECT_EQ(m.wheels->wheel_radius_m, 0.077);
  EXPECT_EQ(m.wheels->half_axle_m, 0.165);
  ASSERT_TRUE(m.laser.has_value());
  EXPECT_EQ(m.laser->base_T_laser.x(), 0.145);
  EXPECT_EQ(m.start_time.ns(), run.first_us * 1000);
}

INSTANTIATE_TEST_SUITE_P(
    Mines,
    TinySlamRealTest,
    ::testing::Values(
        ExpectedRun{"exp1.dat.gz", 756, 212387282, 29221, 25178, 14375},
        ExpectedRun{"exp2.dat.gz", 641, 361431443, 234835, 231727, 10789}),
    [](const ::testing::TestParamInfo<ExpectedRun>& info) {
      return std::string(info.param.file).substr(0, 4);  // "exp1".
    });

TEST(TinySlamImportTest, Exp1RangesAndTravel) {
  RFS_REQUIRE_DATASET(data, "laser2d-tinyslam-mines");
  rfs::testing::TempDir tmp;
  auto summary = ImportTinySlamLog(data / "exp1.dat.gz", tmp.path() / "a.tar");
  ASSERT_TRUE(summary.ok()) << summary.status();
  auto back = ReadBackBundle(tmp.path() / "a.tar");
  const Scan2d& s = back.sink.Of<streams::Scans>()[0];
  // Line 1, fields 25 + 174 and 25 + 359: 2229 and 3461 mm; field 25 + 334
  // is the error code 7, written as no return.
  EXPECT_EQ(s.ranges_m[174], 2.229f);
  EXPECT_EQ(s.ranges_m[359], 3.461f);
  EXPECT_EQ(s.ranges_m[334], 0.0f);
  EXPECT_EQ(s.ranges_m[0], 0.0f);
  // Travel the PROVENANCE states: 44.2 m left, 44.8 m right.
  const auto& first = back.sink.Of<streams::WheelEncoders>().front();
  const auto& last = back.sink.Of<streams::WheelEncoders>().back();
  const double m_per_tick = 2 * 3.141592653589793 * 0.077 / 2000;
  EXPECT_NEAR((last.left_ticks - first.left_ticks) * m_per_tick, 44.2, 0.05);
  EXPECT_NEAR((last.right_ticks - first.right_ticks) * m_per_tick, 44.8, 0.05);
  EXPECT_NEAR((last.t - first.t).seconds(), 74.6, 0.05);
}

std::string Line(int64_t us, int64_t left, int64_t right, int fields = 707) {
  std::string s = std::to_string(us) + " 0 " + std::to_string(left) + " " +
                  std::to_string(right);
  for (int i = 5; i <= fields; ++i) s += i == 30 ? " 1500" : " 0";
  return s + "\n";
}

// Imports `log` as exp9.dat from a fresh folder; the import's status.
Status ImportLogText(const std::string& log) {
  rfs::testing::TempDir tmp;
  WriteFile(tmp.path() / "exp9.dat", log);
  return ImportTinySlamLog(tmp.path() / "exp9.dat", tmp.path() / "out.tar")
      .status();
}

TEST(TinySlamImportTest, TruncatedLineNamesItsLine) {
  const Status status = ImportLogText(Line(1000, 1, 2) + Line(2000, 3, 4, 400) +
                                      Line(3000, 5, 6));
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.context(), "exp9.dat:2");
  EXPECT_NE(status.message().find("truncated"), std::string::npos);
}

TEST(TinySlamImportTest, NonNumericEncoderNamesTheField) {
  std::string bad = Line(2000, 3, 4);
  bad.replace(bad.find(" 3 "), 3, " 3x ");
  const Status status = ImportLogText(Line(1000, 1, 2) + bad);
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.context(), "exp9.dat:2: left_count");
}

TEST(TinySlamImportTest, TimeGoingBackIsRefused) {
  const Status status = ImportLogText(Line(2000, 1, 2) + Line(1000, 3, 4));
  ASSERT_FALSE(status.ok());
  EXPECT_EQ(status.context(), "exp9.dat:2: timestamp_us");
}

TEST(TinySlamImportTest, SmallLogRoundTrips) {
  rfs::testing::TempDir tmp;
  WriteFile(tmp.path() / "exp9.dat", Line(1000, 1, 2) + Line(2000, 3, 4));
  auto summary =
      ImportTinySlamLog(tmp.path() / "exp9.dat", tmp.path() / "out.tar");
  ASSERT_TRUE(summary.ok()) << summary.status();
  auto back = ReadBackBundle(tmp.path() / "out.tar");
  ASSERT_TRUE(back.report.ok()) << back.report.ToString();
  ASSERT_EQ(back.sink.Of<streams::Scans>().size(), 2u);
  EXPECT_EQ(back.sink.Of<streams::Scans>()[1].ranges_m[5], 1.5f);  // Field 30.
  EXPECT_EQ(back.sink.Of<streams::WheelEncoders>()[1].right_ticks, 4);
}

}  // namespace
}  // namespace rfs::ingest
