#include "storage/s3_frame_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <random>
#include <thread>

#include "storage/sha256.h"
#include "storage/testing/frame_store_contract.h"
#include "storage/testing/swift_server.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;
using testing::FrameStoreTest;
using ::testing::HasSubstr;
using testing::SwiftServer;

constexpr char kBucket[] = "rfs-frames";

// One Swift for the whole binary (it takes seconds to start), started by
// the first test that needs it, on the main thread (see SwiftServer), and
// stopped at exit. Each store gets a key prefix of its own, so tests do not
// see each other's objects.
struct SharedSwift {
  StatusOr<std::unique_ptr<SwiftServer>> server = SwiftServer::Start();
  Status bucket = server.ok() ? (*server)->CreateBucket(kBucket) : Status::Ok();
  int stores = 0;
};

SharedSwift& Shared() {
  static SharedSwift shared;
  return shared;
}

// Fails the calling test when Swift did not come up: an S3 store that
// cannot be tested has not passed.
SwiftServer* Swift() {
  SharedSwift& shared = Shared();
  EXPECT_TRUE(shared.server.ok()) << shared.server.status();
  EXPECT_TRUE(shared.bucket.ok()) << shared.bucket;
  return shared.server.ok() && shared.bucket.ok() ? shared.server->get()
                                                  : nullptr;
}

S3FrameStoreOptions StoreOptions(const SwiftServer& swift) {
  S3FrameStoreOptions options;
  options.s3 = swift.ClientOptions(kBucket);
  options.key_prefix = "test/" + std::to_string(++Shared().stores);
  return options;
}

std::unique_ptr<S3FrameStore> OpenStore(const S3FrameStoreOptions& options) {
  auto store = S3FrameStore::Open(options);
  EXPECT_TRUE(store.ok()) << store.status();
  return store.ok() ? *std::move(store) : nullptr;
}

INSTANTIATE_TEST_SUITE_P(Stores,
                         FrameStoreTest,
                         ::testing::Values(testing::NamedStoreFactory{
                             "S3",
                             [](testing::StoreUnderTest& s) {
                               SwiftServer* swift = Swift();
                               ASSERT_NE(swift, nullptr);
                               s.store = OpenStore(StoreOptions(*swift));
                               ASSERT_NE(s.store, nullptr);
                             }}),
                         testing::StoreFactoryName);

class S3FrameStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    swift_ = Swift();
    ASSERT_NE(swift_, nullptr);
    options_ = StoreOptions(*swift_);
    store_ = OpenStore(options_);
    ASSERT_NE(store_, nullptr);
  }

  SwiftServer* swift_ = nullptr;
  S3FrameStoreOptions options_;
  std::unique_ptr<S3FrameStore> store_;
};

TEST_F(S3FrameStoreTest, ObjectsLiveUnderThePrefixWithTwoFanOutLevels) {
  const std::string bytes = "rgb bytes";
  const std::string key = Sha256Hex(bytes);
  ASSERT_TRUE(*store_->PutBytes(key, bytes));
  const std::string object_key = options_.key_prefix + "/" + key.substr(0, 2) +
                                 "/" + key.substr(2, 2) + "/" + key;
  EXPECT_EQ(*store_->ObjectKey(key), object_key);
  auto head = store_->client().HeadObject(object_key);
  ASSERT_TRUE(head.ok()) << head.status();
  ASSERT_TRUE(head->has_value());
  EXPECT_EQ((*head)->size_bytes, bytes.size());
}

TEST_F(S3FrameStoreTest, CorruptObjectIsDataLossAndAPutRepairsIt) {
  const std::string bytes(3000, 'd');
  const std::string key = Sha256Hex(bytes);
  ASSERT_TRUE(*store_->PutBytes(key, bytes));
  // Other bytes under this key, written past the store.
  ASSERT_TRUE(store_->client().PutObject(*store_->ObjectKey(key), "rot").ok());
  const auto got = store_->Get(key);
  EXPECT_EQ(got.status().code(), StatusCode::kDataLoss) << got.status();
  EXPECT_THAT(got.status().message(), HasSubstr(Sha256Hex("rot")));
  // A put finds the object's size wrong and replaces it.
  auto again = store_->PutBytes(key, bytes);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_TRUE(*again);
  EXPECT_EQ(*store_->Get(key), bytes);
}

TEST_F(S3FrameStoreTest, WrongSecretIsRefusedNamingEndpointAndBucket) {
  S3FrameStoreOptions wrong = options_;
  wrong.s3.credentials.secret_access_key = "not-the-secret";
  auto store = S3FrameStore::Open(wrong);
  ASSERT_FALSE(store.ok());
  const Status& status = store.status();
  EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition) << status;
  EXPECT_THAT(status.message(), HasSubstr("HTTP 403 SignatureDoesNotMatch"));
  EXPECT_THAT(status.message(), HasSubstr("(1 attempt)")) << "not retried";
  EXPECT_EQ(status.context(), swift_->endpoint_url() + "/" + kBucket);

  auto unchecked = S3FrameStore::Create(wrong);
  ASSERT_TRUE(unchecked.ok()) << unchecked.status();
  const auto put = (*unchecked)->PutBytes(Sha256Hex("x"), "x");
  EXPECT_EQ(put.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(put.status().message(),
              HasSubstr("GET answered HTTP 403 SignatureDoesNotMatch"));
}

TEST_F(S3FrameStoreTest, MissingBucketIsAFailedPrecondition) {
  S3FrameStoreOptions missing = options_;
  missing.s3.bucket = "no-such-bucket";
  auto store = S3FrameStore::Open(missing);
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(store.status().message(), HasSubstr("HTTP 404 NoSuchBucket"));
  EXPECT_THAT(store.status().context(), HasSubstr("/no-such-bucket"));
}

// Bytes that no two parts share, from a seeded generator.
std::string PseudoRandomBytes(size_t size, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::string bytes(size, '\0');
  for (size_t i = 0; i < size; i += 8) {
    const uint64_t word = rng();
    for (size_t j = 0; j < 8 && i + j < size; ++j)
      bytes[i + j] = static_cast<char>(word >> (8 * j));
  }
  return bytes;
}

TEST_F(S3FrameStoreTest, LargeFileGoesUpInPartsAndComesBackIdentical) {
  S3FrameStoreOptions multipart = options_;
  multipart.s3.part_size_bytes = 5u << 20;
  multipart.s3.multipart_threshold_bytes = 5u << 20;
  auto store = OpenStore(multipart);
  ASSERT_NE(store, nullptr);
  const std::string bytes = PseudoRandomBytes(12u << 20, 7);
  const std::string key = Sha256Hex(bytes);
  rfs::testing::TempDir dir;
  const fs::path file = dir.path() / "bundle.tar";
  testing::WriteTestFile(file, bytes);

  const uint64_t before = store->client().requests_sent();
  auto added = store->PutFile(key, file, /*move=*/true);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_TRUE(*added);
  EXPECT_FALSE(fs::exists(file));
  // HEAD, create, three parts (5 + 5 + 2 MiB), complete.
  EXPECT_EQ(store->client().requests_sent() - before, 6u);

  std::vector<S3StoredObject> listed;
  ASSERT_TRUE(store
                  ->List("",
                         [&](const S3StoredObject& object) {
                           listed.push_back(object);
                           return Status::Ok();
                         })
                  .ok());
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].sha256, key);
  EXPECT_EQ(listed[0].size_bytes, bytes.size());
  const auto head = store->client().HeadObject(listed[0].key);
  ASSERT_TRUE(head.ok() && head->has_value()) << head.status();
  EXPECT_THAT((*head)->etag, HasSubstr("-3")) << "S3's mark of 3 parts";
  auto got = store->Get(key);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_TRUE(*got == bytes) << "the object differs from the file";
  EXPECT_EQ(*store->TotalBytes(), bytes.size());
}

TEST_F(S3FrameStoreTest, ListingFollowsContinuationTokens) {
  S3FrameStoreOptions paged = options_;
  paged.s3.list_max_keys = 2;
  auto store = OpenStore(paged);
  ASSERT_NE(store, nullptr);
  std::vector<std::string> keys;
  uint64_t total = 0;
  for (int i = 0; i < 5; ++i) {
    const std::string bytes(100 + i, static_cast<char>('a' + i));
    keys.push_back(Sha256Hex(bytes));
    total += bytes.size();
    ASSERT_TRUE(*store->PutBytes(keys.back(), bytes));
  }
  std::sort(keys.begin(), keys.end());

  const auto now = std::chrono::system_clock::now().time_since_epoch();
  const int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(now).count();
  std::vector<std::string> listed;
  const uint64_t before = store->client().requests_sent();
  ASSERT_TRUE(store
                  ->List("",
                         [&](const S3StoredObject& object) {
                           listed.push_back(object.sha256);
                           // Swift's clock is this machine's.
                           EXPECT_NEAR(
                               object.last_modified.ns(), now_ns, 600e9);
                           return Status::Ok();
                         })
                  .ok());
  EXPECT_EQ(store->client().requests_sent() - before, 3u) << "pages of 2";
  EXPECT_EQ(listed, keys);
  EXPECT_EQ(*store->TotalBytes(), total);

  // One fan-out folder only.
  const std::string folder = keys[0].substr(0, 2) + "/";
  std::vector<std::string> in_folder;
  ASSERT_TRUE(store
                  ->List(folder,
                         [&](const S3StoredObject& object) {
                           in_folder.push_back(object.sha256);
                           return Status::Ok();
                         })
                  .ok());
  std::vector<std::string> expected;
  for (const auto& k : keys)
    if (k.starts_with(keys[0].substr(0, 2))) expected.push_back(k);
  EXPECT_EQ(in_folder, expected);
}

TEST_F(S3FrameStoreTest, OneStoreServesManyThreads) {
  constexpr int kThreads = 4, kPerThread = 6;
  std::vector<std::thread> threads;
  std::vector<Status> failures(kThreads);
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < kPerThread && failures[t].ok(); ++i) {
        const std::string bytes = std::to_string(t) + "/" + std::to_string(i);
        auto put = store_->PutBytes(Sha256Hex(bytes), bytes);
        if (put.ok())
          put = store_->Get(Sha256Hex(bytes)).status().ok()
                    ? put
                    : StatusOr<bool>(DataLossError("reread"));
        if (!put.ok()) failures[t] = put.status();
      }
    });
  }
  for (auto& thread : threads) thread.join();
  for (const Status& failure : failures) EXPECT_TRUE(failure.ok()) << failure;
  int listed = 0;
  ASSERT_TRUE(store_
                  ->List("",
                         [&](const S3StoredObject&) {
                           ++listed;
                           return Status::Ok();
                         })
                  .ok());
  EXPECT_EQ(listed, kThreads * kPerThread);
}

TEST_F(S3FrameStoreTest, PutRidesOutAnObjectServerOutage) {
  const std::string bytes = "frame taken while the store was down";
  const std::string key = Sha256Hex(bytes);
  ASSERT_TRUE(swift_->StopObjectServer().ok());

  // Without retries the first 503 is the answer.
  S3FrameStoreOptions no_retries = options_;
  no_retries.s3.retry.max_attempts = 1;
  auto impatient = OpenStore(no_retries);
  ASSERT_NE(impatient, nullptr);
  const auto refused = impatient->PutBytes(key, bytes);
  EXPECT_EQ(refused.status().code(), StatusCode::kIoError) << refused.status();
  EXPECT_THAT(refused.status().message(),
              HasSubstr("object store unavailable: HEAD answered HTTP 503"));

  // With retries the put waits for the object server, which comes back
  // after a second (started on this thread: see SwiftServer).
  S3FrameStoreOptions patient = options_;
  patient.s3.retry = {.max_attempts = 60,
                      .initial_backoff_s = 0.1,
                      .backoff_multiplier = 2,
                      .max_backoff_s = 0.5,
                      .seed = 3};
  auto store = OpenStore(patient);
  ASSERT_NE(store, nullptr);
  const uint64_t before = store->client().requests_sent();
  auto put = std::async(std::launch::async,
                        [&] { return store->PutBytes(key, bytes); });
  std::this_thread::sleep_for(std::chrono::seconds(1));
  ASSERT_TRUE(swift_->StartObjectServer().ok());
  const auto added = put.get();
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_TRUE(*added);
  EXPECT_GT(store->client().requests_sent() - before, 2u) << "it was retried";
  EXPECT_EQ(*store->Get(key), bytes);
}

}  // namespace
}  // namespace rfs::storage
