#include "server/auth/auth.h"

#include <gtest/gtest.h>

#include "core/testing/test_env.h"
#include "storage/data_dir.h"
#include "storage/sha256.h"
#include "storage/testing/scratch_database.h"

namespace rfs::server::auth {
namespace {

TEST(AuthTest, TokensAreRandomAndOnlyTheirHashIsStored) {
  rfs::testing::TempDir dir;
  auto db = storage::Database::Open(dir.path() / "a.db",
                                    storage::testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok());
  auto made = CreateToken(*db, "robot-1", TokenScope::kUpload);
  ASSERT_TRUE(made.ok()) << made.status();
  EXPECT_EQ(made->secret.substr(0, 4), "rfs_");
  EXPECT_EQ(made->secret.size(), 4u + 43u);
  EXPECT_EQ(
      *db->QueryInt64("SELECT COUNT(*) FROM tokens WHERE token_sha256 = '" +
                      storage::Sha256Hex(made->secret) + "'"),
      1);
  auto other = CreateToken(*db, "robot-2", TokenScope::kUpload);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(other->secret, made->secret);

  auto who = Authenticate(*db, made->secret);
  ASSERT_TRUE(who.ok());
  ASSERT_TRUE(who->has_value());
  EXPECT_EQ((*who)->name, "robot-1");
  EXPECT_EQ((*who)->token_key, made->key);
  EXPECT_FALSE(Authenticate(*db, made->secret + "x")->has_value());
  EXPECT_FALSE(Authenticate(*db, "")->has_value());
  ASSERT_TRUE(storage::TokenStore(*db).Revoke("robot-1", Time::FromNs(2)).ok());
  EXPECT_FALSE(Authenticate(*db, made->secret)->has_value());
}

TEST(AuthTest, AdminImpliesEveryScope) {
  const ScopeSet analyst{TokenScope::kAnalyst};
  EXPECT_TRUE(analyst.Admits(TokenScope::kAnalyst));
  EXPECT_TRUE(analyst.Admits(TokenScope::kAdmin));
  EXPECT_FALSE(analyst.Admits(TokenScope::kUpload));
  EXPECT_FALSE(analyst.Admits(TokenScope::kLocate));
  EXPECT_TRUE(ScopeSet::Any().Admits(TokenScope::kLocate));
  EXPECT_EQ(analyst.Names(), (std::vector<std::string>{"analyst", "admin"}));
  EXPECT_EQ(ScopeSet::Any().Names(), std::vector<std::string>{"any"});
}

}  // namespace
}  // namespace rfs::server::auth
