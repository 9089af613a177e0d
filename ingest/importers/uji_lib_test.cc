#include "ingest/importers/uji_lib.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/testing/test_env.h"
#include "ingest/importers/testing/read_back.h"

namespace rfs::ingest {
namespace {

using testing::WriteFile;

// One set of the UJI layout: rows of (x, y, floor, id, time offset s,
// readings as "ap:rss").
struct Row {
  double x, y;
  int floor;
  int64_t id;
  double t_s;
  std::map<int, int> rss;
};

void WriteSet(const std::filesystem::path& month,
              const std::string& stem,
              const std::vector<Row>& rows,
              int columns) {
  std::string rss, crd, tms, ids;
  for (const Row& r : rows) {
    for (int j = 0; j < columns; ++j) {
      auto it = r.rss.find(j);
      rss +=
          (j ? "," : "") + std::to_string(it == r.rss.end() ? 100 : it->second);
    }
    rss += "\n";
    char line[128];
    std::snprintf(line, sizeof(line), "%.8f,%.8f,%d\n", r.x, r.y, r.floor);
    crd += line;
    const int64_t ms = static_cast<int64_t>(r.t_s * 1000);
    std::snprintf(line,
                  sizeof(line),
                  "20160602%02lld%02lld%02lld%03lld\n",
                  static_cast<long long>(15 + ms / 3600000),
                  static_cast<long long>(ms / 60000 % 60),
                  static_cast<long long>(ms / 1000 % 60),
                  static_cast<long long>(ms % 1000));
    tms += line;
    ids += std::to_string(r.id) + "\n";
  }
  WriteFile(month / (stem + "rss.csv"), rss);
  WriteFile(month / (stem + "crd.csv"), crd);
  WriteFile(month / (stem + "tms.csv"), tms);
  WriteFile(month / (stem + "ids.csv"), ids);
}

// Two points on floor 3, each visited twice (out and back), 3 scans per
// visit 3.5 s apart; the second point is the turnaround, visited twice in a
// row 9 s apart. `bad_floor` puts set `stem`'s first block on floor 0.
std::vector<Row> Visits(int set, bool bad_floor) {
  std::vector<Row> rows;
  double t = 0;
  auto visit = [&](double x, int point) {
    for (int sample = 1; sample <= 3; ++sample) {
      // MMCCTPPPSS: month 01, set, training, point, sample.
      const int64_t id =
          ((((1 * 100 + set) * 10 + 1) * 1000 + point) * 100) + sample;
      rows.push_back(
          {x, 2.0, 3, id, t, {{0, -50 - static_cast<int>(x)}, {2, -80}}});
      t += 3.5;
    }
    t += 9 - 3.5;
  };
  visit(1, 1);
  visit(5, 2);
  visit(5, 3);  // The turnaround: same place, the next point id.
  visit(1, 4);
  if (bad_floor) {
    for (int i = 0; i < 3; ++i) {
      rows[i].floor = 0;
      rows[i].y = 9;
    }
  }
  return rows;
}

// Training sets trn01-trn03 of month `month` (4 APs), the second with its
// first block on the bad floor.
void WriteThreeSets(const std::filesystem::path& month) {
  for (int set = 1; set <= 3; ++set) {
    char stem[16];
    std::snprintf(stem, sizeof(stem), "trn%02d", set);
    WriteSet(month, stem, Visits(set, set == 2), 4);
  }
}

TEST(UjiLibImportTest, VisitsWindowsAndABadFloorCorrected) {
  rfs::testing::TempDir tmp;
  WriteThreeSets(tmp.path() / "uji" / "db" / "01");
  const auto out = tmp.path() / "out";
  auto summary = ImportUjiLib(tmp.path() / "uji", out);
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->access_points, 4);
  ASSERT_EQ(summary->sets.size(), 3u);
  EXPECT_EQ(summary->sets[1].name, "trn02-m01");
  ASSERT_EQ(summary->adjusted.size(), 1u);
  EXPECT_EQ(summary->adjusted[0].examples[0],
            "trn02-m01 rows 1-3: (1.000, 9.000) floor 0 -> (1.000, 2.000) "
            "floor 3 (point id 1)");

  auto dataset = ReadFingerprintDataset(out);
  ASSERT_TRUE(dataset.ok()) << dataset.status();
  EXPECT_EQ(dataset->kind, "uji-lib");
  ASSERT_EQ(dataset->sets.size(), 3u);
  const DatasetSet& set = dataset->sets[1];
  ASSERT_EQ(set.scans.size(), 12u);
  // Four windows: the turnaround's two visits (9 s apart, point ids 2 and
  // 3) are split by the id change.
  std::vector<int64_t> windows;
  std::vector<int> visits;
  for (const DatasetScan& s : set.scans) {
    windows.push_back(s.window);
    visits.push_back(s.visit);
  }
  EXPECT_EQ(windows,
            (std::vector<int64_t>{0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3}));
  EXPECT_EQ(visits, (std::vector<int>{0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1}));
  EXPECT_EQ(set.scans[0].floor, 3);
  EXPECT_EQ(set.scans[0].y_m, 2.0);
  // 100 = not detected: two readings per scan, synthetic BSSIDs by column.
  ASSERT_EQ(set.scans[0].scan.readings.size(), 2u);
  EXPECT_EQ(set.scans[0].scan.readings[1].bssid.ToString(),
            "02:00:00:00:00:02");
  EXPECT_EQ(set.scans[0].scan.readings[1].rssi_dbm, -80);
  EXPECT_EQ(set.scans[1].scan.t - set.scans[0].scan.t,
            Duration::FromMilliseconds(3500));
  EXPECT_EQ(set.scans[0].scan.t, *ParseUjiTimestamp("20160602150000000"));
}

TEST(UjiLibImportTest, WithoutCorrectionTheBadBlockIsDropped) {
  rfs::testing::TempDir tmp;
  WriteThreeSets(tmp.path() / "uji" / "db" / "01");
  UjiLibImportOptions options;
  options.correct_bad_floors = false;
  auto summary = ImportUjiLib(tmp.path() / "uji", tmp.path() / "out", options);
  ASSERT_TRUE(summary.ok());
  ASSERT_EQ(summary->skipped.size(), 1u);
  EXPECT_EQ(summary->skipped[0].examples[0],
            "trn02-m01 rows 1-3: (1.000, 9.000) floor 0");
  EXPECT_EQ(summary->sets[1].scans, 9);
}

TEST(UjiLibImportTest, MalformedFilesAreRefusedWithTheirPlace) {
  rfs::testing::TempDir tmp;
  const auto month = tmp.path() / "uji" / "db" / "01";
  WriteSet(month, "trn01", Visits(1, false), 4);
  const auto out = tmp.path() / "out";
  WriteFile(month / "trn01rss.csv", "-50,100,-60,100\n-50,7,-60,100\n");
  auto s = ImportUjiLib(tmp.path() / "uji", out);
  EXPECT_EQ(s.status().context(), "trn01rss.csv:2: ap_1");
  WriteFile(month / "trn01rss.csv", "-50,100,-60,100\n-50,100\n");
  EXPECT_EQ(ImportUjiLib(tmp.path() / "uji", out).status().context(),
            "trn01rss.csv:2");
  WriteFile(month / "trn01rss.csv", "-50,100,-60,100\n");
  EXPECT_EQ(ImportUjiLib(tmp.path() / "uji", out).status().context(),
            "trn01crd.csv:2");  // More coordinate rows than RSS rows.
  std::filesystem::remove(month / "trn01ids.csv");
  EXPECT_EQ(ImportUjiLib(tmp.path() / "uji", out).status().code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(std::filesystem::exists(out));
  EXPECT_EQ(ImportUjiLib(tmp.path() / "nothing", out).status().code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(ParseUjiTimestamp("2016060215521723").ok());
  EXPECT_FALSE(ParseUjiTimestamp("20161302155217232").ok());
}

TEST(UjiLibImportTest, RealMonth01) {
  RFS_REQUIRE_DATASET(data, "wifi-uji-lib");
  rfs::testing::TempDir tmp;
  auto summary = ImportUjiLib(data, tmp.path() / "out");
  ASSERT_TRUE(summary.ok()) << summary.status();
  EXPECT_EQ(summary->access_points, 620);
  EXPECT_EQ(summary->lines_read, 4 * 15 * 576);
  ASSERT_EQ(summary->sets.size(), 15u);
  for (const auto& s : summary->sets) {
    EXPECT_EQ(s.scans, 576) << s.name;
    EXPECT_EQ(s.windows, 96) << s.name;
    EXPECT_EQ(s.points, 48) << s.name;
  }
  EXPECT_TRUE(summary->skipped.empty());
  ASSERT_EQ(summary->adjusted.size(), 1u);
  EXPECT_EQ(summary->adjusted[0].count, 1);
  EXPECT_EQ(summary->adjusted[0].examples[0],
            "trn14-m01 rows 1-6: (12.914, 16.700) floor 0 -> (12.914, "
            "29.217) floor 3 (point id 1)");
  auto names = ListFingerprintDatasetSets(tmp.path() / "out");
  ASSERT_TRUE(names.ok());
  EXPECT_EQ(names->front(), "trn01-m01");
  EXPECT_EQ(names->back(), "trn15-m01");
  // trn13's permuted ids do not matter: positions come from coordinates.
  auto dataset = ReadFingerprintDataset(tmp.path() / "out", {"trn13-m01"});
  ASSERT_TRUE(dataset.ok());
  ASSERT_EQ(dataset->sets.size(), 1u);
  std::map<std::tuple<double, double, int>, std::set<int>> visits;
  for (const DatasetScan& s : dataset->sets[0].scans)
    visits[{s.x_m, s.y_m, s.floor}].insert(s.visit);
  EXPECT_EQ(visits.size(), 48u);
  for (const auto& [p, v] : visits) EXPECT_EQ(v, (std::set<int>{0, 1}));
}

}  // namespace
}  // namespace rfs::ingest
