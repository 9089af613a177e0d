#ifndef RFS_STORAGE_TESTING_SURVEY_DATABASE_H_
#define RFS_STORAGE_TESTING_SURVEY_DATABASE_H_

#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "storage/database.h"
#include "storage/survey_store.h"
#include "storage/testing/backend_test.h"

namespace rfs::storage::testing {

// A fresh scratch database, on each backend, holding one empty survey, "s1":
// the fixture of the stores whose rows belong to a survey (runs, fingerprint
// maps).
class SurveyDatabaseTest : public BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
    SurveyRecord s;
    s.id = SurveyId("s1");
    s.bundle_sha256 = std::string(64, 'a');
    s.manifest_json = "{}";
    auto tx = Transaction::Begin(*db_);
    ASSERT_TRUE(tx.ok());
    auto inserted = SurveyStore(*db_).InsertSurvey(s);
    ASSERT_TRUE(inserted.ok()) << inserted.status();
    ASSERT_TRUE(tx->Commit().ok());
  }

  std::optional<Database> db_;
};

}  // namespace rfs::storage::testing

#endif  // RFS_STORAGE_TESTING_SURVEY_DATABASE_H_
