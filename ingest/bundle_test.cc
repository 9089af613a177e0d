#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/testing/test_env.h"
#include "ingest/bundle_reader.h"
#include "ingest/bundle_writer.h"
#include "ingest/testing/synthetic_bundle.h"
#include "storage/sha256.h"

namespace rfs::ingest {
namespace {

using testing::MakeSyntheticSurvey;
using testing::SyntheticSurvey;
using testing::WriteSyntheticBundle;

std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void ExpectSameSurvey(const SyntheticSurvey& s, const MemorySink& sink) {
  EXPECT_EQ(sink.manifest.survey_id, s.manifest.survey_id);
  EXPECT_EQ(sink.landmarks, s.landmarks);
  EXPECT_EQ(sink.Of<streams::Commands>(), s.commands);
  EXPECT_EQ(sink.Of<streams::Odometry>(), s.odometry);
  EXPECT_EQ(sink.Of<streams::Wifi>(), s.wifi_scans);
  EXPECT_EQ(sink.Of<streams::Sonar>(), s.sonar);
  EXPECT_EQ(sink.Of<streams::WheelEncoders>(), s.wheel_encoders);
  EXPECT_EQ(sink.Of<streams::Scans>(), s.scans);
  ASSERT_EQ(sink.Of<streams::OdometryPoses>().size(), s.odometry_poses.size());
  for (size_t i = 0; i < s.odometry_poses.size(); ++i) {
    EXPECT_EQ(sink.Of<streams::OdometryPoses>()[i].t, s.odometry_poses[i].t);
    EXPECT_EQ(sink.Of<streams::OdometryPoses>()[i].odom_T_base.x(),
              s.odometry_poses[i].odom_T_base.x());
    EXPECT_EQ(sink.Of<streams::OdometryPoses>()[i].odom_T_base.theta(),
              s.odometry_poses[i].odom_T_base.theta());
  }
  ASSERT_EQ(sink.Of<streams::GroundTruth>().size(), s.groundtruth.size());
  for (size_t i = 0; i < s.groundtruth.size(); ++i) {
    EXPECT_EQ(sink.Of<streams::GroundTruth>()[i].t, s.groundtruth[i].t);
    // Rigid3d normalises the quaternion on construction; the text round trip is
    // exact.
    EXPECT_EQ(sink.Of<streams::GroundTruth>()[i].reference_T_body.translation(),
              s.groundtruth[i].reference_T_body.translation());
    EXPECT_EQ(
        sink.Of<streams::GroundTruth>()[i].reference_T_body.rotation().coeffs(),
        s.groundtruth[i].reference_T_body.rotation().coeffs());
  }
  ASSERT_EQ(sink.Of<streams::Frames>().size(), s.frames.size());
  ASSERT_EQ(sink.blobs.size(), 2 * s.frames.size());
  for (size_t i = 0; i < s.frames.size(); ++i) {
    EXPECT_EQ(sink.Of<streams::Frames>()[i].t, s.frames[i].t);
    EXPECT_EQ(sink.blobs[2 * i].member, sink.Of<streams::Frames>()[i].rgb_ref);
    EXPECT_EQ(sink.blobs[2 * i].bytes, s.frames[i].rgb_jpg);
    EXPECT_EQ(sink.blobs[2 * i].sha256,
              storage::Sha256Hex(s.frames[i].rgb_jpg));
    EXPECT_EQ(sink.blobs[2 * i + 1].member,
              sink.Of<streams::Frames>()[i].depth_ref);
    EXPECT_EQ(sink.blobs[2 * i + 1].bytes, s.frames[i].depth_png);
  }
}

class BundleRoundTripTest : public ::testing::TestWithParam<bool> {};

TEST_P(BundleRoundTripTest, WriterThenReaderIsLossless) {
  rfs::testing::TempDir dir;
  const SyntheticSurvey s = MakeSyntheticSurvey({.frames = 7});
  BundleWriterOptions wo;
  wo.zstd = GetParam();
  const auto path = dir.path() / "survey.tar";
  auto manifest = WriteSyntheticBundle(s, path, wo);
  ASSERT_TRUE(manifest.ok()) << manifest.status();
  EXPECT_EQ(manifest->files.size(), 10u + 14u);

  std::filesystem::create_directories(dir.path() / "spool");
  BundleReaderOptions ro;
  ro.spool_dir = dir.path() / "spool";
  ro.batch_size = 3;  // Exercises batch boundaries, wifi scans included.
  MemorySink sink;
  ValidationReport report;
  auto stats = ReadBundle(path, ro, sink, report);
  ASSERT_TRUE(stats.ok()) << stats.status() << "\n" << report.ToString();
  ASSERT_TRUE(report.ok()) << report.ToString();
  EXPECT_EQ(report.warning_count(), 0);
  ExpectSameSurvey(s, sink);
  EXPECT_EQ(stats->compressed, GetParam());
  EXPECT_EQ(stats->bundle_sha256, *storage::Sha256OfFile(path));
  EXPECT_EQ(stats->bundle_bytes, std::filesystem::file_size(path));
  EXPECT_EQ(stats->Of<streams::Frames>().records, 7);
  EXPECT_EQ(stats->Of<streams::Odometry>().records,
            static_cast<int64_t>(s.odometry.size()));
  EXPECT_EQ(stats->Of<streams::Wifi>().records,
            static_cast<int64_t>(s.wifi_scans.size()));
  EXPECT_EQ(stats->Of<streams::Wifi>().distinct, 6);
  EXPECT_EQ(stats->landmarks, 2);
  EXPECT_EQ(stats->members, 1 + 10 + 14);
  EXPECT_NEAR(stats->duration_s(), 10.0, 1e-9);
  EXPECT_NEAR(stats->distance_m,
              s.odometry.back().distance_m - s.odometry.front().distance_m,
              1e-12);
  EXPECT_TRUE(std::filesystem::is_empty(dir.path() / "spool"))
      << "spooled blobs left behind";
}

INSTANTIATE_TEST_SUITE_P(PlainAndZstd, BundleRoundTripTest, ::testing::Bool());

TEST(BundleWriterTest, SameContentGivesSameBytes) {
  rfs::testing::TempDir dir;
  const SyntheticSurvey s = MakeSyntheticSurvey({.frames = 3, .seed = 5});
  ASSERT_TRUE(WriteSyntheticBundle(s, dir.path() / "a.tar").ok());
  ASSERT_TRUE(WriteSyntheticBundle(s, dir.path() / "b.tar").ok());
  EXPECT_EQ(ReadAll(dir.path() / "a.tar"), ReadAll(dir.path() / "b.tar"));
  const SyntheticSurvey other = MakeSyntheticSurvey({.frames = 3, .seed = 6});
  ASSERT_TRUE(WriteSyntheticBundle(other, dir.path() / "c.tar").ok());
  EXPECT_NE(ReadAll(dir.path() / "a.tar"), ReadAll(dir.path() / "c.tar"));
  // Staging is cleaned up: only the three bundles remain.
  int entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 3);
}

TEST(BundleWriterTest, RefusesOutOfOrderTimesAndBadImages) {
  rfs::testing::TempDir dir;
  Manifest m;
  m.survey_id = SurveyId("w");
  auto writer = BundleWriter::Create(dir.path() / "w.tar", m);
  ASSERT_TRUE(writer.ok());
  std::vector<OdometrySample> odo = {{Time::FromNs(10), 0.0},
                                     {Time::FromNs(5), 0.1}};
  Status s = (*writer)->Write<streams::Odometry>(odo);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.context(), "odometry.csv");
  EXPECT_FALSE(
      (*writer)
          ->AddFrame(Time::FromNs(1), "not a jpeg", "jpg", "\x89PNG\r\n\x1a\n")
          .ok());
  EXPECT_FALSE(
      (*writer)
          ->AddFrame(
              Time::FromNs(1), "\xff\xd8\xff", "bmp", "\x89PNG\r\n\x1a\n")
          .ok());
  EXPECT_EQ(
      BundleWriter::Create(dir.path() / "missing" / "w.tar", m).status().code(),
      StatusCode::kNotFound);
  Manifest bad;
  bad.survey_id = SurveyId("has space");
  EXPECT_FALSE(BundleWriter::Create(dir.path() / "x.tar", bad).ok());
}

TEST(BundleReaderTest, ValidatesWithoutSpoolAndReportsMissingFile) {
  rfs::testing::TempDir dir;
  const SyntheticSurvey s = MakeSyntheticSurvey({.frames = 2});
  ASSERT_TRUE(WriteSyntheticBundle(s, dir.path() / "s.tar").ok());
  BundleSink null_sink;
  ValidationReport report;
  auto stats = ReadBundle(dir.path() / "s.tar", {}, null_sink, report);
  ASSERT_TRUE(stats.ok()) << report.ToString();
  EXPECT_TRUE(report.ok());
  EXPECT_EQ(stats->Of<streams::Frames>().records, 2);

  ValidationReport missing;
  auto none = ReadBundle(dir.path() / "nope.tar", {}, null_sink, missing);
  EXPECT_EQ(none.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace rfs::ingest
