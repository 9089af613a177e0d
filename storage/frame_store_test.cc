#include "storage/frame_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>

#include "core/testing/test_env.h"
#include "storage/sha256.h"
#include "storage/testing/frame_store_contract.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

namespace fs = std::filesystem;
using testing::FrameStoreTest;
using testing::NamedStoreFactory;
using testing::StoreUnderTest;
using testing::WriteTestFile;

INSTANTIATE_TEST_SUITE_P(
    Stores,
    FrameStoreTest,
    ::testing::Values(NamedStoreFactory{"File",
                                        [](StoreUnderTest& s) {
                                          s.store =
                                              std::make_unique<FileFrameStore>(
                                                  s.dir.path() / "frames");
                                        }},
                      NamedStoreFactory{
                          "SqliteBlob",
                          [](StoreUnderTest& s) {
                            auto db =
                                Database::Open(s.dir.path() / "frames.db",
                                               testing::ScratchOpenOptions());
                            ASSERT_TRUE(db.ok()) << db.status();
                            s.db.emplace(std::move(*db));
                            s.store =
                                std::make_unique<SqliteBlobFrameStore>(*s.db);
                          }}),
    testing::StoreFactoryName);

TEST(FileFrameStoreTest, ObjectsLiveUnderTwoFanOutLevelsAndNoTempRemains) {
  rfs::testing::TempDir dir;
  FileFrameStore store(dir.path() / "frames");
  const std::string bytes = "rgb bytes";
  const std::string key = Sha256Hex(bytes);
  ASSERT_TRUE(store.PutBytes(key, bytes).ok());
  const fs::path expected =
      dir.path() / "frames" / key.substr(0, 2) / key.substr(2, 2) / key;
  EXPECT_EQ(*store.ObjectPath(key), expected);
  EXPECT_TRUE(fs::is_regular_file(expected));
  EXPECT_TRUE(fs::is_empty(dir.path() / "frames" / "tmp"));

  const fs::path source = dir.path() / "copy-me";
  WriteTestFile(source, "copied");
  ASSERT_TRUE(store.PutFile(Sha256Hex("copied"), source, false).ok());
  EXPECT_TRUE(fs::is_empty(dir.path() / "frames" / "tmp"));
}

TEST(FileFrameStoreTest, BatchedPutsAreReadableAndATornObjectIsReplaced) {
  rfs::testing::TempDir dir;
  FileFrameStore store(dir.path() / "frames");
  store.BeginBatch();
  const fs::path a = dir.path() / "a";
  WriteTestFile(a, "depth bytes of frame 1");
  const std::string key = Sha256Hex("depth bytes of frame 1");
  auto added = store.PutFile(key, a, /*move=*/true);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_TRUE(*added);
  EXPECT_FALSE(fs::exists(a));
  ASSERT_TRUE(store.EndBatch().ok());
  EXPECT_EQ(*store.Get(key), "depth bytes of frame 1");

  // A crash inside a batch can leave the object empty under its name; the
  // next put of the same bytes must repair it rather than trust it.
  WriteTestFile(*store.ObjectPath(key), "");
  const fs::path b = dir.path() / "b";
  WriteTestFile(b, "depth bytes of frame 1");
  store.BeginBatch();
  auto again = store.PutFile(key, b, /*move=*/true);
  ASSERT_TRUE(again.ok()) << again.status();
  ASSERT_TRUE(store.EndBatch().ok());
  EXPECT_EQ(*store.Get(key), "depth bytes of frame 1");
  EXPECT_TRUE(store.EndBatch().ok()) << "EndBatch outside a batch is a no-op";
}

TEST(FileFrameStoreTest, StaleTemporariesAreRemovedAndNotCounted) {
  rfs::testing::TempDir dir;
  const fs::path root = dir.path() / "frames";
  FileFrameStore store(root);
  ASSERT_TRUE(store.PutBytes(Sha256Hex("abc"), "abc").ok());
  // What a writer that crashed before its rename leaves behind.
  const fs::path stale = root / "tmp" / "123-0-deadbeef.tmp";
  const fs::path fresh = root / "tmp" / "124-0-cafebabe.tmp";
  WriteTestFile(stale, "partial object");
  WriteTestFile(fresh, "write in progress");
  fs::last_write_time(stale,
                      fs::file_time_type::clock::now() - std::chrono::hours(2));
  EXPECT_EQ(*store.TotalBytes(), 3u);
  auto removed = store.RemoveStaleTemporaries(Duration::FromSeconds(3600));
  ASSERT_TRUE(removed.ok()) << removed.status();
  EXPECT_EQ(*removed, 1);
  EXPECT_FALSE(fs::exists(stale));
  EXPECT_TRUE(fs::exists(fresh));
  EXPECT_EQ(*FileFrameStore(dir.path() / "never-used")
                 .RemoveStaleTemporaries(Duration::FromSeconds(0)),
            0);
}

TEST(FileFrameStoreTest, UnwritableRootIsAnIoError) {
  rfs::testing::TempDir dir;
  // A regular file where the root directory should be.
  const fs::path blocker = dir.path() / "frames";
  WriteTestFile(blocker, "not a directory");
  FileFrameStore store(blocker);
  auto put = store.PutBytes(Sha256Hex("x"), "x");
  EXPECT_EQ(put.status().code(), StatusCode::kIoError) << put.status();
}

TEST(SqliteBlobFrameStoreTest, WritesJoinTheCallersTransaction) {
  rfs::testing::TempDir dir;
  auto db =
      Database::Open(dir.path() / "frames.db", testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok());
  SqliteBlobFrameStore store(*db);
  const std::string key = Sha256Hex("frame");
  {
    auto tx = Transaction::Begin(*db);
    ASSERT_TRUE(tx.ok());
    ASSERT_TRUE(*store.PutBytes(key, "frame"));
    EXPECT_TRUE(*store.Contains(key));
  }
  EXPECT_FALSE(*store.Contains(key)) << "rolled back with the transaction";
  EXPECT_EQ(*store.TotalBytes(), 0u);
}

}  // namespace
}  // namespace rfs::storage
