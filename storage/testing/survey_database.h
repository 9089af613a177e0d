#ifndef RFS_STORAGE_TESTING_SURVEY_DATABASE_H_
#define RFS_STORAGE_TESTING_SURVEY_DATABASE_H_

#include <gtest/gtest.h>

#include <optional>
#include <string>

#include "storage/database.h"
#include "storage/survey_store.h"
#include "storage/testing/backend_test.h"

namespace rfs::storage::testing {

// Inserts a survey with no streams (id `id`, a made-up bundle hash) in a
// transaction of its own; its key.
inline StatusOr<int64_t> InsertEmptySurvey(Database& db,
                                           const std::string& id) {
  SurveyRecord s;
  s.id = SurveyId(id);
  s.bundle_sha256 = std::string(64, 'a');
  s.manifest_json = "{}";
  RFS_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db));
  RFS_ASSIGN_OR_RETURN(const int64_t key, SurveyStore(db).InsertSurvey(s));
  RFS_RETURN_IF_ERROR(tx.Commit());
  return key;
}

// A fresh scratch database, on each backend, holding one empty survey, "s1":
// the fixture of the stores whose rows belong to a survey (runs, fingerprint
// maps).
class SurveyDatabaseTest : public BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
    auto inserted = InsertEmptySurvey(*db_, "s1");
    ASSERT_TRUE(inserted.ok()) << inserted.status();
  }

  std::optional<Database> db_;
};

}  // namespace rfs::storage::testing

#endif  // RFS_STORAGE_TESTING_SURVEY_DATABASE_H_
