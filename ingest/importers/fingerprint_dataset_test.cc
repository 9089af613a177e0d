#include "ingest/importers/fingerprint_dataset.h"

#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::FileBytes;
using testing::WriteFile;

FingerprintDataset Small() {
  FingerprintDataset d;
  d.kind = "test";
  d.source = "a, b";
  for (const char* name : {"trn01", "tst01"}) {
    DatasetSet set;
    set.name = name;
    for (int i = 0; i < 4; ++i) {
      DatasetScan s;
      s.window = i / 2;
      s.visit = i / 2;
      s.x_m = 1.5 + i;
      s.y_m = -2.25;
      s.floor = 3;
      s.building = 1;
      s.device = i % 2 ? "phone13" : "GalaxyS3";
      s.scan.t = Time::FromNs(1'000'000'000 + i * 3'500'000'000LL);
      WifiReading r;
      r.bssid = SyntheticBssid(i);
      r.rssi_dbm = -40.5 - i;
      if (i == 1) r.noise_dbm = -95;
      s.scan.readings.push_back(r);
      if (i == 2) s.scan.readings.clear();  // A scan that heard nothing.
      set.scans.push_back(s);
    }
    d.sets.push_back(std::move(set));
  }
  return d;
}

TEST(FingerprintDatasetTest, RoundTripsEveryField) {
  rfs::testing::TempDir tmp;
  const auto dir = tmp.path() / "ds";
  const FingerprintDataset d = Small();
  ASSERT_TRUE(WriteFingerprintDataset(d, dir).ok());
  EXPECT_EQ(FileBytes(dir / "sets.csv"),
            "set,scans,windows,points\ntrn01,4,2,4\ntst01,4,2,4\n");
  auto back = ReadFingerprintDataset(dir);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->kind, "test");
  ASSERT_EQ(back->sets.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    ASSERT_EQ(back->sets[k].scans.size(), 4u);
    for (size_t i = 0; i < 4; ++i) {
      const DatasetScan& a = d.sets[k].scans[i];
      const DatasetScan& b = back->sets[k].scans[i];
      EXPECT_EQ(a.scan, b.scan);
      EXPECT_EQ(a.window, b.window);
      EXPECT_EQ(a.visit, b.visit);
      EXPECT_EQ(a.x_m, b.x_m);
      EXPECT_EQ(a.y_m, b.y_m);
      EXPECT_EQ(a.floor, b.floor);
      EXPECT_EQ(a.building, b.building);
      EXPECT_EQ(a.device, b.device);
    }
  }
  // Only the sets asked for; rewriting replaces the directory.
  auto one = ReadFingerprintDataset(dir, {"tst01"});
  ASSERT_TRUE(one.ok());
  ASSERT_EQ(one->sets.size(), 1u);
  EXPECT_EQ(one->sets[0].name, "tst01");
  FingerprintDataset shorter = d;
  shorter.sets.pop_back();
  ASSERT_TRUE(WriteFingerprintDataset(shorter, dir).ok());
  EXPECT_EQ(ListFingerprintDatasetSets(dir)->size(), 1u);
  EXPECT_FALSE(std::filesystem::exists(dir / "tst01"));
}

TEST(FingerprintDatasetTest, VersionOneHasNoDevices) {
  // Written before the device column: read as it was, without devices.
  rfs::testing::TempDir tmp;
  const auto dir = tmp.path() / "ds";
  ASSERT_TRUE(WriteFingerprintDataset(Small(), dir).ok());
  WriteFile(dir / "dataset.csv",
            "key,value\nformat,rfsurvey-fingerprint-dataset\nversion,1\n"
            "kind,test\nsource,x\n");
  for (const char* set : {"trn01", "tst01"}) {
    std::string scans = FileBytes(dir / set / "scans.csv");
    std::string v1;
    for (size_t start = 0; start < scans.size();) {
      const size_t end = scans.find('\n', start);
      const std::string line = scans.substr(start, end - start);
      v1 += line.substr(0, line.rfind(',')) + "\n";
      start = end + 1;
    }
    WriteFile(dir / set / "scans.csv", v1);
  }
  auto back = ReadFingerprintDataset(dir);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_EQ(back->sets[0].scans[1].device, "");
  EXPECT_EQ(back->sets[0].scans[1].floor, 3);
  // A device name outside [A-Za-z0-9._-] is refused where it is.
  FingerprintDataset bad = Small();
  bad.sets[0].scans[0].device = "a phone";
  EXPECT_EQ(WriteFingerprintDataset(bad, tmp.path() / "bad").context(),
            "trn01: scan 0");
}

TEST(FingerprintDatasetTest, RefusesBadSetsAndForeignDirectories) {
  rfs::testing::TempDir tmp;
  FingerprintDataset d = Small();
  d.sets[1].name = "bad/name";
  EXPECT_EQ(WriteFingerprintDataset(d, tmp.path() / "ds").code(),
            StatusCode::kInvalidArgument);
  d = Small();
  d.sets[1].name = "trn01";
  EXPECT_EQ(WriteFingerprintDataset(d, tmp.path() / "ds").context(), "trn01");
  WriteFile(tmp.path() / "other" / "file.txt", "x");
  EXPECT_EQ(WriteFingerprintDataset(Small(), tmp.path() / "other").code(),
            StatusCode::kAlreadyExists);
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "other" / "file.txt"));
}

TEST(FingerprintDatasetTest, ReaderNamesTheBadRow) {
  rfs::testing::TempDir tmp;
  const auto dir = tmp.path() / "ds";
  ASSERT_TRUE(WriteFingerprintDataset(Small(), dir).ok());
  std::string readings = FileBytes(dir / "trn01" / "readings.csv");
  WriteFile(dir / "trn01" / "readings.csv",
            readings + "9,02:00:00:00:00:01,-50,\n");
  EXPECT_EQ(ReadFingerprintDataset(dir).status().context(),
            "trn01/readings.csv:5: scan");
  WriteFile(dir / "trn01" / "readings.csv", readings + "0,zz,-50,\n");
  EXPECT_EQ(ReadFingerprintDataset(dir).status().context(),
            "trn01/readings.csv:5: bssid");
  WriteFile(dir / "trn01" / "readings.csv",
            readings + "0,02:00:00:00:00:01,20,\n");
  EXPECT_EQ(ReadFingerprintDataset(dir).status().context(),
            "trn01/readings.csv:5: rssi_dbm");
  WriteFile(dir / "trn01" / "readings.csv", readings);
  WriteFile(dir / "dataset.csv", "key,value\nformat,other\nversion,1\n");
  EXPECT_EQ(ReadFingerprintDataset(dir).status().code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(ReadFingerprintDataset(tmp.path() / "none").status().code(),
            StatusCode::kNotFound);
}

TEST(FingerprintDatasetTest, SetPatterns) {
  EXPECT_TRUE(SetNameMatches("trn*", "trn01-m01"));
  EXPECT_TRUE(SetNameMatches("trn0*,trn10*", "trn10-m01"));
  EXPECT_FALSE(SetNameMatches("trn0*,trn10*", "trn11-m01"));
  EXPECT_TRUE(SetNameMatches("trn1[1-5]*", "trn13-m01"));
  EXPECT_FALSE(SetNameMatches("", "trn01"));
  EXPECT_EQ(SyntheticBssid(0x1a2).ToString(), "02:00:00:00:01:a2");
}

}  // namespace
}  // namespace rfs::ingest
