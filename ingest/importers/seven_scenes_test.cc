#include "ingest/importers/seven_scenes.h"

#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::FakePng;
using testing::ReadBackBundle;
using testing::WriteFile;

TEST(SevenScenesImportTest, RedKitchenRoundTripsThroughTheReader) {
  RFS_REQUIRE_DATASET(data, "rgbd-7scenes-redkitchen");
  rfs::testing::TempDir tmp;
  const auto out = tmp.path() / "7scenes.tar";
  auto summary = ImportSevenScenes(data, out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->frames, 120);
  EXPECT_EQ(summary->groundtruth_poses, 120);

  auto back = ReadBackBundle(out);
  ASSERT_TRUE(back.status.ok()) << back.status;
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.report.warning_count(), 0) << back.report.ToString();
  EXPECT_EQ(back.stats->Of<streams::Frames>().records, 120);
  EXPECT_EQ(back.stats->Of<streams::GroundTruth>().records, 120);
  ASSERT_EQ(back.sink.Of<streams::Frames>().size(), 120u);
  // 30 Hz from t = 0.
  EXPECT_EQ(back.sink.Of<streams::Frames>()[0].t.ns(), 0);
  EXPECT_EQ(back.sink.Of<streams::Frames>()[1].t.ns(), 33'333'333);
  EXPECT_EQ(back.sink.Of<streams::Frames>()[119].t.ns(), 3'966'666'667);
  EXPECT_TRUE(back.sink.Of<streams::Frames>()[0].rgb_ref.ends_with(".jpg"));

  // frame-000000.pose.txt, camera-to-world.
  ASSERT_EQ(back.sink.Of<streams::GroundTruth>().size(), 120u);
  const Rigid3d& pose =
      back.sink.Of<streams::GroundTruth>()[0].reference_T_body;
  EXPECT_EQ(back.sink.Of<streams::GroundTruth>()[0].t.ns(), 0);
  EXPECT_EQ(pose.translation().x(), -3.404563400000000239e-01);
  EXPECT_EQ(pose.translation().y(), 1.646981800000000065e-02);
  EXPECT_EQ(pose.translation().z(), 2.965691699999999931e-01);
  Eigen::Matrix3d r;
  r << 9.093128999999999795e-01, 2.726222899999999894e-01,
      -3.142243299999999961e-01, -2.724861800000000223e-01,
      9.610497999999999541e-01, 4.527962600000000337e-02,
      3.143392500000000145e-01, 4.444964600000000238e-02,
      9.482093499999999509e-01;
  // KinectFusion's matrix is orthonormal to about 1e-4; the bundle holds the
  // nearest rotation.
  EXPECT_LT((pose.rotation().toRotationMatrix() - r).cwiseAbs().maxCoeff(),
            2e-4);

  const Manifest& m = back.sink.manifest;
  EXPECT_EQ(m.survey_id.value(), "rgbd-7scenes-redkitchen");
  EXPECT_EQ(m.created_by, "rfsurvey import 7scenes");
  ASSERT_TRUE(m.rgbd.has_value());
  EXPECT_FALSE(m.rgbd->depth_registered);
  EXPECT_EQ(m.rgbd->depth.fx, 585.0);
  EXPECT_EQ(m.rgbd->depth.cx, 320.0);
  EXPECT_EQ(m.rgbd->rgb.fx, 525.0);
  EXPECT_EQ(m.rgbd->rgb.width_px, 640);
  EXPECT_EQ(m.rgbd->rgb.height_px, 480);
  EXPECT_EQ(m.rgbd->depth_scale_m_per_unit, 0.001);
  ASSERT_TRUE(m.groundtruth.has_value());
  EXPECT_EQ(m.groundtruth->source, "KinectFusion");
  EXPECT_EQ(m.groundtruth->body, "camera");
}

std::string FakeJpeg(int width, int height) {
  std::string b = "\xff\xd8";
  b += std::string("\xff\xe0\x00\x04\x00\x00", 6);  // A short APP0.
  b += std::string("\xff\xc0\x00\x11\x08", 5);
  b.push_back(static_cast<char>(height >> 8));
  b.push_back(static_cast<char>(height & 0xff));
  b.push_back(static_cast<char>(width >> 8));
  b.push_back(static_cast<char>(width & 0xff));
  b += std::string(10, '\0');
  return b;
}

constexpr const char* kIdentityPose = "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n";

class SevenScenesSyntheticTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = tmp_.path() / "seq-01";
    for (const char* stem : {"frame-000000", "frame-000001", "frame-000002"}) {
      WriteFile(dir_ / (std::string(stem) + ".color.jpg"), FakeJpeg(640, 480));
      WriteFile(dir_ / (std::string(stem) + ".depth.png"),
                FakePng(640, 480, 16, 0));
      WriteFile(dir_ / (std::string(stem) + ".pose.txt"), kIdentityPose);
    }
  }
  StatusOr<ImportSummary> Import() {
    return ImportSevenScenes(dir_, tmp_.path() / "out.tar");
  }

  rfs::testing::TempDir tmp_;
  std::filesystem::path dir_;
};

TEST_F(SevenScenesSyntheticTest, DocumentedDepthIntrinsicsWithoutTheFile) {
  auto summary = Import();
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->frames, 3);
  EXPECT_EQ(summary->manifest.rgbd->depth.fx, 585.0);
  EXPECT_EQ(summary->adjusted_count(), 1);
  auto back = ReadBackBundle(tmp_.path() / "out.tar");
  EXPECT_TRUE(back.report.ok()) << back.report.ToString();
  EXPECT_EQ(back.sink.Of<streams::GroundTruth>().size(), 3u);
  EXPECT_EQ(back.sink.Of<streams::GroundTruth>()[2]
                .reference_T_body.translation()
                .x(),
            0.5);
}

TEST_F(SevenScenesSyntheticTest, NonNumericPoseValueNamesFileLineAndField) {
  WriteFile(dir_ / "frame-000001.pose.txt",
            "1 0 0 0.5\n0 one 0 0\n0 0 1 0\n0 0 0 1\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(summary.status().context(), "frame-000001.pose.txt:2: m11");
}

TEST_F(SevenScenesSyntheticTest, TruncatedPoseIsRefused) {
  WriteFile(dir_ / "frame-000002.pose.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "frame-000002.pose.txt:3");
  EXPECT_NE(summary.status().message().find("truncated"), std::string::npos);
}

TEST_F(SevenScenesSyntheticTest, PoseThatIsNotARotationIsRefused) {
  WriteFile(dir_ / "frame-000000.pose.txt",
            "2 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "frame-000000.pose.txt:1-3");
}

TEST_F(SevenScenesSyntheticTest, InvalidPoseKeepsTheFrameWithoutGroundTruth) {
  WriteFile(dir_ / "frame-000001.pose.txt",
            "-inf -inf -inf -inf\n-inf -inf -inf -inf\n"
            "-inf -inf -inf -inf\n0 0 0 1\n");
  std::filesystem::remove(dir_ / "frame-000002.depth.png");
  auto summary = Import();
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->frames, 2);
  EXPECT_EQ(summary->groundtruth_poses, 1);
  EXPECT_EQ(summary->skipped_count(), 2);
}

TEST_F(SevenScenesSyntheticTest, EightBitDepthIsRefused) {
  WriteFile(dir_ / "frame-000001.depth.png", FakePng(640, 480, 8, 0));
  auto summary = Import();
  ASSERT_FALSE(summary.ok());
  EXPECT_EQ(summary.status().context(), "frame-000001.depth.png");
}

}  // namespace
}  // namespace rfs::ingest
