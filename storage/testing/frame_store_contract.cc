#include "storage/testing/frame_store_contract.h"

#include <gmock/gmock.h>

#include <cmath>
#include <fstream>
#include <map>

namespace rfs::storage::testing {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

void WriteTestFile(const fs::path& path, std::string_view bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

fs::path FrameStoreTest::scratch(const std::string& name) {
  const fs::path dir = s_.dir.path() / "scratch";
  fs::create_directories(dir);
  return dir / name;
}

TEST_P(FrameStoreTest, PutGetIsIdempotentAndCounted) {
  EXPECT_FALSE(*store().Contains(key_));
  EXPECT_EQ(*store().TotalBytes(), 0u);
  auto added = store().PutBytes(key_, bytes_);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_TRUE(*added);
  auto again = store().PutBytes(key_, bytes_);
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_FALSE(*again);
  EXPECT_TRUE(*store().Contains(key_));
  EXPECT_EQ(*store().Get(key_), bytes_);

  const std::string empty_key = Sha256Hex("");
  EXPECT_TRUE(*store().PutBytes(empty_key, ""));
  EXPECT_EQ(*store().Get(empty_key), "");
  EXPECT_EQ(*store().TotalBytes(), bytes_.size());
}

TEST_P(FrameStoreTest, HashMismatchIsRefusedAndStoresNothing) {
  const std::string wrong = Sha256Hex("other bytes");
  auto put = store().PutBytes(wrong, bytes_);
  EXPECT_EQ(put.status().code(), StatusCode::kDataLoss);
  EXPECT_THAT(put.status().message(), HasSubstr(key_));
  EXPECT_FALSE(*store().Contains(wrong));

  const fs::path file = scratch("frame.png");
  WriteTestFile(file, bytes_);
  for (bool move : {false, true}) {
    auto from_file = store().PutFile(wrong, file, move);
    EXPECT_EQ(from_file.status().code(), StatusCode::kDataLoss) << move;
    EXPECT_TRUE(fs::exists(file)) << "a refused file is not consumed";
  }
  EXPECT_FALSE(*store().Contains(wrong));
  EXPECT_EQ(*store().TotalBytes(), 0u);
}

TEST_P(FrameStoreTest, MalformedKeysAreRefusedEverywhere) {
  for (const std::string& bad : {std::string("../../etc/passwd"),
                                 std::string(""),
                                 std::string(63, 'a'),
                                 std::string(65, 'a'),
                                 std::string(64, 'A'),
                                 std::string(62, 'a') + "/x",
                                 std::string(63, 'a') + "g"}) {
    EXPECT_EQ(store().PutBytes(bad, "x").status().code(),
              StatusCode::kInvalidArgument)
        << bad;
    EXPECT_EQ(store().Get(bad).status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(store().Contains(bad).status().code(),
              StatusCode::kInvalidArgument);
    EXPECT_EQ(store().Remove(bad).code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(store().PutFile(bad, scratch("nothing"), false).status().code(),
              StatusCode::kInvalidArgument);
  }
}

TEST_P(FrameStoreTest, MissingObjectsAndFilesAreNotFound) {
  EXPECT_EQ(store().Get(key_).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(store().Remove(key_).code(), StatusCode::kNotFound);
  EXPECT_EQ(store().PutFile(key_, scratch("absent.png"), false).status().code(),
            StatusCode::kNotFound);
  ASSERT_TRUE(store().PutBytes(key_, bytes_).ok());
  ASSERT_TRUE(store().Remove(key_).ok());
  EXPECT_FALSE(*store().Contains(key_));
  EXPECT_EQ(store().Get(key_).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(*store().TotalBytes(), 0u);
}

TEST_P(FrameStoreTest, PutFileCopiesOrMoves) {
  const fs::path copied = scratch("copied.png");
  WriteTestFile(copied, bytes_);
  auto added = store().PutFile(key_, copied, /*move=*/false);
  ASSERT_TRUE(added.ok()) << added.status();
  EXPECT_TRUE(*added);
  EXPECT_TRUE(fs::exists(copied));
  EXPECT_EQ(*store().Get(key_), bytes_);

  // Already present: still verified, and a moved file is consumed.
  const fs::path duplicate = scratch("duplicate.png");
  WriteTestFile(duplicate, bytes_);
  auto dup = store().PutFile(key_, duplicate, /*move=*/true);
  ASSERT_TRUE(dup.ok()) << dup.status();
  EXPECT_FALSE(*dup);
  EXPECT_FALSE(fs::exists(duplicate));

  const std::string depth(300'000, '\x07');
  const std::string depth_key = Sha256Hex(depth);
  const fs::path moved = scratch("moved.png");
  WriteTestFile(moved, depth);
  auto new_move = store().PutFile(depth_key, moved, /*move=*/true);
  ASSERT_TRUE(new_move.ok()) << new_move.status();
  EXPECT_TRUE(*new_move);
  EXPECT_FALSE(fs::exists(moved));
  EXPECT_EQ(*store().Get(depth_key), depth);
  EXPECT_EQ(*store().TotalBytes(), bytes_.size() + depth.size());
}

TEST_P(FrameStoreTest, ForEachObjectListsEveryObjectOnce) {
  const std::string other = "other bytes";
  ASSERT_TRUE(store().PutBytes(key_, bytes_).ok());
  ASSERT_TRUE(store().PutBytes(Sha256Hex(other), other).ok());
  const Time before_listing = Now();
  std::map<std::string, StoredObject> listed;
  ASSERT_TRUE(store()
                  .ForEachObject([&](const StoredObject& object) {
                    EXPECT_TRUE(listed.emplace(object.sha256, object).second)
                        << object.sha256;
                    return Status::Ok();
                  })
                  .ok());
  ASSERT_EQ(listed.size(), 2u);
  EXPECT_EQ(listed[key_].size_bytes, bytes_.size());
  EXPECT_EQ(listed[Sha256Hex(other)].size_bytes, other.size());
  // A store that keeps times reports when the object was written: within
  // the S3 server's one-second resolution of this test's puts.
  if (listed[key_].written != Time()) {
    EXPECT_LT(std::abs((before_listing - listed[key_].written).seconds()), 5.0);
  }
  // A visitor's error stops the listing and comes back.
  int visits = 0;
  const Status stopped = store().ForEachObject([&](const StoredObject&) {
    ++visits;
    return InvalidArgumentError("stop");
  });
  EXPECT_EQ(stopped.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(visits, 1);
}

}  // namespace rfs::storage::testing
