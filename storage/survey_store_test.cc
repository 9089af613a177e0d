#include "storage/survey_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <vector>

#include "core/testing/test_env.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

Time T(int64_t ns) { return Time::FromNs(ns); }

SurveyRecord MakeRecord(const std::string& id, int64_t ingested_ns = 100) {
  SurveyRecord r;
  r.id = SurveyId(id);
  r.bundle_sha256 = std::string(64, 'b');
  r.manifest_json = R"({"format":"rfsurvey-bundle","version":1})";
  r.robot_id = "wheelchair-1";
  r.building = "bell-labs-6";
  r.floor = "2";
  r.start_time = T(1'305'031'102'175'304'000);
  r.end_time = T(1'305'031'402'000'000'001);
  r.duration_s = 299.824696001;
  r.frame_count = 3;
  r.odometry_count = 5;
  r.wifi_scan_count = 2;
  r.distinct_bssids = 4;
  r.landmark_count = 1;
  r.scan_count = 0;
  r.distance_m = 41.25;
  r.has_groundtruth = true;
  r.bundle_bytes = 123'456'789;
  r.ingested_at = T(ingested_ns);
  return r;
}

// Collects every record a ForEach call hands out, and the batch sizes.
template <typename Rec>
struct Collector {
  std::vector<Rec> records;
  std::vector<size_t> batch_sizes;
  SurveyStore::BatchFn<Rec> fn() {
    return [this](std::span<const Rec> batch) {
      batch_sizes.push_back(batch.size());
      records.insert(records.end(), batch.begin(), batch.end());
      return Status::Ok();
    };
  }
};

class SurveyStoreTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
    store_.emplace(*db_);
  }

  // Inserts a survey in its own committed transaction; returns its key.
  int64_t AddSurvey(const SurveyRecord& record) {
    auto tx = Transaction::Begin(*db_);
    EXPECT_TRUE(tx.ok()) << tx.status();
    auto key = store_->InsertSurvey(record);
    EXPECT_TRUE(key.ok()) << key.status();
    EXPECT_TRUE(tx->Commit().ok());
    return key.ok() ? *key : -1;
  }

  // Runs `write` inside a committed transaction.
  template <typename Fn>
  void Write(Fn write) {
    auto tx = Transaction::Begin(*db_);
    ASSERT_TRUE(tx.ok()) << tx.status();
    const Status s = write();
    ASSERT_TRUE(s.ok()) << s;
    ASSERT_TRUE(tx->Commit().ok());
  }

  int64_t Rows(const std::string& table) {
    return *db_->QueryInt64("SELECT COUNT(*) FROM " + table);
  }

  SurveyStore& store() { return *store_; }

  std::optional<Database> db_;
  std::optional<SurveyStore> store_;
  const SurveyId id_{"survey-1"};
};

RFS_INSTANTIATE_BACKEND_TESTS(SurveyStoreTest);

TEST_P(SurveyStoreTest, SurveyRoundTripsExactly) {
  const SurveyRecord record = MakeRecord(id_.value());
  const int64_t key = AddSurvey(record);
  EXPECT_GT(key, 0);
  auto found = store().Find(id_);
  ASSERT_TRUE(found.ok()) << found.status();
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ(**found, record);
  EXPECT_EQ(*store().CountSurveys(), 1);

  auto missing = store().Find(SurveyId("nope"));
  ASSERT_TRUE(missing.ok());
  EXPECT_FALSE(missing->has_value());

  auto by_bundle = store().FindByBundle(record.bundle_sha256);
  ASSERT_TRUE(by_bundle.ok());
  EXPECT_THAT(*by_bundle, ElementsAre(record));
  EXPECT_TRUE(store().FindByBundle(std::string(64, 'c'))->empty());
}

TEST_P(SurveyStoreTest, InsertRefusesDuplicatesBadIdsAndMissingTransaction) {
  AddSurvey(MakeRecord(id_.value()));
  auto outside = store().InsertSurvey(MakeRecord("other"));
  EXPECT_EQ(outside.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(outside.status().message(), HasSubstr("Transaction"));

  auto tx = Transaction::Begin(*db_);
  ASSERT_TRUE(tx.ok());
  auto duplicate = store().InsertSurvey(MakeRecord(id_.value()));
  EXPECT_EQ(duplicate.status().code(), StatusCode::kAlreadyExists);
  EXPECT_THAT(duplicate.status().message(), HasSubstr("survey-1"));
  auto bad_id = store().InsertSurvey(MakeRecord("../etc"));
  EXPECT_EQ(bad_id.status().code(), StatusCode::kInvalidArgument);
}

TEST_P(SurveyStoreTest, UpdateRewritesTheSummaryOfTheKeyedRow) {
  SurveyRecord record = MakeRecord(id_.value());
  const int64_t key = AddSurvey(record);
  record.frame_count = 1000;
  record.distinct_bssids = 77;
  record.has_groundtruth = false;
  record.end_time = T(9);
  Write([&] { return store().UpdateSurvey(key, record); });
  EXPECT_EQ(**store().Find(id_), record);

  auto tx = Transaction::Begin(*db_);
  ASSERT_TRUE(tx.ok());
  EXPECT_EQ(store().UpdateSurvey(key + 1, record).code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store().UpdateSurvey(key, MakeRecord("someone-else")).code(),
            StatusCode::kNotFound);
}

TEST_P(SurveyStoreTest, ListOrdersByIngestTimeThenIdAndPages) {
  AddSurvey(MakeRecord("c", 200));
  AddSurvey(MakeRecord("b", 100));
  AddSurvey(MakeRecord("a", 200));
  auto all = store().List(10, 0);
  ASSERT_TRUE(all.ok()) << all.status();
  std::vector<std::string> ids;
  for (const auto& r : *all) ids.push_back(r.id.value());
  EXPECT_THAT(ids, ElementsAre("b", "a", "c"));
  auto page = store().List(1, 1);
  ASSERT_TRUE(page.ok());
  ASSERT_EQ(page->size(), 1u);
  EXPECT_EQ((*page)[0].id.value(), "a");
  EXPECT_TRUE(store().List(10, 3)->empty());
  EXPECT_EQ(store().List(-1, 0).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store().List(1, -1).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(*store().CountSurveys(), 3);
}

TEST_P(SurveyStoreTest, RollbackLeavesNothingBehind) {
  {
    auto tx = Transaction::Begin(*db_);
    ASSERT_TRUE(tx.ok());
    auto key = store().InsertSurvey(MakeRecord(id_.value()));
    ASSERT_TRUE(key.ok()) << key.status();
    const std::vector<OdometrySample> odometry = {{T(1), 0.5}, {T(2), 1.0}};
    ASSERT_TRUE(store().Append<streams::Odometry>(*key, odometry).ok());
    const std::vector<WifiScan> wifi = {
        {T(1), {{Bssid(1), "net", 2412, -50, std::nullopt}}}};
    ASSERT_TRUE(store().Append<streams::Wifi>(*key, wifi).ok());
    // Destroyed without Commit.
  }
  auto found = store().Find(id_);
  ASSERT_TRUE(found.ok());
  EXPECT_FALSE(found->has_value());
  EXPECT_EQ(*store().CountSurveys(), 0);
  EXPECT_EQ(Rows("odometry"), 0);
  EXPECT_EQ(Rows("wifi_scans"), 0);
  EXPECT_EQ(Rows("wifi_readings"), 0);
}

TEST_P(SurveyStoreTest, WritersNeedATransactionAndAnExistingSurvey) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  const std::vector<OdometrySample> odometry = {{T(1), 0.5}};
  EXPECT_EQ(store().Append<streams::Odometry>(key, odometry).code(),
            StatusCode::kFailedPrecondition);

  // Each failure in a transaction of its own, rolled back: on PostgreSQL an
  // error aborts the whole transaction, on SQLite only the statement.
  auto in_transaction = [&](auto write) {
    auto tx = Transaction::Begin(*db_);
    EXPECT_TRUE(tx.ok()) << tx.status();
    return write();
  };
  const Status fk = in_transaction(
      [&] { return store().Append<streams::Odometry>(key + 100, odometry); });
  EXPECT_EQ(fk.code(), StatusCode::kFailedPrecondition) << fk;
  EXPECT_THAT(fk.message(), HasSubstr(pg() ? "foreign key" : "FOREIGN KEY"));
  EXPECT_EQ(fk.context(), "odometry[0]");

  const std::vector<OdometrySample> nan = {{T(1), 0.5}, {T(2), std::nan("")}};
  const Status s = in_transaction(
      [&] { return store().Append<streams::Odometry>(key, nan); });
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
  EXPECT_EQ(s.context(), "odometry[1]");

  const std::vector<StoredFrame> frames = {
      {0, T(1), "r0", "d0", "rgb/0.jpg", "depth/0.png"},
      {0, T(2), "r1", "d1", "rgb/1.jpg", "depth/1.png"}};
  EXPECT_EQ(in_transaction([&] {
              return store().Append<streams::Frames>(key, frames);
            }).code(),
            StatusCode::kAlreadyExists);
  const std::vector<StoredLandmark> landmarks = {
      {LandmarkId(1), "i001 x0 y0 t0", 0, 0, 0, std::nullopt},
      {LandmarkId(1), "i001 x1 y0 t0", 1, 0, 0, std::nullopt}};
  EXPECT_EQ(in_transaction([&] {
              return store().AppendLandmarks(key, landmarks);
            }).code(),
            StatusCode::kAlreadyExists);
  const std::vector<WifiScan> wide_bssid = {
      {T(1), {{Bssid(0xffff'ffff'ffffULL), "max", 5180, -40, -95.0}}}};
  EXPECT_TRUE(in_transaction([&] {
                return store().Append<streams::Wifi>(key, wide_bssid);
              }).ok());
}

TEST_P(SurveyStoreTest, EveryStreamRoundTripsExactly) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  const std::vector<OdometrySample> odometry = {
      {T(-5), 0.0}, {T(10), 0.1 + 0.2}, {T(10), 1e-300}, {T(20), 12.345678}};
  const std::vector<OdometryPose> poses = {
      {T(1), Rigid2d(1.5, -2.25, 0.1)},
      {T(2), Rigid2d(-0.0, 1e9, -std::numbers::pi)},
      {T(3), Rigid2d(0.3, 0.7, 3.0)}};
  const std::vector<WheelEncoderSample> wheels = {
      {T(1), 0, 0},
      {T(2), -3, 4'000'000'000'000},
      {T(3),
       std::numeric_limits<int64_t>::min(),
       std::numeric_limits<int64_t>::max()}};
  const std::vector<MotorCommand> commands = {
      {T(0), MotorCommandKind::kStop},
      {T(1), MotorCommandKind::kForward},
      {T(2), MotorCommandKind::kBackward},
      {T(3), MotorCommandKind::kTurnLeft},
      {T(4), MotorCommandKind::kTurnRight}};
  const std::vector<StoredFrame> frames = {{0,
                                            T(100),
                                            std::string(64, '1'),
                                            std::string(64, '2'),
                                            "rgb/0.jpg",
                                            "depth/0.png"},
                                           {1,
                                            T(133),
                                            std::string(64, '3'),
                                            std::string(64, '4'),
                                            "rgb/1.jpg",
                                            "depth/1.png"}};
  const std::vector<WifiScan> wifi = {
      {T(1000),
       {{Bssid(0x001122334455ULL), "corp", 2412, -47.5, -92.0},
        {Bssid(0xaabbccddeeffULL), "", 5180, -80, std::nullopt},
        {Bssid(0x001122334455ULL), "corp", 2437, -60, -91.0}}},
      {T(2000), {}},
      {T(3000), {{Bssid(7), "caf\xc3\xa9", 2462, -33.25, std::nullopt}}}};
  const std::vector<SonarReading> sonar = {
      {T(5), 0, 0.15}, {T(5), 3, 6.5}, {T(6), 1, 2.0}};
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<Scan2d> scans = {
      {T(50), -1.5707963, 0.0061359, 30.0, {1.0f, 2.5f, inf, -0.0f, 0.0f}},
      {T(60), 0, 0.01, 5, {}}};
  // Quaternions whose normalisation is exact, so that they survive bit for
  // bit (the others are checked below with a tolerance).
  const std::vector<GroundTruthPose> groundtruth = {
      {T(7), Rigid3d(Eigen::Vector3d(1, 2, 3), Eigen::Quaterniond::Identity())},
      {T(8),
       Rigid3d(Eigen::Vector3d(-0.5, 0.25, 1e-9),
               Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5))},
      {T(9),
       Rigid3d(Eigen::Vector3d(0, 0, 0), Eigen::Quaterniond(0, 0, 0, 1))}};
  const std::vector<StoredLandmark> landmarks = {
      {LandmarkId(12), "i012 x1 y2 t90", 1, 2, std::numbers::pi / 2, 0.2},
      {LandmarkId(1),
       "i001 x4.6 y0.6 t-90",
       4.6,
       0.6,
       -std::numbers::pi / 2,
       std::nullopt}};

  Write([&]() -> Status {
    RFS_RETURN_IF_ERROR(store().Append<streams::Odometry>(key, odometry));
    RFS_RETURN_IF_ERROR(store().Append<streams::OdometryPoses>(key, poses));
    RFS_RETURN_IF_ERROR(store().Append<streams::WheelEncoders>(key, wheels));
    RFS_RETURN_IF_ERROR(store().Append<streams::Commands>(key, commands));
    RFS_RETURN_IF_ERROR(store().Append<streams::Frames>(key, frames));
    RFS_RETURN_IF_ERROR(store().Append<streams::Wifi>(key, wifi));
    RFS_RETURN_IF_ERROR(store().Append<streams::Sonar>(key, sonar));
    RFS_RETURN_IF_ERROR(store().Append<streams::Scans>(key, scans));
    RFS_RETURN_IF_ERROR(store().Append<streams::GroundTruth>(key, groundtruth));
    return store().AppendLandmarks(key, landmarks);
  });

  Collector<OdometrySample> o;
  ASSERT_TRUE(store().ForEach<streams::Odometry>(id_, {}, o.fn()).ok());
  EXPECT_EQ(o.records, odometry);

  Collector<OdometryPose> p;
  ASSERT_TRUE(store().ForEach<streams::OdometryPoses>(id_, {}, p.fn()).ok());
  ASSERT_EQ(p.records.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(p.records[i].t, poses[i].t);
    EXPECT_EQ(p.records[i].odom_T_base.x(), poses[i].odom_T_base.x());
    EXPECT_EQ(p.records[i].odom_T_base.y(), poses[i].odom_T_base.y());
    EXPECT_EQ(p.records[i].odom_T_base.theta(), poses[i].odom_T_base.theta());
  }

  Collector<WheelEncoderSample> we;
  ASSERT_TRUE(store().ForEach<streams::WheelEncoders>(id_, {}, we.fn()).ok());
  EXPECT_EQ(we.records, wheels);

  Collector<MotorCommand> c;
  ASSERT_TRUE(store().ForEach<streams::Commands>(id_, {}, c.fn()).ok());
  EXPECT_EQ(c.records, commands);

  Collector<StoredFrame> f;
  ASSERT_TRUE(store().ForEach<streams::Frames>(id_, {}, f.fn()).ok());
  EXPECT_EQ(f.records, frames);

  Collector<WifiScan> w;
  ASSERT_TRUE(store().ForEach<streams::Wifi>(id_, {}, w.fn()).ok());
  EXPECT_EQ(w.records, wifi);

  Collector<SonarReading> s;
  ASSERT_TRUE(store().ForEach<streams::Sonar>(id_, {}, s.fn()).ok());
  EXPECT_EQ(s.records, sonar);

  Collector<Scan2d> sc;
  ASSERT_TRUE(store().ForEach<streams::Scans>(id_, {}, sc.fn()).ok());
  EXPECT_EQ(sc.records, scans);
  ASSERT_EQ(sc.records.size(), 2u);
  EXPECT_TRUE(std::signbit(sc.records[0].ranges_m[3])) << "-0.0f kept";

  Collector<GroundTruthPose> g;
  ASSERT_TRUE(store().ForEach<streams::GroundTruth>(id_, {}, g.fn()).ok());
  ASSERT_EQ(g.records.size(), groundtruth.size());
  for (size_t i = 0; i < groundtruth.size(); ++i) {
    EXPECT_EQ(g.records[i].t, groundtruth[i].t);
    EXPECT_EQ(g.records[i].reference_T_body.translation(),
              groundtruth[i].reference_T_body.translation());
    EXPECT_EQ(g.records[i].reference_T_body.rotation().coeffs(),
              groundtruth[i].reference_T_body.rotation().coeffs());
  }

  auto stored_landmarks = store().Landmarks(id_);
  ASSERT_TRUE(stored_landmarks.ok()) << stored_landmarks.status();
  EXPECT_THAT(*stored_landmarks, ElementsAre(landmarks[1], landmarks[0]));

  auto counts = store().CountStreams(key);
  ASSERT_TRUE(counts.ok()) << counts.status();
  StreamCounts expected;
  expected.rows = {{"odometry", 4},
                   {"odometry_poses", 3},
                   {"wheel_encoders", 3},
                   {"commands", 5},
                   {"frames", 2},
                   {"wifi_scans", 3},
                   {"wifi_readings", 4},
                   {"distinct_bssids", 3},
                   {"sonar", 3},
                   {"scans", 2},
                   {"groundtruth", 3}};
  expected.landmarks = 2;
  EXPECT_EQ(*counts, expected);
  EXPECT_EQ(store().CountStreams(key + 1).status().code(),
            StatusCode::kNotFound);
}

TEST_P(SurveyStoreTest, NanRangesSurviveBitForBit) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Scan2d> scans = {{T(1), 0, 0.1, 4, {nan, 1.0f}}};
  Write([&] { return store().Append<streams::Scans>(key, scans); });
  Collector<Scan2d> sc;
  ASSERT_TRUE(store().ForEach<streams::Scans>(id_, {}, sc.fn()).ok());
  ASSERT_EQ(sc.records.size(), 1u);
  ASSERT_EQ(sc.records[0].ranges_m.size(), 2u);
  EXPECT_EQ(std::memcmp(sc.records[0].ranges_m.data(),
                        scans[0].ranges_m.data(),
                        2 * sizeof(float)),
            0);
}

TEST_P(SurveyStoreTest, GeneralQuaternionsComeBackToTheLastBit) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  std::vector<GroundTruthPose> poses;
  for (int i = 0; i < 200; ++i) {
    poses.push_back(
        {T(i),
         Rigid3d(Eigen::Vector3d(normal(rng), normal(rng), 0.1 * i),
                 Eigen::Quaterniond(
                     normal(rng), normal(rng), normal(rng), normal(rng)))});
  }
  Write([&] { return store().Append<streams::GroundTruth>(key, poses); });
  Collector<GroundTruthPose> g;
  ASSERT_TRUE(store().ForEach<streams::GroundTruth>(id_, {}, g.fn()).ok());
  ASSERT_EQ(g.records.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(g.records[i].reference_T_body.translation(),
              poses[i].reference_T_body.translation());
    const Eigen::Vector4d d =
        g.records[i].reference_T_body.rotation().coeffs() -
        poses[i].reference_T_body.rotation().coeffs();
    EXPECT_LE(d.cwiseAbs().maxCoeff(), 2.5e-16) << "pose " << i;
  }
}

TEST_P(SurveyStoreTest, TimeRangeIsInclusiveAtBothEnds) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  std::vector<OdometrySample> odometry;
  std::vector<WifiScan> wifi;
  std::vector<StoredFrame> frames;
  for (int i = 0; i < 10; ++i) {
    odometry.push_back({T(i * 10), 0.1 * i});
    wifi.push_back(
        {T(i * 10), {{Bssid(i), "n", 2412, -50.0 - i, std::nullopt}}});
    frames.push_back({i, T(i * 10), "r", "d", "rgb", "depth"});
  }
  Write([&]() -> Status {
    RFS_RETURN_IF_ERROR(store().Append<streams::Odometry>(key, odometry));
    RFS_RETURN_IF_ERROR(store().Append<streams::Frames>(key, frames));
    return store().Append<streams::Wifi>(key, wifi);
  });

  Collector<OdometrySample> o;
  ASSERT_TRUE(
      store().ForEach<streams::Odometry>(id_, {T(20), T(50)}, o.fn()).ok());
  EXPECT_EQ(
      o.records,
      std::vector<OdometrySample>(odometry.begin() + 2, odometry.begin() + 6));
  Collector<WifiScan> w;
  ASSERT_TRUE(store().ForEach<streams::Wifi>(id_, {T(21), T(39)}, w.fn()).ok());
  EXPECT_EQ(w.records, std::vector<WifiScan>({wifi[3]}));
  Collector<StoredFrame> f;
  ASSERT_TRUE(
      store().ForEach<streams::Frames>(id_, {T(90), T(90)}, f.fn()).ok());
  EXPECT_EQ(f.records, std::vector<StoredFrame>({frames[9]}));
  Collector<OdometrySample> none;
  ASSERT_TRUE(
      store().ForEach<streams::Odometry>(id_, {T(91), T(99)}, none.fn()).ok());
  EXPECT_TRUE(none.records.empty());
  EXPECT_TRUE(none.batch_sizes.empty()) << "no call for an empty result";

  EXPECT_EQ(
      store().ForEach<streams::Odometry>(id_, {T(5), T(4)}, o.fn()).code(),
      StatusCode::kInvalidArgument);
  EXPECT_EQ(store().ForEach<streams::Odometry>(id_, {}, o.fn(), 0).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store().ForEach<streams::Odometry>(id_, {}, nullptr).code(),
            StatusCode::kInvalidArgument);
}

TEST_P(SurveyStoreTest, BatchesAreBoundedAndCoverEveryRowOnce) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  std::vector<OdometrySample> odometry;
  // Equal times keep insertion order.
  for (int i = 0; i < 10; ++i) odometry.push_back({T(i / 2), 1.0 * i});
  Write([&] { return store().Append<streams::Odometry>(key, odometry); });

  Collector<OdometrySample> three;
  ASSERT_TRUE(store().ForEach<streams::Odometry>(id_, {}, three.fn(), 3).ok());
  EXPECT_THAT(three.batch_sizes, ElementsAre(3, 3, 3, 1));
  EXPECT_EQ(three.records, odometry);
  Collector<OdometrySample> five;
  ASSERT_TRUE(store().ForEach<streams::Odometry>(id_, {}, five.fn(), 5).ok());
  EXPECT_THAT(five.batch_sizes, ElementsAre(5, 5));
  EXPECT_EQ(five.records, odometry);
  Collector<OdometrySample> huge;
  ASSERT_TRUE(store()
                  .ForEach<streams::Odometry>(
                      id_, {}, huge.fn(), std::numeric_limits<size_t>::max())
                  .ok());
  EXPECT_THAT(huge.batch_sizes, ElementsAre(10));
}

TEST_P(SurveyStoreTest, WifiScansAreNeverSplitAcrossBatches) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  std::vector<WifiScan> wifi;
  for (int i = 0; i < 7; ++i) {
    WifiScan scan{T(i), {}};
    // 0, 3, 1, 4, 2, 0, 3 readings: empty scans and scans larger than a
    // batch both fall on batch edges.
    for (int j = 0; j < (i * 3) % 5; ++j) {
      scan.readings.push_back(
          {Bssid(100 * i + j),
           "ap" + std::to_string(j),
           2412 + 5 * j,
           -40.0 - j,
           j % 2 ? std::optional<double>(-90.0 - j) : std::nullopt});
    }
    wifi.push_back(scan);
  }
  Write([&] { return store().Append<streams::Wifi>(key, wifi); });
  for (size_t batch : {1u, 2u, 3u, 7u, 8u}) {
    Collector<WifiScan> w;
    ASSERT_TRUE(store().ForEach<streams::Wifi>(id_, {}, w.fn(), batch).ok());
    EXPECT_EQ(w.records, wifi) << "batch " << batch;
    for (size_t b = 0; b + 1 < w.batch_sizes.size(); ++b)
      EXPECT_EQ(w.batch_sizes[b], batch);
    EXPECT_EQ(w.batch_sizes.size(), (wifi.size() + batch - 1) / batch);
  }
}

TEST_P(SurveyStoreTest, CallbackErrorStopsTheIteration) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  std::vector<SonarReading> sonar;
  for (int i = 0; i < 20; ++i) sonar.push_back({T(i), i % 4, 1.0 + i});
  Write([&] { return store().Append<streams::Sonar>(key, sonar); });
  int calls = 0;
  const Status s = store().ForEach<streams::Sonar>(
      id_,
      {},
      [&](std::span<const SonarReading>) {
        ++calls;
        return CancelledError("enough");
      },
      4);
  EXPECT_EQ(s, CancelledError("enough"));
  EXPECT_EQ(calls, 1);
}

TEST_P(SurveyStoreTest, UnknownSurveyIsNotFoundForEveryReader) {
  const SurveyId unknown("ghost");
  Collector<OdometrySample> o;
  EXPECT_EQ(store().ForEach<streams::Odometry>(unknown, {}, o.fn()).code(),
            StatusCode::kNotFound);
  Collector<OdometryPose> p;
  EXPECT_EQ(store().ForEach<streams::OdometryPoses>(unknown, {}, p.fn()).code(),
            StatusCode::kNotFound);
  Collector<WheelEncoderSample> we;
  EXPECT_EQ(
      store().ForEach<streams::WheelEncoders>(unknown, {}, we.fn()).code(),
      StatusCode::kNotFound);
  Collector<MotorCommand> c;
  EXPECT_EQ(store().ForEach<streams::Commands>(unknown, {}, c.fn()).code(),
            StatusCode::kNotFound);
  Collector<StoredFrame> f;
  EXPECT_EQ(store().ForEach<streams::Frames>(unknown, {}, f.fn()).code(),
            StatusCode::kNotFound);
  Collector<WifiScan> w;
  EXPECT_EQ(store().ForEach<streams::Wifi>(unknown, {}, w.fn()).code(),
            StatusCode::kNotFound);
  Collector<SonarReading> s;
  EXPECT_EQ(store().ForEach<streams::Sonar>(unknown, {}, s.fn()).code(),
            StatusCode::kNotFound);
  Collector<Scan2d> sc;
  EXPECT_EQ(store().ForEach<streams::Scans>(unknown, {}, sc.fn()).code(),
            StatusCode::kNotFound);
  Collector<GroundTruthPose> g;
  EXPECT_EQ(store().ForEach<streams::GroundTruth>(unknown, {}, g.fn()).code(),
            StatusCode::kNotFound);
  EXPECT_EQ(store().Landmarks(unknown).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store().Delete(unknown).code(), StatusCode::kNotFound);
}

TEST_P(SurveyStoreTest, SurveysAreIsolatedAndDeleteCascades) {
  const int64_t a = AddSurvey(MakeRecord("a"));
  const int64_t b = AddSurvey(MakeRecord("b"));
  const std::vector<OdometrySample> odo_a = {{T(1), 1}, {T(2), 2}};
  const std::vector<OdometrySample> odo_b = {{T(1), 10}};
  const std::vector<WifiScan> wifi = {
      {T(1), {{Bssid(1), "x", 2412, -50, std::nullopt}}}};
  const std::vector<StoredLandmark> landmarks = {
      {LandmarkId(1), "i001 x0 y0 t0", 0, 0, 0, std::nullopt}};
  const std::vector<Scan2d> scans = {{T(1), 0, 1, 2, {1.0f}}};
  Write([&]() -> Status {
    for (int64_t key : {a, b}) {
      RFS_RETURN_IF_ERROR(store().Append<streams::Wifi>(key, wifi));
      RFS_RETURN_IF_ERROR(store().AppendLandmarks(key, landmarks));
      RFS_RETURN_IF_ERROR(store().Append<streams::Scans>(key, scans));
    }
    RFS_RETURN_IF_ERROR(store().Append<streams::Odometry>(a, odo_a));
    return store().Append<streams::Odometry>(b, odo_b);
  });
  Collector<OdometrySample> o;
  ASSERT_TRUE(
      store().ForEach<streams::Odometry>(SurveyId("b"), {}, o.fn()).ok());
  EXPECT_EQ(o.records, odo_b);

  ASSERT_TRUE(store().Delete(SurveyId("a")).ok());
  EXPECT_FALSE(store().Find(SurveyId("a"))->has_value());
  EXPECT_EQ(*store().CountSurveys(), 1);
  EXPECT_EQ(Rows("odometry"), 1);
  EXPECT_EQ(Rows("wifi_scans"), 1);
  EXPECT_EQ(Rows("wifi_readings"), 1);
  EXPECT_EQ(Rows("landmarks"), 1);
  EXPECT_EQ(Rows("scans"), 1);
  EXPECT_EQ(store().Delete(SurveyId("a")).code(), StatusCode::kNotFound);
  EXPECT_EQ(store().Landmarks(SurveyId("b"))->size(), 1u);
}

TEST_P(SurveyStoreTest, FrameObjectReferencesFollowEverySurvey) {
  const int64_t a = AddSurvey(MakeRecord("a"));
  const int64_t b = AddSurvey(MakeRecord("b"));
  const std::string shared(64, 's');
  const std::string only_a(64, 'a');
  const std::string depth_b(64, 'd');
  const std::vector<StoredFrame> frames_a = {
      {0, T(1), shared, only_a, "rgb/0.jpg", "depth/0.png"}};
  const std::vector<StoredFrame> frames_b = {
      {0, T(1), shared, depth_b, "rgb/0.jpg", "depth/0.png"}};
  Write([&]() -> Status {
    RFS_RETURN_IF_ERROR(store().Append<streams::Frames>(a, frames_a));
    return store().Append<streams::Frames>(b, frames_b);
  });
  EXPECT_TRUE(*store().IsFrameObjectReferenced(shared));
  EXPECT_TRUE(*store().IsFrameObjectReferenced(only_a));
  EXPECT_TRUE(*store().IsFrameObjectReferenced(depth_b));
  EXPECT_FALSE(*store().IsFrameObjectReferenced(std::string(64, 'x')));

  ASSERT_TRUE(store().Delete(SurveyId("a")).ok());
  EXPECT_TRUE(*store().IsFrameObjectReferenced(shared)) << "b still uses it";
  EXPECT_FALSE(*store().IsFrameObjectReferenced(only_a));
}

TEST_P(SurveyStoreTest, CorruptStoredValuesAreDataLoss) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  // Written behind the store's back, as a damaged or foreign database would
  // hold them; the CHECK constraints are bypassed by turning them off
  // (SQLite) or dropping them (PostgreSQL).
  ASSERT_TRUE(db_->Exec(pg() ? "ALTER TABLE commands DROP CONSTRAINT"
                               " commands_command_check; ALTER TABLE scans"
                               " DROP CONSTRAINT scans_ranges_check"
                             : "PRAGMA ignore_check_constraints = ON")
                  .ok());
  ASSERT_TRUE(
      db_->Exec("INSERT INTO commands (survey, t_ns, command) VALUES (" +
                std::to_string(key) + ", 1, 'jump')")
          .ok());
  ASSERT_TRUE(db_->Exec("INSERT INTO scans (survey, t_ns, angle_min_rad,"
                        " angle_increment_rad, max_range_m, ranges) VALUES (" +
                        std::to_string(key) + ", 1, 0, 0, 0, " +
                        (pg() ? "'\\x000000'" : "x'000000'") + ")")
                  .ok());
  Collector<MotorCommand> c;
  const Status command = store().ForEach<streams::Commands>(id_, {}, c.fn());
  EXPECT_EQ(command.code(), StatusCode::kDataLoss) << command;
  EXPECT_THAT(command.message(), HasSubstr("jump"));
  Collector<Scan2d> s;
  EXPECT_EQ(store().ForEach<streams::Scans>(id_, {}, s.fn()).code(),
            StatusCode::kDataLoss);
}

TEST_P(SurveyStoreTest, HundredThousandOdometryRowsStreamInBoundedBatches) {
  const int64_t key = AddSurvey(MakeRecord(id_.value()));
  constexpr int kRows = 100'000;
  std::vector<OdometrySample> odometry(kRows);
  for (int i = 0; i < kRows; ++i)
    odometry[i] = {T(int64_t{i} * 10'000'000), 0.001 * i};
  Write([&] { return store().Append<streams::Odometry>(key, odometry); });
  size_t seen = 0;
  size_t largest = 0;
  bool in_order = true;
  const Status s = store().ForEach<streams::Odometry>(
      id_, {}, [&](std::span<const OdometrySample> batch) {
        largest = std::max(largest, batch.size());
        for (const auto& sample : batch)
          in_order = in_order && sample == odometry[seen++];
        return Status::Ok();
      });
  ASSERT_TRUE(s.ok()) << s;
  EXPECT_EQ(seen, odometry.size());
  EXPECT_EQ(largest, 4096u);
  EXPECT_TRUE(in_order);
  EXPECT_EQ(store().CountStreams(key)->Of("odometry"), kRows);
}

}  // namespace
}  // namespace rfs::storage
