#ifndef RFS_STORAGE_TESTING_BACKEND_TEST_H_
#define RFS_STORAGE_TESTING_BACKEND_TEST_H_

#include <gtest/gtest.h>

#include <string>

#include "core/testing/test_env.h"
#include "storage/database.h"
#include "storage/testing/postgres_server.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage::testing {

// The base of a test suite that runs on every backend: instantiate it with
// RFS_INSTANTIATE_BACKEND_TESTS and each test runs on a fresh SQLite file and
// on a fresh database of the test binary's PostgreSQL server.
class BackendTest : public ::testing::TestWithParam<SqlBackend> {
 protected:
  bool pg() const { return GetParam() == SqlBackend::kPostgres; }

  // This test's database, made at the first call (on the test's thread: it
  // is not thread-safe); every connection opened by the test goes to it.
  const std::string& url() {
    if (url_.empty()) {
      auto url = ScratchDatabaseUrl(
          GetParam(),
          dir_.path(),
          ::testing::UnitTest::GetInstance()->current_test_info()->name());
      // A server that cannot start fails the test with its reason.
      EXPECT_TRUE(url.ok()) << url.status();
      url_ = url.ok() ? *url : "postgresql://unavailable";
    }
    return url_;
  }

  // A connection to this test's database, migrated, without fsync.
  StatusOr<Database> OpenScratchDatabase() {
    return Database::OpenUrl(url(), ScratchOpenOptions());
  }

  rfs::testing::TempDir dir_;

 private:
  std::string url_;
};

}  // namespace rfs::storage::testing

#define RFS_INSTANTIATE_BACKEND_TESTS(suite)                     \
  INSTANTIATE_TEST_SUITE_P(                                      \
      Backends,                                                  \
      suite,                                                     \
      ::testing::Values(::rfs::storage::SqlBackend::kSqlite,     \
                        ::rfs::storage::SqlBackend::kPostgres),  \
      [](const auto& info) {                                     \
        return ::rfs::storage::testing::BackendName(info.param); \
      })

#endif  // RFS_STORAGE_TESTING_BACKEND_TEST_H_
