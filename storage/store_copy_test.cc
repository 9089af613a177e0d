#include "storage/store_copy.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "core/testing/test_env.h"
#include "storage/frame_store.h"
#include "storage/sha256.h"
#include "storage/survey_store.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/frame_store_contract.h"
#include "storage/testing/survey_database.h"

namespace rfs::storage {
namespace {

// A SQLite source with two surveys of three frames each (one image shared by
// both, as content addressing keeps it), and the test's target database on
// each backend, each with a file store.
class StoreCopyTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    auto source = Database::Open(dir_.path() / "source.db",
                                 testing::ScratchOpenOptions());
    ASSERT_TRUE(source.ok()) << source.status();
    source_.emplace(std::move(*source));
    auto target = OpenScratchDatabase();
    ASSERT_TRUE(target.ok()) << target.status();
    target_.emplace(std::move(*target));
    AddSurvey("office-a", {"a0", "a1", "shared"});
    AddSurvey("office-b", {"b0", "b1", "shared"});
  }

  void AddSurvey(const std::string& id,
                 const std::vector<std::string>& images) {
    SurveyRecord s;
    s.id = SurveyId(id);
    s.bundle_sha256 = std::string(64, 'a');
    s.manifest_json = "{\"survey\": \"" + id + "\"}";
    s.duration_s = 12.5;
    std::vector<StoredFrame> frames;
    for (size_t i = 0; i < images.size(); ++i) {
      const std::string rgb = images[i] + "-rgb";
      const std::string depth = images[i] + "-depth";
      ASSERT_TRUE(source_objects_.PutBytes(Sha256Hex(rgb), rgb).ok());
      ASSERT_TRUE(source_objects_.PutBytes(Sha256Hex(depth), depth).ok());
      frames.push_back({static_cast<int64_t>(i),
                        Time::FromSeconds(0.5 * static_cast<double>(i)),
                        Sha256Hex(rgb),
                        Sha256Hex(depth),
                        "rgb/" + rgb,
                        "depth/" + depth});
    }
    auto tx = Transaction::Begin(*source_);
    ASSERT_TRUE(tx.ok());
    SurveyStore store(*source_);
    auto key = store.InsertSurvey(s);
    ASSERT_TRUE(key.ok()) << key.status();
    ASSERT_TRUE(store.Append<streams::Frames>(*key, frames).ok());
    ASSERT_TRUE(tx->Commit().ok());
  }

  StatusOr<StoreCopyReport> Copy(int batch_rows = 2000) {
    StoreCopyOptions options;
    options.batch_rows = batch_rows;
    return CopyStore(
        *source_, source_objects_, *target_, target_objects_, options);
  }

  static const TableCopyCount* Find(const StoreCopyReport& r,
                                    const std::string& table) {
    for (const auto& t : r.tables)
      if (t.table == table) return &t;
    return nullptr;
  }

  std::optional<Database> source_;
  std::optional<Database> target_;
  rfs::testing::TempDir objects_dir_;
  FileFrameStore source_objects_{objects_dir_.path() / "source"};
  FileFrameStore target_objects_{objects_dir_.path() / "target"};
};

TEST_P(StoreCopyTest, CopiesEveryRowAndObjectWithTheirKeys) {
  auto report = Copy();
  ASSERT_TRUE(report.ok()) << report.status();
  // Five distinct images of two kinds each: the shared one is stored once.
  EXPECT_EQ(report->objects, 10);
  EXPECT_EQ(report->objects_copied, 10);
  EXPECT_EQ(report->objects_verified, 10);
  const TableCopyCount* surveys = Find(*report, "surveys");
  const TableCopyCount* frames = Find(*report, "frames");
  ASSERT_NE(surveys, nullptr);
  ASSERT_NE(frames, nullptr);
  EXPECT_EQ(surveys->copied, 2);
  EXPECT_EQ(frames->copied, 6);
  // Parents before children.
  EXPECT_LT(surveys - report->tables.data(), frames - report->tables.data());

  SurveyStore copied(*target_);
  auto b = copied.Find(SurveyId("office-b"));
  ASSERT_TRUE(b.ok() && b->has_value()) << b.status();
  EXPECT_EQ((*b)->manifest_json, "{\"survey\": \"office-b\"}");
  EXPECT_DOUBLE_EQ((*b)->duration_s, 12.5);
  std::vector<StoredFrame> frames_b;
  ASSERT_TRUE(copied
                  .ForEach<streams::Frames>(
                      SurveyId("office-b"),
                      {},
                      [&](std::span<const StoredFrame> batch) {
                        frames_b.insert(
                            frames_b.end(), batch.begin(), batch.end());
                        return Status::Ok();
                      })
                  .ok());
  ASSERT_EQ(frames_b.size(), 3u);
  EXPECT_EQ(frames_b[2].rgb_sha256, Sha256Hex("shared-rgb"));
  EXPECT_EQ(*target_objects_.Get(Sha256Hex("b1-depth")), "b1-depth");

  // A survey added in the target after the copy gets a new key, not one of
  // the copied rows' (PostgreSQL's identity was moved past them).
  auto key = testing::InsertEmptySurvey(*target_, "later");
  ASSERT_TRUE(key.ok()) << key.status();
  EXPECT_EQ(*key, 3);
}

TEST_P(StoreCopyTest, ARerunResumesAndCopiesNothingTwice) {
  ASSERT_TRUE(Copy().ok());
  auto again = Copy();
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_EQ(again->objects_copied, 0);
  for (const auto& t : again->tables) {
    EXPECT_EQ(t.copied, 0) << t.table;
    EXPECT_EQ(t.present, t.source_rows) << t.table;
  }
}

TEST_P(StoreCopyTest, AnInterruptedCopyResumesWhereItStopped) {
  // As after a kill between two batches: two of the six frames and nine of
  // the ten objects had arrived.
  auto first = Copy(/*batch_rows=*/2);
  ASSERT_TRUE(first.ok()) << first.status();
  ASSERT_TRUE(target_->Exec("DELETE FROM frames WHERE key > 2").ok());
  ASSERT_TRUE(target_objects_.Remove(Sha256Hex("b1-rgb")).ok());
  auto resumed = Copy(/*batch_rows=*/2);
  ASSERT_TRUE(resumed.ok()) << resumed.status();
  EXPECT_EQ(resumed->objects_copied, 1);
  EXPECT_EQ(Find(*resumed, "frames")->copied, 4);
  EXPECT_EQ(Find(*resumed, "frames")->present, 2);
  EXPECT_EQ(Find(*resumed, "surveys")->present, 2);
}

TEST_P(StoreCopyTest, RefusesATargetWithOtherDataUnderTheSameIds) {
  ASSERT_TRUE(testing::InsertEmptySurvey(*target_, "someone-else").ok());
  auto report = Copy();
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(report.status().context(), "surveys");
  EXPECT_NE(report.status().message().find("key = 1"), std::string::npos)
      << report.status();
  // Nothing of the refused table went in.
  EXPECT_EQ(*target_->QueryInt64("SELECT COUNT(*) FROM surveys"), 1);
  EXPECT_EQ(*target_->QueryInt64("SELECT COUNT(*) FROM frames"), 0);
}

TEST_P(StoreCopyTest, ACorruptSourceObjectIsRefusedByName) {
  const std::string name = Sha256Hex("a1-rgb");
  auto path = source_objects_.ObjectPath(name);
  ASSERT_TRUE(path.ok());
  testing::WriteTestFile(*path, "not a1-rgb");
  auto report = Copy();
  ASSERT_FALSE(report.ok());
  EXPECT_EQ(report.status().code(), StatusCode::kDataLoss) << report.status();
  EXPECT_NE(report.status().ToString().find(name), std::string::npos)
      << report.status();
}

RFS_INSTANTIATE_BACKEND_TESTS(StoreCopyTest);

}  // namespace
}  // namespace rfs::storage
