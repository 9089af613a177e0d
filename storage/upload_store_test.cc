#include "storage/upload_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "storage/job_store.h"
#include "storage/sha256.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

Time T(int64_t s) { return Time::FromNs(s * 1'000'000'000); }

UploadRecord MakeUpload(const std::string& id, int64_t expires_s = 100) {
  UploadRecord r;
  r.id = id;
  r.length_bytes = 1000;
  r.sha256 = Sha256Hex(id);
  r.filename = "survey.tar";
  r.metadata = "filename c3VydmV5LnRhcg==";
  r.created_at = T(1);
  r.updated_at = T(1);
  r.expires_at = T(expires_s);
  return r;
}

class UploadStoreTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
  }
  std::optional<Database> db_;
};

RFS_INSTANTIATE_BACKEND_TESTS(UploadStoreTest);

const std::string kA(32, 'a');
const std::string kB(32, 'b');

TEST_P(UploadStoreTest, RoundTripsAndSavesProgress) {
  UploadStore store(*db_);
  const UploadRecord r = MakeUpload(kA);
  ASSERT_TRUE(store.Insert(r).ok());
  EXPECT_EQ(**store.Find(kA), r);
  EXPECT_EQ(store.Insert(r).code(), StatusCode::kAlreadyExists);
  ASSERT_TRUE(store.SaveProgress(kA, 400, T(200), T(2)).ok());
  auto got = **store.Find(kA);
  EXPECT_EQ(got.offset_bytes, 400);
  EXPECT_EQ(got.expires_at, T(200));
  EXPECT_EQ(got.updated_at, T(2));
  EXPECT_EQ(store.SaveProgress(kA, 1001, T(200), T(2)).code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store.SaveProgress(kB, 1, T(200), T(2)).code(),
            StatusCode::kNotFound);
  EXPECT_FALSE(store.Find(kB)->has_value());
}

TEST_P(UploadStoreTest, CompletesWithItsJobOnlyOnce) {
  UploadStore store(*db_);
  JobStore jobs(*db_);
  ASSERT_TRUE(store.Insert(MakeUpload(kA)).ok());
  NewJob job;
  job.kind = "ingest";
  const JobId id = *jobs.Enqueue(job, T(3));
  ASSERT_TRUE(store.MarkComplete(kA, id, T(3)).ok());
  auto got = **store.Find(kA);
  EXPECT_EQ(got.state, UploadState::kComplete);
  EXPECT_EQ(got.offset_bytes, got.length_bytes);
  EXPECT_EQ(got.job, id);
  EXPECT_EQ(got.completed_at, T(3));
  EXPECT_EQ((**store.FindByJob(id)).id, kA);
  EXPECT_EQ(store.MarkComplete(kA, id, T(4)).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(store.SaveProgress(kA, 10, T(9), T(4)).code(),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(store.MarkFailed(kA, "{}", T(4)).code(),
            StatusCode::kFailedPrecondition);
}

TEST_P(UploadStoreTest, ExpiryFailureListingAndDelete) {
  UploadStore store(*db_);
  ASSERT_TRUE(store.Insert(MakeUpload(kA, 10)).ok());
  ASSERT_TRUE(store.Insert(MakeUpload(kB, 50)).ok());
  auto expired = store.ListExpired(T(20));
  ASSERT_TRUE(expired.ok());
  ASSERT_EQ(expired->size(), 1u);
  EXPECT_EQ((*expired)[0].id, kA);
  ASSERT_TRUE(store.MarkExpired(kA, T(20)).ok());
  EXPECT_TRUE(store.ListExpired(T(20))->empty());
  ASSERT_TRUE(
      store.MarkFailed(kB, R"({"code":"checksum_mismatch"})", T(21)).ok());
  EXPECT_EQ((**store.Find(kB)).error_json, R"({"code":"checksum_mismatch"})");

  UploadFilter f;
  f.state = UploadState::kExpired;
  auto listed = store.List(f);
  ASSERT_TRUE(listed.ok()) << listed.status();
  ASSERT_EQ(listed->size(), 1u);
  f.state.reset();
  f.sha256 = Sha256Hex(kB);
  auto by_sha = store.List(f);
  ASSERT_EQ(by_sha->size(), 1u);
  EXPECT_EQ((*by_sha)[0].id, kB);
  ASSERT_TRUE(store.Delete(kA).ok());
  EXPECT_EQ(store.Delete(kA).code(), StatusCode::kNotFound);
  EXPECT_EQ(store.List({})->size(), 1u);
}

TEST_P(UploadStoreTest, RefusesMalformedRecords) {
  UploadStore store(*db_);
  EXPECT_EQ(store.Insert(MakeUpload("short")).code(),
            StatusCode::kInvalidArgument);
  UploadRecord r = MakeUpload(kA);
  r.sha256 = "nothex";
  EXPECT_EQ(store.Insert(r).code(), StatusCode::kInvalidArgument);
  r = MakeUpload(kA);
  r.length_bytes = 0;
  EXPECT_EQ(store.Insert(r).code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(IsUploadId(kA));
  EXPECT_FALSE(IsUploadId(std::string(32, 'A')));
}

}  // namespace
}  // namespace rfs::storage
