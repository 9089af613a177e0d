#include "ingest/importers/ujiindoorloc.h"

#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::WriteFile;

constexpr const char* kHeader =
    "WAP001,WAP002,WAP003,LONGITUDE,LATITUDE,FLOOR,BUILDINGID,SPACEID,"
    "RELATIVEPOSITION,USERID,PHONEID,TIMESTAMP\n";

TEST(UjiIndoorLocImportTest, TrainingAndValidationFilesBecomeSets) {
  rfs::testing::TempDir tmp;
  WriteFile(
      tmp.path() / "in" / "trainingData.csv",
      std::string(kHeader) +
          "-60,100,-85,-7541.2643,4864921.4,2,1,106,2,2,23,1371713733\n"
          "-61,100,-86,-7541.2643,4864921.4,2,1,106,2,2,23,1371713734\n"
          "100,-70,100,-7536.6212,4864934.2,0,0,101,1,11,13,1369909710\n");
  WriteFile(tmp.path() / "in" / "validationData.csv",
            std::string(kHeader) +
                "-59,100,-90,-7541.2643,4864921.4,2,1,0,0,0,0,1380872703\n");
  const auto out = tmp.path() / "out";
  auto summary = ImportUjiIndoorLoc({tmp.path() / "in"}, out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->access_points, 3);
  ASSERT_EQ(summary->sets.size(), 2u);
  EXPECT_EQ(summary->sets[0].name, "trn");
  EXPECT_EQ(summary->sets[0].scans, 3);
  EXPECT_EQ(summary->sets[0].windows, 3);  // Single scans by default.
  EXPECT_EQ(summary->sets[0].points, 2);
  EXPECT_EQ(summary->sets[1].name, "tst");

  auto dataset = ReadFingerprintDataset(out, {"trn"});
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  ASSERT_EQ(dataset->sets.size(), 1u);
  const DatasetScan& s = dataset->sets[0].scans[0];
  EXPECT_DOUBLE_EQ(s.x_m, -7541.2643);
  EXPECT_DOUBLE_EQ(s.y_m, 4864921.4);
  EXPECT_EQ(s.floor, 2);
  EXPECT_EQ(s.building, 1);
  EXPECT_EQ(s.scan.t, Time::FromSeconds(1371713733));
  ASSERT_EQ(s.scan.readings.size(), 2u);
  EXPECT_EQ(s.scan.readings[1].bssid.ToString(), "02:00:00:00:00:02");
  EXPECT_EQ(s.scan.readings[1].rssi_dbm, -85);

  // Grouped windows: consecutive rows of one place, user and phone.
  UjiIndoorLocImportOptions options;
  options.window_gap_s = 5;
  auto grouped = ImportUjiIndoorLoc(
      {tmp.path() / "in" / "trainingData.csv"}, out, options);
  ASSERT_TRUE(grouped.ok());
  EXPECT_EQ(grouped->sets[0].windows, 2);
}

TEST(UjiIndoorLocImportTest, BadRowsAreRefusedWithTheirPlace) {
  rfs::testing::TempDir tmp;
  const auto csv = tmp.path() / "trainingData.csv";
  const auto out = tmp.path() / "out";
  WriteFile(csv,
            std::string(kHeader) + "-60,100,-85,1,2,2,1,0,0,0,0,5\n" +
                "-60,100,-85,1,2,2,1,0,0,0,0\n");
  EXPECT_EQ(ImportUjiIndoorLoc({csv}, out).status().context(),
            "trainingData.csv:3");
  WriteFile(csv, std::string(kHeader) + "-60,12,-85,1,2,2,1,0,0,0,0,5\n");
  EXPECT_EQ(ImportUjiIndoorLoc({csv}, out).status().context(),
            "trainingData.csv:2: WAP2");
  WriteFile(csv, std::string(kHeader) + "-60,100,-85,x,2,2,1,0,0,0,0,5\n");
  EXPECT_EQ(ImportUjiIndoorLoc({csv}, out).status().context(),
            "trainingData.csv:2: LONGITUDE");
  WriteFile(csv, "A,B\n1,2\n");
  EXPECT_EQ(ImportUjiIndoorLoc({csv}, out).status().context(),
            "trainingData.csv:1");
  EXPECT_EQ(ImportUjiIndoorLoc({tmp.path() / "none.csv"}, out).status().code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace rfs::ingest
