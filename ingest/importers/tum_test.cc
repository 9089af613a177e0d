#include "ingest/importers/tum.h"

#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::FakePng;
using testing::ReadBackBundle;
using testing::WriteFile;

TEST(TumImportTest, Fr1XyzRoundTripsThroughTheReader) {
  RFS_REQUIRE_DATASET(data, "tum-fr1-xyz");
  rfs::testing::TempDir tmp;
  const auto out = tmp.path() / "tum.tar";
  auto summary = ImportTum(data, out);
  ASSERT_TRUE(summary.ok()) << summary.status();

  // 37 RGB and 37 depth images; associate.py's greedy pairing within 20 ms
  // pairs 32 of them (five RGB images lose their nearest depth image to a
  // closer pair and have no other within the window).
  EXPECT_EQ(summary->frames, 32);
  EXPECT_EQ(summary->groundtruth_poses, 221);
  EXPECT_EQ(summary->skipped_count(), 5 + 5 + 1);  // + accelerometer.txt.
  ASSERT_GE(summary->skipped.size(), 2u);
  EXPECT_EQ(summary->skipped[0].examples,
            (std::vector<std::string>{"rgb.txt:6",
                                      "rgb.txt:15",
                                      "rgb.txt:18",
                                      "rgb.txt:27",
                                      "rgb.txt:35"}));

  auto back = ReadBackBundle(out);
  ASSERT_TRUE(back.status.ok()) << back.status;
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.report.warning_count(), 0) << back.report.ToString();
  EXPECT_EQ(back.stats->Of<streams::Frames>().records, 32);
  EXPECT_EQ(back.stats->Of<streams::GroundTruth>().records, 221);
  ASSERT_EQ(back.sink.Of<streams::Frames>().size(), 32u);
  EXPECT_EQ(back.sink.Of<streams::Frames>()[0].t.ns(), 1305031102175304000);
  EXPECT_EQ(back.sink.Of<streams::Frames>()[31].t.ns(), 1305031103375327000);
  EXPECT_TRUE(back.sink.Of<streams::Frames>()[0].rgb_ref.ends_with(".png"));
  EXPECT_EQ(back.sink.blobs.size(), 64u);

  // groundtruth.txt line 4: 1305031101.6658 1.4279 0.6362 1.7616 0.6610
  // 0.5868 -0.2994 -0.3594.
  ASSERT_EQ(back.sink.Of<streams::GroundTruth>().size(), 221u);
  const GroundTruthPose& g = back.sink.Of<streams::GroundTruth>()[0];
  EXPECT_EQ(g.t.ns(), 1305031101665800000);
  EXPECT_EQ(g.reference_T_body.translation().x(), 1.4279);
  EXPECT_EQ(g.reference_T_body.translation().y(), 0.6362);
  EXPECT_EQ(g.reference_T_body.translation().z(), 1.7616);
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(-0.3594, 0.6610, 0.5868, -0.2994).normalized();
  EXPECT_NEAR(g.reference_T_body.rotation().angularDistance(q), 0.0, 1e-9);

  const Manifest& m = back.sink.manifest;
  EXPECT_EQ(m.survey_id.value(), "tum-fr1-xyz");
  EXPECT_EQ(m.created_by, "rfsurvey import tum");
  EXPECT_EQ(m.start_time.ns(), 1305031101665800000);
  ASSERT_TRUE(m.rgbd.has_value());
  EXPECT_EQ(m.rgbd->rgb.fx, 517.3);
  EXPECT_EQ(m.rgbd->rgb.cy, 255.3);
  EXPECT_EQ(m.rgbd->rgb.distortion.k3, 1.1633);
  EXPECT_EQ(m.rgbd->rgb.width_px, 640);
  EXPECT_EQ(m.rgbd->rgb.height_px, 480);
  EXPECT_TRUE(m.rgbd->depth_registered);
  EXPECT_EQ(m.rgbd->depth_scale_m_per_unit, 1.0 / 5000.0);
  ASSERT_TRUE(m.groundtruth.has_value());
  EXPECT_EQ(m.groundtruth->frame, "world");
  EXPECT_EQ(m.groundtruth->body, "camera");
  EXPECT_EQ(m.groundtruth->source, "motion capture");
}

// A small sequence folder with valid list files and image headers.
class TumSyntheticTest : public ::testing::Test {
 protected:
  void MakeSequence(const std::string& name) {
    dir_ = tmp_.path() / name;
    WriteFile(dir_ / "rgb.txt",
              "# color images\n"
              "10.000 rgb/a.png\n"
              "10.033 rgb/b.png\n");
    WriteFile(dir_ / "depth.txt",
              "# depth maps\n"
              "10.005 depth/a.png\n"
              "10.040 depth/b.png\n");
    WriteFile(dir_ / "groundtruth.txt",
              "# timestamp tx ty tz qx qy qz qw\n"
              "9.99 1 2 3 0 0 0 1\n"
              "10.01 1 2 3 0 0 0 1\n");
    for (const char* f : {"rgb/a.png", "rgb/b.png"})
      WriteFile(dir_ / f, FakePng(640, 480, 8, 2));
    for (const char* f : {"depth/a.png", "depth/b.png"})
      WriteFile(dir_ / f, FakePng(640, 480, 16, 0));
  }
  StatusOr<ImportSummary> Import(TumImportOptions options = {}) {
    return ImportTum(dir_, tmp_.path() / "out.tar", options);
  }

  rfs::testing::TempDir tmp_;
  std::filesystem::path dir_;
};

TEST_F(TumSyntheticTest, DetectsThePresetFromTheFolderName) {
  MakeSequence("rgbd_dataset_freiburg2_desk");
  auto summary = Import();
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->frames, 2);
  EXPECT_EQ(summary->groundtruth_poses, 2);
  EXPECT_EQ(summary->manifest.rgbd->rgb.fx, 520.9);
  EXPECT_EQ(summary->manifest.start_time.ns(), 9'990'000'000);
  auto back = ReadBackBundle(tmp_.path() / "out.tar");
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
}

TEST_F(TumSyntheticTest, ExplicitPresetWins) {
  MakeSequence("seq-fr1");
  TumImportOptions options;
  options.preset = TumPreset::kFreiburg3;
  auto summary = Import(options);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->manifest.rgbd->rgb.fx, 535.4);
  EXPECT_TRUE(summary->manifest.rgbd->rgb.distortion.IsZero());
}

TEST_F(TumSyntheticTest, UndetectablePresetIsAnError) {
  MakeSequence("desk");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(summary.status().message().find("preset"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(tmp_.path() / "out.tar"));
}

TEST_F(TumSyntheticTest, MissingRgbListIsNotFound) {
  MakeSequence("freiburg1_desk");
  std::filesystem::remove(dir_ / "rgb.txt");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kNotFound);
  EXPECT_TRUE(summary.status().context().ends_with("rgb.txt"))
      << summary.status();
}

TEST_F(TumSyntheticTest, TruncatedGroundTruthLineNamesFileAndLine) {
  MakeSequence("freiburg1_desk");
  WriteFile(dir_ / "groundtruth.txt",
            "# ground truth\n"
            "9.99 1 2 3 0 0 0 1\n"
            "10.01 1 2 3 0 0\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(summary.status().context(), "groundtruth.txt:3");
  EXPECT_NE(summary.status().message().find("truncated"), std::string::npos);
  EXPECT_FALSE(std::filesystem::exists(tmp_.path() / "out.tar"));
}

TEST_F(TumSyntheticTest, NonNumericTimestampNamesTheField) {
  MakeSequence("freiburg1_desk");
  WriteFile(dir_ / "depth.txt",
            "# depth maps\n"
            "10.005 depth/a.png\n"
            "10.O40 depth/b.png\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "depth.txt:3: timestamp");
}

TEST_F(TumSyntheticTest, ListEntryLeavingTheFolderIsRefused) {
  MakeSequence("freiburg1_desk");
  WriteFile(dir_ / "rgb.txt", "10.000 ../../etc/passwd\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "rgb.txt:1: filename");
}

TEST_F(TumSyntheticTest, GroundTruthOutOfOrderIsRefused) {
  MakeSequence("freiburg1_desk");
  WriteFile(dir_ / "groundtruth.txt",
            "10.01 1 2 3 0 0 0 1\n"
            "9.99 1 2 3 0 0 0 1\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "groundtruth.txt:2: timestamp");
}

TEST(TumPresetTest, ParsesNamesBothWays) {
  for (TumPreset p : {TumPreset::kAuto,
                      TumPreset::kFreiburg1,
                      TumPreset::kFreiburg2,
                      TumPreset::kFreiburg3}) {
    auto parsed = ParseTumPreset(TumPresetName(p));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, p);
  }
  EXPECT_FALSE(ParseTumPreset("fr4").ok());
}

}  // namespace
}  // namespace rfs::ingest
