#include "storage/object_gc.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <string>

#include "core/testing/test_env.h"
#include "storage/frame_store.h"
#include "storage/sha256.h"
#include "storage/survey_store.h"
#include "storage/testing/survey_database.h"

namespace rfs::storage {
namespace {

// One survey whose frame names two objects, beside two objects no row names.
class ObjectGcTest : public testing::SurveyDatabaseTest {
 protected:
  void SetUp() override {
    testing::SurveyDatabaseTest::SetUp();
    for (const char* bytes : {"rgb", "depth", "orphan-1", "orphan-22"})
      ASSERT_TRUE(objects_.PutBytes(Sha256Hex(bytes), bytes).ok());
    const std::vector<StoredFrame> frames = {{0,
                                              Time::FromSeconds(1),
                                              Sha256Hex("rgb"),
                                              Sha256Hex("depth"),
                                              "rgb/0.png",
                                              "depth/0.png"}};
    auto tx = Transaction::Begin(*db_);
    ASSERT_TRUE(tx.ok());
    auto key =
        db_->QueryInt64("SELECT key FROM surveys WHERE survey_id = 's1'");
    ASSERT_TRUE(key.ok()) << key.status();
    ASSERT_TRUE(SurveyStore(*db_).Append<streams::Frames>(*key, frames).ok());
    ASSERT_TRUE(tx->Commit().ok());
  }

  // Backdates an object's time of writing by `hours`.
  void Age(const std::string& bytes, double hours) {
    auto path = objects_.ObjectPath(Sha256Hex(bytes));
    ASSERT_TRUE(path.ok());
    struct timespec times[2];
    const int64_t ns = (Now() - Duration::FromSeconds(hours * 3600)).ns();
    times[0] = times[1] = {ns / 1'000'000'000, ns % 1'000'000'000};
    ASSERT_EQ(::utimensat(AT_FDCWD, path->c_str(), times, 0), 0);
  }

  StatusOr<ObjectGcReport> Collect(bool dry_run = false) {
    ObjectGcOptions options;
    options.now = Now();
    options.dry_run = dry_run;
    return CollectObjectGarbage(*db_, objects_, options);
  }

  rfs::testing::TempDir objects_dir_;
  FileFrameStore objects_{objects_dir_.path()};
};

TEST_P(ObjectGcTest, RemovesOnlyOldUnreferencedObjects) {
  for (const char* bytes : {"rgb", "depth", "orphan-1"}) Age(bytes, 30);
  Age("orphan-22", 2);  // Unreferenced but young: an ingest may want it.
  auto report = Collect();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->listed, 4);
  EXPECT_EQ(report->listed_bytes, 3u + 5u + 8u + 9u);
  EXPECT_EQ(report->referenced, 2);
  EXPECT_EQ(report->young, 1);
  EXPECT_EQ(report->removed, 1);
  EXPECT_EQ(report->removed_bytes, 8u);
  EXPECT_FALSE(*objects_.Contains(Sha256Hex("orphan-1")));
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("orphan-22")));
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("rgb")));
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("depth")));
}

TEST_P(ObjectGcTest, ADryRunCountsAndDeletesNothing) {
  Age("orphan-1", 30);
  Age("orphan-22", 30);
  auto report = Collect(/*dry_run=*/true);
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->removed, 2);
  EXPECT_EQ(report->removed_bytes, 17u);
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("orphan-1")));
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("orphan-22")));
}

TEST_P(ObjectGcTest, APutOfAStoredObjectRestartsItsGrace) {
  // A survey was deleted long ago; a new ingest of the same images finds
  // them stored and has not committed yet.
  Age("orphan-1", 30);
  ASSERT_FALSE(*objects_.PutBytes(Sha256Hex("orphan-1"), "orphan-1"));
  auto report = Collect();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->removed, 0);
  EXPECT_TRUE(*objects_.Contains(Sha256Hex("orphan-1")));
}

TEST_P(ObjectGcTest, ASurveyDeletedFreesItsObjectsAfterTheGrace) {
  for (const char* bytes : {"rgb", "depth", "orphan-1", "orphan-22"})
    Age(bytes, 30);
  ASSERT_TRUE(SurveyStore(*db_).Delete(SurveyId("s1")).ok());
  auto report = Collect();
  ASSERT_TRUE(report.ok()) << report.status();
  EXPECT_EQ(report->referenced, 0);
  EXPECT_EQ(report->removed, 4);
  EXPECT_EQ(*objects_.TotalBytes(), 0u);
}

RFS_INSTANTIATE_BACKEND_TESTS(ObjectGcTest);

}  // namespace
}  // namespace rfs::storage
