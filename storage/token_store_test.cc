#include "storage/token_store.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "storage/sha256.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

class TokenStoreTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
  }
  std::optional<Database> db_;
};

RFS_INSTANTIATE_BACKEND_TESTS(TokenStoreTest);

TEST_P(TokenStoreTest, FindsActiveTokensByHashOnly) {
  TokenStore store(*db_);
  const std::string hash = Sha256Hex("rfs_secret");
  auto key =
      store.Insert("robot-1", TokenScope::kUpload, hash, Time::FromNs(5));
  ASSERT_TRUE(key.ok()) << key.status();
  auto found = store.FindActiveByHash(hash);
  ASSERT_TRUE(found.ok());
  ASSERT_TRUE(found->has_value());
  EXPECT_EQ((*found)->name, "robot-1");
  EXPECT_EQ((*found)->scope, TokenScope::kUpload);
  EXPECT_EQ((*found)->key, *key);
  EXPECT_EQ((*found)->created_at, Time::FromNs(5));
  EXPECT_FALSE((*store.FindActiveByHash(Sha256Hex("other"))).has_value());
  // Nothing but the hash is stored.
  EXPECT_EQ(*db_->QueryInt64("SELECT COUNT(*) FROM tokens WHERE "
                             "token_sha256 = '" +
                             hash + "'"),
            1);
}

TEST_P(TokenStoreTest, RevokedTokensAreNotFoundAndFreeTheirName) {
  TokenStore store(*db_);
  const std::string h1 = Sha256Hex("one"), h2 = Sha256Hex("two");
  ASSERT_TRUE(
      store.Insert("ops", TokenScope::kAdmin, h1, Time::FromNs(1)).ok());
  EXPECT_EQ(store.Insert("ops", TokenScope::kAdmin, h2, Time::FromNs(2))
                .status()
                .code(),
            StatusCode::kAlreadyExists);
  ASSERT_TRUE(store.Revoke("ops", Time::FromNs(3)).ok());
  EXPECT_FALSE(store.FindActiveByHash(h1)->has_value());
  EXPECT_EQ(store.Revoke("ops", Time::FromNs(4)).code(), StatusCode::kNotFound);
  ASSERT_TRUE(
      store.Insert("ops", TokenScope::kAnalyst, h2, Time::FromNs(5)).ok());
  auto active = store.List(false);
  ASSERT_TRUE(active.ok());
  ASSERT_EQ(active->size(), 1u);
  EXPECT_EQ((*active)[0].scope, TokenScope::kAnalyst);
  auto all = store.List(true);
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].revoked_at, Time::FromNs(3));
}

TEST_P(TokenStoreTest, RefusesBadNamesHashesAndScopes) {
  TokenStore store(*db_);
  const std::string h = Sha256Hex("x");
  EXPECT_EQ(store.Insert("", TokenScope::kUpload, h, {}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store.Insert("a b", TokenScope::kUpload, h, {}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(store.Insert("ok", TokenScope::kUpload, "abc", {}).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(ParseTokenScope("root").status().code(),
            StatusCode::kInvalidArgument);
  for (TokenScope s : {TokenScope::kUpload,
                       TokenScope::kAnalyst,
                       TokenScope::kLocate,
                       TokenScope::kAdmin}) {
    EXPECT_EQ(*ParseTokenScope(TokenScopeName(s)), s);
  }
}

}  // namespace
}  // namespace rfs::storage
