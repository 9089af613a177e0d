#include "storage/schema.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/testing/test_env.h"
#include "storage/sql_dialect.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

using ::testing::HasSubstr;

std::set<std::string> Tables(Database& db) {
  std::set<std::string> names;
  auto stmt = db.Prepare(
      db.backend() == SqlBackend::kPostgres
          ? "SELECT tablename FROM pg_catalog.pg_tables WHERE schemaname ="
            " current_schema() AND tablename <> 'schema_version'"
          : "SELECT name FROM sqlite_schema WHERE type = 'table'"
            " AND name NOT LIKE 'sqlite_%'");
  EXPECT_TRUE(stmt.ok()) << stmt.status();
  while (*stmt->Step()) names.insert(std::string(stmt->ColumnText(0)));
  return names;
}

// The built-in steps followed by `extra`, renumbered after them.
std::vector<Migration> WithExtraSteps(std::vector<Migration> extra) {
  std::vector<Migration> steps(SchemaMigrations().begin(),
                               SchemaMigrations().end());
  for (Migration& m : extra) {
    m.version = static_cast<int>(steps.size()) + 1;
    steps.push_back(m);
  }
  return steps;
}

class DatabaseSchemaTest : public testing::BackendTest {
 protected:
  StatusOr<Database> Open() { return OpenScratchDatabase(); }
};

RFS_INSTANTIATE_BACKEND_TESTS(DatabaseSchemaTest);

TEST_P(DatabaseSchemaTest, NewDatabaseHasEveryTableAtTheLatestVersion) {
  auto db = Open();
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_EQ(LatestSchemaVersion(), 4);
  EXPECT_EQ(*SchemaVersion(*db), LatestSchemaVersion());
  EXPECT_EQ(
      Tables(*db),
      (std::set<std::string>{"blobs",         "commands",    "fingerprint_maps",
                             "frames",        "groundtruth", "jobs",
                             "landmarks",     "odometry",    "odometry_poses",
                             "run_artifacts", "run_poses",   "runs",
                             "scans",         "sonar",       "surveys",
                             "tokens",        "uploads",     "wheel_encoders",
                             "wifi_readings", "wifi_scans"}));
  EXPECT_TRUE(*TableExists(*db, "surveys"));
  EXPECT_FALSE(*TableExists(*db, "no_such_table"));
}

// The stream tables are read by (survey, t_ns) in time then insertion order:
// every such query must search the index and never sort (SQLite's planner;
// PostgreSQL's picks by statistics, so there the index itself is checked).
TEST_P(DatabaseSchemaTest, StreamReadsUseTheTimeIndexWithoutSorting) {
  auto db = Open();
  ASSERT_TRUE(db.ok());
  for (const std::string table : {"odometry",
                                  "odometry_poses",
                                  "wheel_encoders",
                                  "commands",
                                  "frames",
                                  "wifi_scans",
                                  "sonar",
                                  "scans",
                                  "groundtruth"}) {
    if (GetParam() == SqlBackend::kPostgres) {
      auto def =
          db->Prepare("SELECT indexdef FROM pg_indexes WHERE indexname = ?");
      ASSERT_TRUE(def.ok()) << def.status();
      ASSERT_TRUE(def->Bind(1, table + "_by_time").ok());
      ASSERT_TRUE(*def->Step()) << table;
      EXPECT_THAT(
          std::string(def->ColumnText(0)),
          HasSubstr("ON public." + table + " USING btree (survey, t_ns)"));
      continue;
    }
    auto plan = db->Prepare("EXPLAIN QUERY PLAN SELECT * FROM " + table +
                            " WHERE survey = 1 AND t_ns BETWEEN 0 AND 10"
                            " ORDER BY t_ns, key");
    ASSERT_TRUE(plan.ok()) << plan.status();
    std::string details;
    while (*plan->Step()) details += std::string(plan->ColumnText(3)) + "\n";
    EXPECT_THAT(details,
                HasSubstr("INDEX " + table + "_by_time (survey=? AND t_ns"))
        << details;
    EXPECT_THAT(details, ::testing::Not(HasSubstr("TEMP B-TREE"))) << details;
  }
}

TEST(SqliteSchemaTest, WifiJoinReadsInIndexOrderWithoutSorting) {
  rfs::testing::TempDir dir;
  auto db = Database::Open(dir.path() / "s.db", testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok());
  auto plan = db->Prepare(
      "EXPLAIN QUERY PLAN SELECT s.key, r.key FROM wifi_scans s"
      " LEFT JOIN wifi_readings r ON r.scan = s.key WHERE s.survey = 1"
      " AND s.t_ns BETWEEN 0 AND 10 ORDER BY s.t_ns, s.key, r.key");
  ASSERT_TRUE(plan.ok());
  std::string details;
  while (*plan->Step()) details += std::string(plan->ColumnText(3)) + "\n";
  EXPECT_THAT(details, HasSubstr("wifi_scans_by_time"));
  EXPECT_THAT(details, HasSubstr("wifi_readings_by_scan"));
  EXPECT_THAT(details, ::testing::Not(HasSubstr("TEMP B-TREE"))) << details;
}

TEST_P(DatabaseSchemaTest, ReopeningKeepsDataAndVersion) {
  {
    auto db = Open();
    ASSERT_TRUE(db.ok());
    auto insert = db->Prepare("INSERT INTO blobs VALUES (?, 1, ?)");
    ASSERT_TRUE(insert.ok()) << insert.status();
    ASSERT_TRUE(
        insert->BindAll(std::string(64, 'a'), Blob{std::string(1, '\0')}).ok());
    ASSERT_TRUE(insert->Run().ok());
  }
  auto db = Open();
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_EQ(*SchemaVersion(*db), LatestSchemaVersion());
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM blobs"), 1);
}

TEST_P(DatabaseSchemaTest, NewerDatabaseIsRefused) {
  {
    auto db = Open();
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(SetSchemaVersion(*db, 42).ok());
  }
  auto db = Open();
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(db.status().message(), HasSubstr("version 42 is newer"));
  EXPECT_THAT(
      db.status().message(),
      HasSubstr("knows (" + std::to_string(LatestSchemaVersion()) + ")"));
}

TEST_P(DatabaseSchemaTest, AppendedStepIsAppliedOnceAndThenRequiredByOpen) {
  auto db = Open();
  ASSERT_TRUE(db.ok());
  const auto steps = WithExtraSteps(
      {{0,
        "later runs",
        "CREATE TABLE later_runs (key INTEGER PRIMARY KEY, survey INTEGER"
        " NOT NULL REFERENCES surveys (key) ON DELETE CASCADE) STRICT;"}});
  const int next = LatestSchemaVersion() + 1;
  ASSERT_TRUE(Migrate(*db, steps).ok());
  EXPECT_EQ(*SchemaVersion(*db), next);
  EXPECT_TRUE(Tables(*db).contains("later_runs"));
  // Running again is a no-op (the CREATE would fail if it ran twice).
  ASSERT_TRUE(Migrate(*db, steps).ok());
  EXPECT_EQ(*SchemaVersion(*db), next);
  // This build knows only the built-in versions.
  EXPECT_EQ(Open().status().code(), StatusCode::kFailedPrecondition);
}

TEST_P(DatabaseSchemaTest, FailingStepLeavesThePreviousVersionUntouched) {
  auto db = Open();
  ASSERT_TRUE(db.ok());
  const auto steps = WithExtraSteps(
      {{0, "broken", "CREATE TABLE half (x INTEGER); CREATE TABLE oops ("}});
  const Status s = Migrate(*db, steps);
  EXPECT_EQ(s.code(), StatusCode::kInternal) << s;
  EXPECT_THAT(s.context(),
              HasSubstr("schema migration to version " +
                        std::to_string(LatestSchemaVersion() + 1)));
  EXPECT_EQ(*SchemaVersion(*db), LatestSchemaVersion());
  EXPECT_FALSE(Tables(*db).contains("half"));
  EXPECT_FALSE(db->InTransaction());
}

// A step that makes a parent table p with one row and a child c referring
// to it.
constexpr Migration kParentAndChild{
    0,
    "parent and child",
    "CREATE TABLE p (key INTEGER PRIMARY KEY, name TEXT) STRICT;"
    "CREATE TABLE c (key INTEGER PRIMARY KEY, p INTEGER NOT NULL"
    " REFERENCES p (key) ON DELETE CASCADE) STRICT;"
    "INSERT INTO p VALUES (1, 'a'); INSERT INTO c VALUES (1, 1);"};

// SQLite finds the dangling row with foreign_key_check before the commit,
// PostgreSQL at the INSERT; either way the step is rolled back.
TEST_P(DatabaseSchemaTest, StepThatLeavesADanglingReferenceIsRolledBack) {
  auto db = Open();
  ASSERT_TRUE(db.ok());
  std::vector<Migration> steps = WithExtraSteps(
      {kParentAndChild, {0, "orphan a child", "INSERT INTO c VALUES (2, 99)"}});
  const Status orphaned = Migrate(*db, steps);
  EXPECT_EQ(orphaned.code(), StatusCode::kFailedPrecondition) << orphaned;
  EXPECT_THAT(orphaned.message(),
              HasSubstr(GetParam() == SqlBackend::kPostgres
                            ? "violates foreign key constraint"
                            : "of table c refers"));
  EXPECT_EQ(*SchemaVersion(*db), LatestSchemaVersion() + 1);
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM c"), 1) << "rolled back";
}

TEST(SqliteSchemaTest, StepMayRebuildAParentTableWithoutCascading) {
  rfs::testing::TempDir dir;
  auto db = Database::Open(dir.path() / "s.db", testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok());
  std::vector<Migration> steps =
      WithExtraSteps({kParentAndChild,
                      // SQLite's table rebuild: the DROP would delete the child
                      // row if foreign keys were enforced.
                      {0,
                       "rebuild the parent",
                       "CREATE TABLE p_new (key INTEGER PRIMARY KEY, name TEXT,"
                       " extra INTEGER) STRICT;"
                       "INSERT INTO p_new SELECT key, name, 0 FROM p;"
                       "DROP TABLE p; ALTER TABLE p_new RENAME TO p;"}});
  const Status rebuilt = Migrate(*db, steps);
  ASSERT_TRUE(rebuilt.ok()) << rebuilt;
  const int rebuilt_version = LatestSchemaVersion() + 2;
  EXPECT_EQ(*SchemaVersion(*db), rebuilt_version);
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM c"), 1);
  EXPECT_EQ(*db->QueryInt64("SELECT extra FROM p WHERE key = 1"), 0);
  EXPECT_EQ(*db->QueryInt64("PRAGMA foreign_keys"), 1) << "restored";

  steps.push_back(
      {rebuilt_version + 1, "orphan the child", "DELETE FROM p WHERE key = 1"});
  const Status orphaned = Migrate(*db, steps);
  EXPECT_EQ(orphaned.code(), StatusCode::kFailedPrecondition) << orphaned;
  EXPECT_THAT(orphaned.message(), HasSubstr("of table c refers"));
  EXPECT_EQ(*SchemaVersion(*db), rebuilt_version);
  EXPECT_EQ(*db->QueryInt64("SELECT COUNT(*) FROM p"), 1) << "rolled back";
  EXPECT_EQ(*db->QueryInt64("PRAGMA foreign_keys"), 1) << "restored";
}

TEST_P(DatabaseSchemaTest, MisnumberedStepsAndOpenTransactionsAreRefused) {
  auto db = Open();
  ASSERT_TRUE(db.ok());
  const Migration gap[] = {{1, "a", "SELECT 1"}, {3, "b", "SELECT 1"}};
  EXPECT_EQ(Migrate(*db, gap).code(), StatusCode::kInternal);
  auto tx = Transaction::Begin(*db);
  ASSERT_TRUE(tx.ok());
  EXPECT_EQ(Migrate(*db).code(), StatusCode::kFailedPrecondition);
}

// Two connections open a new database at once: each step is applied once.
TEST_P(DatabaseSchemaTest, ConcurrentOpensMigrateOnce) {
  const std::string database = url();  // Made once, before the threads.
  std::vector<StatusOr<Database>> opened;
  std::vector<std::thread> threads;
  std::mutex mu;
  for (int i = 0; i < 3; ++i) {
    threads.emplace_back([&] {
      auto db = Database::OpenUrl(database, testing::ScratchOpenOptions());
      std::lock_guard lock(mu);
      opened.push_back(std::move(db));
    });
  }
  for (auto& t : threads) t.join();
  for (auto& db : opened) {
    ASSERT_TRUE(db.ok()) << db.status();
    auto version = SchemaVersion(*db);
    ASSERT_TRUE(version.ok()) << version.status();
    EXPECT_EQ(*version, LatestSchemaVersion());
  }
}

TEST(SchemaStepsTest, EveryBuiltInStepIsNumberedAndDescribed) {
  int expected = 1;
  for (const Migration& m : SchemaMigrations()) {
    EXPECT_EQ(m.version, expected++);
    EXPECT_FALSE(m.description.empty());
    EXPECT_FALSE(m.sql.empty());
  }
}

// SQLite runs the steps as released, byte for byte (the schema of existing
// files must not move); PostgreSQL gets them in its words.
TEST(SchemaStepsTest, StepsRenderUnchangedForSqliteAndTranslatedForPostgres) {
  for (const Migration& m : SchemaMigrations()) {
    EXPECT_EQ(RenderDdl(m.sql, kSqliteDialect), m.sql) << m.version;
    const std::string pg = RenderDdl(m.sql, kPostgresDialect);
    for (const char* sqlite_only :
         {"STRICT", "ROWID", " INTEGER", " REAL", " BLOB"}) {
      EXPECT_THAT(pg, ::testing::Not(HasSubstr(sqlite_only)))
          << m.version << ":\n"
          << pg;
    }
  }
  EXPECT_EQ(RenderDdl("CREATE TABLE t (key INTEGER PRIMARY KEY, text TEXT,"
                      " r REAL CHECK (r > 0), b BLOB, 'INTEGER' TEXT) STRICT,"
                      " WITHOUT ROWID; -- REAL\n",
                      kPostgresDialect),
            "CREATE TABLE t (key BIGINT GENERATED BY DEFAULT AS IDENTITY"
            " PRIMARY KEY, text TEXT, r DOUBLE PRECISION CHECK (r > 0),"
            " b BYTEA, 'INTEGER' TEXT); -- REAL\n");
}

}  // namespace
}  // namespace rfs::storage
