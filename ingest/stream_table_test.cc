// Adding a stream is one entry in the stream table plus its record type: this
// test declares a stream that production does not have (a battery's voltage)
// and shows that the bundle writer, reader, validation, statistics and the
// store all handle it with nothing else written for it.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "core/streams.h"
#include "core/testing/test_env.h"
#include "ingest/bundle_reader.h"
#include "ingest/bundle_writer.h"
#include "ingest/testing/synthetic_bundle.h"
#include "ingest/testing/tar_builder.h"
#include "storage/database.h"
#include "storage/survey_store.h"
#include "storage/testing/scratch_database.h"

namespace rfs::ingest {
namespace {

using ::testing::HasSubstr;

// --- The new stream: its record type and its one table entry. --------------

struct BatterySample {
  Time t;
  double voltage_v = 0;
  friend bool operator==(const BatterySample&, const BatterySample&) = default;
};

std::optional<std::string> CheckVoltage(const double& voltage_v) {
  if (voltage_v < 0 || voltage_v > 60)
    return "voltage must be within [0, 60] V";
  return std::nullopt;
}

struct Battery {
  using Record = BatterySample;
  using Row = std::tuple<Time, double>;
  static constexpr std::string_view kName = "battery";
  static constexpr std::string_view kMember = "battery.csv";
  static constexpr std::string_view kTable = "battery";
  static constexpr std::tuple kColumns{
      streams::kTimeColumn,
      streams::Column<double>{.name = "voltage_v", .check = CheckVoltage}};
  static Row ToRow(const Record& r) { return {r.t, r.voltage_v}; }
  static Record FromRow(Row r) { return {std::get<0>(r), std::get<1>(r)}; }
};

using WithBattery = streams::ExtendedList<streams::BuiltinStreams, Battery>;

// ----------------------------------------------------------------------------

std::vector<BatterySample> Samples(Time t0) {
  std::vector<BatterySample> out;
  for (int i = 0; i < 5; ++i)
    out.push_back({t0 + Duration::FromSeconds(i), 24.5 - 0.125 * i});
  return out;
}

TEST(StreamTableTest, ANewStreamIsWrittenReadAndCounted) {
  rfs::testing::TempDir dir;
  testing::SyntheticSurvey survey = testing::MakeSyntheticSurvey();
  const std::vector<BatterySample> battery =
      Samples(survey.manifest.start_time);
  auto writer = BundleWriter::Create(dir.path() / "b.tar", survey.manifest);
  ASSERT_TRUE(writer.ok()) << writer.status();
  ASSERT_TRUE((*writer)->Write<streams::Odometry>(survey.odometry).ok());
  ASSERT_TRUE((*writer)->Write<Battery>(battery).ok());
  auto manifest = (*writer)->Finish();
  ASSERT_TRUE(manifest.ok()) << manifest.status();
  ASSERT_NE(manifest->FindFile("battery.csv"), nullptr);

  MemorySinkOf<WithBattery> sink;
  ValidationReport report;
  auto stats =
      ReadBundleOf<WithBattery>(dir.path() / "b.tar", {}, sink, report);
  ASSERT_TRUE(stats.ok()) << stats.status();
  EXPECT_TRUE(report.ok()) << report.ToString();
  EXPECT_EQ(sink.Of<Battery>(), battery);
  EXPECT_EQ(sink.Of<streams::Odometry>(), survey.odometry);
  const StreamStats counted = stats->Of<Battery>();
  EXPECT_EQ(counted.rows, 5);
  EXPECT_EQ(counted.records, 5);
  EXPECT_EQ(counted.first_time, battery.front().t);
  EXPECT_EQ(counted.last_time, battery.back().t);

  // A reader without the stream in its list refuses the member.
  ValidationReport v1;
  MemorySink plain;
  ASSERT_TRUE(ReadBundle(dir.path() / "b.tar", {}, plain, v1).ok());
  EXPECT_THAT(v1.ToString(),
              HasSubstr("'battery.csv' is not a member that bundle format v1 "
                        "defines"));
}

TEST(StreamTableTest, ABadRowOfTheNewStreamNamesFileLineAndField) {
  rfs::testing::TempDir dir;
  const std::string csv =
      "t_ns,voltage_v\n1000,24.5\n2000,75\n3000,x\n500,24\n";
  testing::TarBuilder tar;
  tar.File("manifest.json",
           testing::ManifestFor("battery-1", {{"battery.csv", csv}}));
  tar.File("battery.csv", csv);
  ASSERT_TRUE(tar.Write(dir.path() / "bad.tar").ok());
  MemorySinkOf<WithBattery> sink;
  ValidationReport report;
  ASSERT_TRUE(
      ReadBundleOf<WithBattery>(dir.path() / "bad.tar", {}, sink, report).ok());
  const std::string text = report.ToString();
  EXPECT_THAT(text,
              HasSubstr("battery.csv:3:voltage_v: voltage must be within "
                        "[0, 60] V"));
  EXPECT_THAT(text, HasSubstr("battery.csv:4:voltage_v:"));
  EXPECT_THAT(text,
              HasSubstr("battery.csv:5:t_ns: time 500 is not after the "
                        "previous row's 1000"));
  EXPECT_EQ(report.error_count(), 3);

  // The writer refuses what the reader would.
  auto writer = BundleWriter::Create(dir.path() / "w.tar",
                                     testing::MakeSyntheticSurvey().manifest);
  ASSERT_TRUE(writer.ok());
  const std::vector<BatterySample> bad = {{Time::FromNs(1), -1}};
  const Status refused = (*writer)->Write<Battery>(bad);
  EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(refused.context(), "battery.csv:voltage_v");
}

TEST(StreamTableTest, ANewStreamIsAppendedToAndReadFromTheStore) {
  rfs::testing::TempDir dir;
  auto db = storage::Database::Open(dir.path() / "s.db",
                                    storage::testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok()) << db.status();
  ASSERT_TRUE(storage::CreateMissingStreamTables<WithBattery>(*db).ok());
  storage::SurveyStore store(*db);
  storage::SurveyRecord record;
  record.id = SurveyId("battery-1");
  const std::vector<BatterySample> battery = Samples(Time::FromNs(1'000));
  {
    auto tx = storage::Transaction::Begin(*db);
    ASSERT_TRUE(tx.ok());
    auto key = store.InsertSurvey(record);
    ASSERT_TRUE(key.ok()) << key.status();
    ASSERT_TRUE(store.Append<Battery>(*key, battery).ok());
    ASSERT_TRUE(tx->Commit().ok());
    auto counts = store.CountStreamsOf<WithBattery>(*key);
    ASSERT_TRUE(counts.ok()) << counts.status();
    EXPECT_EQ(counts->Of("battery"), 5);
  }
  auto all = store.Read<Battery>(record.id);
  ASSERT_TRUE(all.ok()) << all.status();
  EXPECT_EQ(*all, battery);
  auto window = store.Read<Battery>(record.id, {battery[1].t, battery[3].t});
  ASSERT_TRUE(window.ok());
  EXPECT_EQ(
      *window,
      std::vector<BatterySample>(battery.begin() + 1, battery.begin() + 4));
  // A consumer asks for the streams it needs by their traits.
  auto inputs =
      store.ReadStreams<streams::StreamList<Battery, streams::Odometry>>(
          record.id);
  ASSERT_TRUE(inputs.ok()) << inputs.status();
  EXPECT_EQ(inputs->Of<Battery>(), battery);
  EXPECT_TRUE(inputs->Of<streams::Odometry>().empty());
  // A NaN never reaches the table: the codec refuses it.
  auto tx = storage::Transaction::Begin(*db);
  ASSERT_TRUE(tx.ok());
  const std::vector<BatterySample> nan = {{Time::FromNs(9), std::nan("")}};
  const Status s = store.Append<Battery>(1, nan);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(s.context(), "battery[0]");
}

}  // namespace
}  // namespace rfs::ingest
