#include "storage/store_location.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/testing/test_env.h"
#include "storage/data_dir.h"
#include "storage/s3_frame_store.h"

namespace rfs::storage {
namespace {

StoreLocation Location(std::string data,
                       std::string db,
                       std::string objects,
                       std::string endpoint = "") {
  StoreLocation l;
  l.data = data;
  l.db = std::move(db);
  l.objects = std::move(objects);
  l.s3_endpoint = std::move(endpoint);
  return l;
}

TEST(StoreLocationTest, TheDataDirectoryIsTheEmbeddedDefault) {
  const StoreLocation l = StoreLocation::Directory("/srv/rfs");
  ASSERT_TRUE(l.Validate().ok());
  EXPECT_TRUE(l.embedded_db());
  EXPECT_TRUE(l.file_objects());
  EXPECT_EQ(l.DatabaseUrl(), "sqlite:/srv/rfs/rfsurvey.db");
  EXPECT_EQ(l.ObjectsDir(), "/srv/rfs/frames");
  EXPECT_EQ(
      l.Describe(),
      "database sqlite:/srv/rfs/rfsurvey.db, objects file:/srv/rfs/frames");
}

TEST(StoreLocationTest, UrlsNameEachStore) {
  const StoreLocation l =
      Location("/var/rfs", "sqlite:/db", "file:/mnt/objects");
  ASSERT_TRUE(l.Validate().ok());
  EXPECT_EQ(l.DatabaseUrl(), "sqlite:/db/rfsurvey.db");
  EXPECT_EQ(l.ObjectsDir(), "/mnt/objects");

  const StoreLocation shared =
      Location("",
               "postgresql://rfs:secret@db.example:5432/rfsurvey",
               "s3://surveys/site-a/",
               "https://s3.example");
  ASSERT_TRUE(shared.Validate().ok()) << shared.Validate();
  EXPECT_FALSE(shared.embedded_db());
  EXPECT_FALSE(shared.file_objects());
  EXPECT_TRUE(shared.DatabaseDir().empty());
  EXPECT_TRUE(shared.ObjectsDir().empty());
  // No password in what logs and errors show.
  EXPECT_EQ(shared.Describe(),
            "database postgresql://db.example:5432/rfsurvey, objects "
            "s3://surveys/site-a/ at https://s3.example");
}

TEST(StoreLocationTest, BadFlagsAreNamed) {
  struct Case {
    StoreLocation location;
    std::string flag;
  };
  const Case cases[] = {
      {Location("/d", "mysql://x", ""), "--db"},
      {Location("/d", "sqlite:", ""), "--db"},
      {Location("/d", "", "ftp://x"), "--objects"},
      {Location("/d", "", "file:"), "--objects"},
      {Location("/d", "", "s3://"), "--objects"},
      {Location("/d", "", "s3://bucket"), "--s3-endpoint"},
      {Location("", "", ""), "--data"},
      {Location("", "postgresql://h/db", ""), "--data"},
  };
  for (const Case& c : cases) {
    const Status s = c.location.Validate();
    EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << c.flag;
    EXPECT_EQ(s.context(), c.flag) << s;
  }
  // The password of a mistyped URL stays out of the message.
  const Status s = Location("/d", "postgress://u:hunter2@h/db", "").Validate();
  EXPECT_EQ(s.message().find("hunter2"), std::string::npos) << s;
}

TEST(StoreLocationTest, AnS3StoreWithoutCredentialsSaysWhichVariable) {
  ::unsetenv("AWS_ACCESS_KEY_ID");
  ::unsetenv("AWS_SECRET_ACCESS_KEY");
  const StoreLocation l =
      Location("/d", "", "s3://bucket/prefix", "http://127.0.0.1:1");
  auto store = l.OpenObjects();
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(store.status().ToString().find("AWS_ACCESS_KEY_ID"),
            std::string::npos)
      << store.status();
}

TEST(StoreLocationTest, WithoutADataDirectoryTheSpoolIsTemporary) {
  rfs::testing::TempDir tmp;
  StoreLocation l = Location("",
                             "sqlite:" + (tmp.path() / "db").string(),
                             "file:" + (tmp.path() / "objects").string());
  std::filesystem::path spool;
  {
    auto dir = DataDir::Open(l, /*create=*/true);
    ASSERT_TRUE(dir.ok()) << dir.status();
    spool = dir->spool_dir();
    EXPECT_TRUE(std::filesystem::is_directory(spool));
    EXPECT_TRUE(std::filesystem::exists(tmp.path() / "db" / "rfsurvey.db"));
    EXPECT_TRUE(std::filesystem::is_directory(tmp.path() / "objects"));
    DataDir moved = std::move(*dir);
    EXPECT_EQ(moved.spool_dir(), spool);
    EXPECT_TRUE(std::filesystem::is_directory(spool));
  }
  EXPECT_FALSE(std::filesystem::exists(spool));
}

}  // namespace
}  // namespace rfs::storage
