#include "ingest/ingest.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/testing/test_env.h"
#include "ingest/testing/malformed_corpus.h"
#include "ingest/testing/synthetic_bundle.h"
#include "storage/data_dir.h"
#include "storage/sha256.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::ingest {
namespace {

using storage::DataDir;
using storage::SurveyStore;

std::string ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Every file under `dir` with its hash: the state an ingest must not touch when
// it fails.
std::map<std::string, std::string> Snapshot(const std::filesystem::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir)) {
    // The -shm file is SQLite's shared-memory index of the WAL, rebuilt by
    // every connection.
    if (e.is_regular_file() && !e.path().string().ends_with("-shm")) {
      out[std::filesystem::relative(e.path(), dir).string()] =
          storage::Sha256Hex(ReadFile(e.path()));
    }
  }
  return out;
}

template <typename T, typename Fn>
std::vector<T> All(Fn for_each) {
  std::vector<T> out;
  Status s = for_each([&](std::span<const T> batch) {
    out.insert(out.end(), batch.begin(), batch.end());
    return Status::Ok();
  });
  EXPECT_TRUE(s.ok()) << s;
  return out;
}

// Every row count the ingest writes: with the files of the data directory,
// the state a failed ingest must leave as it was on either backend.
std::map<std::string, int64_t> RowCounts(storage::Database& db) {
  std::map<std::string, int64_t> out;
  for (const char* table : {"surveys",
                            "frames",
                            "odometry",
                            "wifi_scans",
                            "wifi_readings",
                            "landmarks",
                            "groundtruth"}) {
    auto n = db.QueryInt64(std::string("SELECT COUNT(*) FROM ") + table);
    EXPECT_TRUE(n.ok()) << n.status();
    out[table] = n.ok() ? *n : -1;
  }
  return out;
}

// On each backend: the data directory holds the objects (and on SQLite the
// database); on PostgreSQL the rows are in the test's database.
class IngestTest : public storage::testing::BackendTest {
 protected:
  storage::StoreLocation Location() {
    auto location = storage::StoreLocation::Directory(tmp_.path() / "data");
    if (pg()) location.db = url();
    return location;
  }

  void SetUp() override {
    auto dir =
        DataDir::Open(Location(), true, storage::testing::ScratchOpenOptions());
    ASSERT_TRUE(dir.ok()) << dir.status();
    dir_ = std::make_unique<DataDir>(std::move(*dir));
    options_.spool_dir = dir_->spool_dir();
    options_.now = Time::FromNs(1'800'000'000'000'000'000);
  }

  StatusOr<IngestResult> Ingest(const std::filesystem::path& bundle,
                                ValidationReport& report) {
    return IngestBundle(bundle, dir_->db(), dir_->frames(), options_, report);
  }

  rfs::testing::TempDir tmp_;
  std::unique_ptr<DataDir> dir_;
  IngestOptions options_;
};

TEST_P(IngestTest, StoresEveryStreamLosslessly) {
  const auto s = testing::MakeSyntheticSurvey({.frames = 6});
  const auto bundle = tmp_.path() / "s.tar";
  ASSERT_TRUE(testing::WriteSyntheticBundle(s, bundle).ok());
  ValidationReport report;
  auto result = Ingest(bundle, report);
  ASSERT_TRUE(result.ok()) << result.status() << "\n" << report.ToString();
  EXPECT_FALSE(result->already_present);
  const auto& r = result->survey;
  EXPECT_EQ(r.id.value(), "synthetic-1");
  EXPECT_EQ(r.bundle_sha256, *storage::Sha256OfFile(bundle));
  EXPECT_EQ(r.frame_count, 6);
  EXPECT_EQ(r.wifi_scan_count, static_cast<int64_t>(s.wifi_scans.size()));
  EXPECT_EQ(r.distinct_bssids, 6);
  EXPECT_EQ(r.landmark_count, 2);
  EXPECT_TRUE(r.has_groundtruth);
  EXPECT_NEAR(r.duration_s, 10.0, 1e-9);
  EXPECT_EQ(r.ingested_at, options_.now);

  SurveyStore store(dir_->db());
  auto found = store.Find(r.id);
  ASSERT_TRUE(found.ok() && found->has_value());
  EXPECT_EQ(**found, r);
  const SurveyId id = r.id;
  storage::TimeRange all;
  EXPECT_EQ((All<OdometrySample>([&](auto fn) {
              return store.ForEach<streams::Odometry>(id, all, fn);
            })),
            s.odometry);
  EXPECT_EQ((All<MotorCommand>([&](auto fn) {
              return store.ForEach<streams::Commands>(id, all, fn);
            })),
            s.commands);
  EXPECT_EQ((All<WifiScan>([&](auto fn) {
              return store.ForEach<streams::Wifi>(id, all, fn);
            })),
            s.wifi_scans);
  EXPECT_EQ((All<SonarReading>([&](auto fn) {
              return store.ForEach<streams::Sonar>(id, all, fn);
            })),
            s.sonar);
  EXPECT_EQ((All<Scan2d>([&](auto fn) {
              return store.ForEach<streams::Scans>(id, all, fn);
            })),
            s.scans);
  EXPECT_EQ((All<WheelEncoderSample>([&](auto fn) {
              return store.ForEach<streams::WheelEncoders>(id, all, fn);
            })),
            s.wheel_encoders);
  EXPECT_EQ((All<GroundTruthPose>([&](auto fn) {
              return store.ForEach<streams::GroundTruth>(id, all, fn);
            })).size(),
            s.groundtruth.size());
  const auto frames = All<StoredFrame>(
      [&](auto fn) { return store.ForEach<streams::Frames>(id, all, fn); });
  ASSERT_EQ(frames.size(), 6u);
  for (size_t i = 0; i < frames.size(); ++i) {
    EXPECT_EQ(frames[i].t, s.frames[i].t);
    EXPECT_EQ(*dir_->frames().Get(frames[i].rgb_sha256), s.frames[i].rgb_jpg);
    EXPECT_EQ(*dir_->frames().Get(frames[i].depth_sha256),
              s.frames[i].depth_png);
  }
  auto landmarks = store.Landmarks(id);
  ASSERT_TRUE(landmarks.ok());
  ASSERT_EQ(landmarks->size(), 2u);
  EXPECT_EQ((*landmarks)[0].text, "i001 x4.6 y0.6 t-90");
  EXPECT_EQ((*landmarks)[0].size_m, 0.2);
  EXPECT_TRUE(std::filesystem::is_empty(dir_->spool_dir()));
}

TEST_P(IngestTest, SameBundleIsANoOpAndSameIdWithOtherContentIsAConflict) {
  const auto bundle = tmp_.path() / "a.tar";
  ASSERT_TRUE(testing::WriteSyntheticBundle(
                  testing::MakeSyntheticSurvey({.seed = 1}), bundle)
                  .ok());
  ValidationReport r1;
  auto first = Ingest(bundle, r1);
  ASSERT_TRUE(first.ok()) << first.status();
  const auto before = Snapshot(tmp_.path() / "data");
  const auto rows = RowCounts(dir_->db());

  ValidationReport r2;
  auto again = Ingest(bundle, r2);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(again->already_present);
  EXPECT_EQ(again->survey, first->survey);

  const auto other = tmp_.path() / "b.tar";
  ASSERT_TRUE(testing::WriteSyntheticBundle(
                  testing::MakeSyntheticSurvey({.seed = 2}), other)
                  .ok());
  ValidationReport r3;
  auto conflict = Ingest(other, r3);
  ASSERT_FALSE(conflict.ok());
  EXPECT_EQ(conflict.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(
      conflict.status().message().find("already stored from another bundle"),
      std::string::npos);
  SurveyStore store(dir_->db());
  EXPECT_EQ(*store.CountSurveys(), 1);
  EXPECT_EQ(before, Snapshot(tmp_.path() / "data"));
  EXPECT_EQ(rows, RowCounts(dir_->db()));
}

TEST_P(IngestTest, MalformedBundlesLeaveTheDataDirectoryUntouched) {
  // A stored survey first, so the check covers a database with content, not
  // only an empty one.
  const auto good = tmp_.path() / "good.tar";
  ASSERT_TRUE(
      testing::WriteSyntheticBundle(
          testing::MakeSyntheticSurvey({.frames = 2, .survey_id = "stored-1"}),
          good)
          .ok());
  ValidationReport ok_report;
  ASSERT_TRUE(Ingest(good, ok_report).ok());
  std::filesystem::create_directories(tmp_.path() / "corpus");
  const auto cases = testing::BuildMalformedCorpus(tmp_.path() / "corpus");
  // Closing the connection checkpoints the WAL, so the files compared are the
  // database itself.
  const auto rows = RowCounts(dir_->db());
  dir_.reset();
  const auto before = Snapshot(tmp_.path() / "data");
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    auto dir = DataDir::Open(
        Location(), false, storage::testing::ScratchOpenOptions());
    ASSERT_TRUE(dir.ok()) << dir.status();
    IngestOptions options = options_;
    options.limits = c.limits;
    ValidationReport report;
    auto result =
        IngestBundle(c.path, dir->db(), dir->frames(), options, report);
    EXPECT_FALSE(result.ok());
    EXPECT_NE(report.ToString().find(c.expected), std::string::npos)
        << report.ToString();
  }
  EXPECT_EQ(before, Snapshot(tmp_.path() / "data"))
      << "a failed ingest changed the data directory";
  auto dir =
      DataDir::Open(Location(), false, storage::testing::ScratchOpenOptions());
  ASSERT_TRUE(dir.ok()) << dir.status();
  EXPECT_EQ(rows, RowCounts(dir->db())) << "a failed ingest wrote rows";
}

RFS_INSTANTIATE_BACKEND_TESTS(IngestTest);

}  // namespace
}  // namespace rfs::ingest
