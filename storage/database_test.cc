#include "storage/database.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>

#include "core/testing/test_env.h"
#include "storage/internal/sqlite_error.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

using ::testing::HasSubstr;

class DatabaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto db = Database::Open(path(), testing::ScratchOpenOptions());
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
    ASSERT_TRUE(db_->Exec("CREATE TABLE parent (key INTEGER PRIMARY KEY,"
                          " name TEXT NOT NULL UNIQUE) STRICT;"
                          "CREATE TABLE child (key INTEGER PRIMARY KEY,"
                          " parent INTEGER NOT NULL REFERENCES parent (key)"
                          " ON DELETE CASCADE,"
                          " value REAL CHECK (value IS NULL OR value >= 0))"
                          " STRICT;")
                    .ok());
  }

  std::filesystem::path path() const { return dir_.path() / "test.db"; }
  Database& db() { return *db_; }

  rfs::testing::TempDir dir_;
  std::optional<Database> db_;
};

TEST_F(DatabaseTest, OpenSetsWalForeignKeysSynchronousAndBusyTimeout) {
  auto defaults = Database::Open(path());
  ASSERT_TRUE(defaults.ok()) << defaults.status();
  auto mode = defaults->Prepare("PRAGMA journal_mode");
  ASSERT_TRUE(mode.ok()) << mode.status();
  ASSERT_TRUE(*mode->Step());
  EXPECT_EQ(mode->ColumnText(0), "wal");
  EXPECT_EQ(*defaults->QueryInt64("PRAGMA foreign_keys"), 1);
  EXPECT_EQ(*defaults->QueryInt64("PRAGMA synchronous"), 1);  // NORMAL
  EXPECT_EQ(*defaults->QueryInt64("PRAGMA busy_timeout"), 5000);
  EXPECT_EQ(defaults->path(), path());

  OpenOptions options;
  options.synchronous = OpenOptions::Synchronous::kFull;
  options.busy_timeout_ms = 250;
  auto full = Database::Open(path(), options);
  ASSERT_TRUE(full.ok()) << full.status();
  EXPECT_EQ(*full->QueryInt64("PRAGMA synchronous"), 2);  // FULL
  EXPECT_EQ(*full->QueryInt64("PRAGMA busy_timeout"), 250);
  EXPECT_EQ(*db().QueryInt64("PRAGMA synchronous"), 0);  // OFF (scratch)
}

TEST_F(DatabaseTest, OpenInMissingDirectoryIsIoErrorAndCreatesNothing) {
  const auto missing = dir_.path() / "no" / "such" / "dir" / "x.db";
  auto db = Database::Open(missing, testing::ScratchOpenOptions());
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), StatusCode::kIoError) << db.status();
  EXPECT_EQ(db.status().context(), missing.string());
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "no"));

  OpenOptions no_create;
  no_create.create_if_missing = false;
  auto absent = Database::Open(dir_.path() / "absent.db", no_create);
  EXPECT_EQ(absent.status().code(), StatusCode::kIoError) << absent.status();
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "absent.db"));

  OpenOptions negative;
  negative.busy_timeout_ms = -1;
  EXPECT_EQ(Database::Open(path(), negative).status().code(),
            StatusCode::kInvalidArgument);
}

TEST_F(DatabaseTest, RandomBytesFileIsDataLossNotACrash) {
  const auto corrupt = dir_.path() / "corrupt.db";
  {
    std::mt19937 rng(7);
    std::ofstream out(corrupt, std::ios::binary);
    for (int i = 0; i < 64 * 1024; ++i) out.put(static_cast<char>(rng()));
  }
  auto db = Database::Open(corrupt, testing::ScratchOpenOptions());
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), StatusCode::kDataLoss) << db.status();
  EXPECT_THAT(db.status().message(), HasSubstr("not a database"));
}

TEST_F(DatabaseTest, BindAndReadEveryType) {
  auto insert = db().Prepare("SELECT ?, ?, ?, ?, ?, ?, ?, ?");
  ASSERT_TRUE(insert.ok()) << insert.status();
  const std::string text_with_nul("a\0b", 3);
  const std::string blob_bytes("\0\x01\xff", 3);
  ASSERT_TRUE(insert
                  ->BindAll(std::numeric_limits<int64_t>::min(),
                            -0.0,
                            std::string_view(text_with_nul),
                            Blob{blob_bytes},
                            std::nullopt,
                            Blob{std::string_view()},
                            std::optional<double>(),
                            std::optional<double>(2.5))
                  .ok());
  auto row = insert->Step();
  ASSERT_TRUE(row.ok()) << row.status();
  ASSERT_TRUE(*row);
  EXPECT_EQ(insert->ColumnCount(), 8);
  EXPECT_EQ(insert->ColumnInt64(0), std::numeric_limits<int64_t>::min());
  EXPECT_TRUE(std::signbit(insert->ColumnDouble(1)));
  EXPECT_EQ(insert->ColumnText(2), text_with_nul);
  EXPECT_EQ(insert->ColumnBlob(3), blob_bytes);
  EXPECT_TRUE(insert->ColumnIsNull(4));
  EXPECT_FALSE(insert->ColumnIsNull(5)) << "an empty blob is not NULL";
  EXPECT_EQ(insert->ColumnBlob(5).size(), 0u);
  EXPECT_EQ(insert->ColumnOptionalDouble(6), std::nullopt);
  EXPECT_EQ(insert->ColumnOptionalDouble(7), 2.5);
  EXPECT_FALSE(*insert->Step());

  // Reset keeps the bindings, so the same row comes back.
  insert->Reset();
  ASSERT_TRUE(*insert->Step());
  EXPECT_EQ(insert->ColumnText(2), text_with_nul);
  insert->Reset();
  insert->ClearBindings();
  ASSERT_TRUE(*insert->Step());
  EXPECT_TRUE(insert->ColumnIsNull(0));
}

TEST_F(DatabaseTest, ReadBlobReadsWholeValuesByRowid) {
  ASSERT_TRUE(db().Exec("CREATE TABLE b (data BLOB, n INTEGER) STRICT").ok());
  std::string big(300'000, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7);
  auto insert = db().Prepare("INSERT INTO b (data, n) VALUES (?, 1)");
  ASSERT_TRUE(insert.ok());
  ASSERT_TRUE(insert->Bind(1, Blob{big}).ok());
  ASSERT_TRUE(insert->Run().ok());
  const int64_t rowid = db().LastInsertRowId();
  insert->Reset();
  ASSERT_TRUE(insert->Bind(1, Blob{""}).ok());
  ASSERT_TRUE(insert->Run().ok());

  auto no_copy = db().Prepare("INSERT INTO b (data, n) VALUES (?, 2)");
  ASSERT_TRUE(no_copy.ok());
  ASSERT_TRUE(no_copy->BindBlobNoCopy(1, big).ok());
  ASSERT_TRUE(no_copy->Run().ok());
  EXPECT_EQ(*db().ReadBlob("b", "data", db().LastInsertRowId()), big);

  auto read = db().ReadBlob("b", "data", rowid);
  ASSERT_TRUE(read.ok()) << read.status();
  EXPECT_EQ(*read, big);
  EXPECT_EQ(*db().ReadBlob("b", "data", rowid + 1), "");
  EXPECT_EQ(db().ReadBlob("b", "data", 999).status().code(),
            StatusCode::kNotFound);
  EXPECT_EQ(db().ReadBlob("b", "n", rowid).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(db().ReadBlob("nope", "data", rowid).status().code(),
            StatusCode::kInternal);
}

TEST_F(DatabaseTest, NanIsRefusedBecauseSqliteWouldStoreNull) {
  auto stmt = db().Prepare("SELECT ?");
  ASSERT_TRUE(stmt.ok());
  const Status s = stmt->Bind(1, std::nan(""));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("NaN"));
  EXPECT_TRUE(stmt->Bind(1, std::numeric_limits<double>::infinity()).ok());
}

TEST_F(DatabaseTest, BadSqlIsInternalAndNamesTheSql) {
  auto bad = db().Prepare("SELEKT 1");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInternal);
  EXPECT_THAT(bad.status().message(), HasSubstr("SELEKT 1"));
  EXPECT_THAT(bad.status().message(), HasSubstr("syntax error"));

  auto two = db().Prepare("SELECT 1; SELECT 2");
  EXPECT_EQ(two.status().code(), StatusCode::kInternal);
  EXPECT_THAT(two.status().message(), HasSubstr("one statement"));
  EXPECT_TRUE(db().Prepare("SELECT 1;  \n").ok());
  EXPECT_EQ(db().Prepare("  ").status().code(), StatusCode::kInternal);

  const std::string long_sql = "SELECT " + std::string(500, 'x') + " FROM";
  const Status exec = db().Exec(long_sql);
  EXPECT_EQ(exec.code(), StatusCode::kInternal);
  EXPECT_THAT(exec.message(), HasSubstr("..."));
  EXPECT_LT(exec.message().size(), 400u);

  auto range = db().Prepare("SELECT ?");
  ASSERT_TRUE(range.ok());
  EXPECT_EQ(range->Bind(2, int64_t{1}).code(), StatusCode::kInternal);
}

TEST_F(DatabaseTest, ConstraintViolationsMapToTheirCodes) {
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('a')").ok());
  EXPECT_EQ(db().LastInsertRowId(), 1);
  EXPECT_EQ(db().Changes(), 1);

  const Status unique = db().Exec("INSERT INTO parent (name) VALUES ('a')");
  EXPECT_EQ(unique.code(), StatusCode::kAlreadyExists) << unique;
  EXPECT_THAT(unique.message(), HasSubstr("SQLITE_CONSTRAINT_UNIQUE"));

  const Status pk = db().Exec("INSERT INTO parent (key, name) VALUES (1, 'b')");
  EXPECT_EQ(pk.code(), StatusCode::kAlreadyExists) << pk;

  auto fk = db().Prepare("INSERT INTO child (parent, value) VALUES (?, ?)");
  ASSERT_TRUE(fk.ok());
  ASSERT_TRUE(fk->BindAll(int64_t{99}, 1.0).ok());
  const Status fk_status = fk->Run();
  EXPECT_EQ(fk_status.code(), StatusCode::kFailedPrecondition) << fk_status;
  EXPECT_THAT(fk_status.message(), HasSubstr("FOREIGN KEY"));

  const Status not_null = db().Exec("INSERT INTO parent (name) VALUES (NULL)");
  EXPECT_EQ(not_null.code(), StatusCode::kInvalidArgument) << not_null;
  const Status check =
      db().Exec("INSERT INTO child (parent, value) VALUES (1, -1)");
  EXPECT_EQ(check.code(), StatusCode::kInvalidArgument) << check;
  const Status type =
      db().Exec("INSERT INTO child (parent, value) VALUES (1, 'text')");
  EXPECT_EQ(type.code(), StatusCode::kInvalidArgument) << type;

  // The cascade is on because foreign_keys=ON.
  ASSERT_TRUE(
      db().Exec("INSERT INTO child (parent, value) VALUES (1, 2)").ok());
  ASSERT_TRUE(db().Exec("DELETE FROM parent WHERE key = 1").ok());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM child"), 0);
  EXPECT_EQ(db().QueryInt64("SELECT 1 WHERE 0").status().code(),
            StatusCode::kNotFound);
}

TEST_F(DatabaseTest, BusyIsFailedPreconditionAfterTheTimeout) {
  OpenOptions impatient = testing::ScratchOpenOptions();
  impatient.busy_timeout_ms = 0;
  auto other = Database::Open(path(), impatient);
  ASSERT_TRUE(other.ok()) << other.status();
  auto held = Transaction::Begin(db());
  ASSERT_TRUE(held.ok()) << held.status();
  auto blocked = Transaction::Begin(*other);
  ASSERT_FALSE(blocked.ok());
  EXPECT_EQ(blocked.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_THAT(blocked.status().message(), HasSubstr("database is busy"));
  EXPECT_THAT(blocked.status().message(), HasSubstr("SQLITE_BUSY"));
  // Readers are not blocked by the writer in WAL mode.
  EXPECT_EQ(*other->QueryInt64("SELECT COUNT(*) FROM parent"), 0);
}

TEST_F(DatabaseTest, DiskFullIsResourceExhausted) {
  ASSERT_TRUE(db().Exec("CREATE TABLE big (data BLOB) STRICT").ok());
  const int64_t pages = *db().QueryInt64("PRAGMA page_count");
  ASSERT_TRUE(
      db().Exec("PRAGMA max_page_count = " + std::to_string(pages + 4)).ok());
  auto insert = db().Prepare("INSERT INTO big (data) VALUES (?)");
  ASSERT_TRUE(insert.ok());
  const std::string chunk(64 * 1024, 'x');
  ASSERT_TRUE(insert->Bind(1, Blob{chunk}).ok());
  const Status full = insert->Run();
  EXPECT_EQ(full.code(), StatusCode::kResourceExhausted) << full;
  EXPECT_THAT(full.message(), HasSubstr("SQLITE_FULL"));
}

TEST_F(DatabaseTest, CommittedTransactionPersists) {
  {
    auto tx = Transaction::Begin(db());
    ASSERT_TRUE(tx.ok()) << tx.status();
    EXPECT_TRUE(db().InTransaction());
    ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('kept')").ok());
    ASSERT_TRUE(tx->Commit().ok());
    EXPECT_FALSE(db().InTransaction());
    EXPECT_EQ(tx->Commit().code(), StatusCode::kFailedPrecondition);
    EXPECT_EQ(tx->Rollback().code(), StatusCode::kFailedPrecondition);
  }
  auto reopened = Database::Open(path(), testing::ScratchOpenOptions());
  ASSERT_TRUE(reopened.ok());
  EXPECT_EQ(*reopened->QueryInt64("SELECT COUNT(*) FROM parent"), 1);
}

TEST_F(DatabaseTest, DestroyedOrRolledBackTransactionLeavesNothing) {
  {
    auto tx = Transaction::Begin(db());
    ASSERT_TRUE(tx.ok());
    ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('gone')").ok());
  }
  EXPECT_FALSE(db().InTransaction());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 0);

  auto tx = Transaction::Begin(db(), Transaction::Mode::kDeferred);
  ASSERT_TRUE(tx.ok());
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('gone')").ok());
  ASSERT_TRUE(tx->Rollback().ok());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 0);
}

TEST_F(DatabaseTest, TransactionsDoNotNestAndMoveKeepsOwnership) {
  auto outer = Transaction::Begin(db(), Transaction::Mode::kExclusive);
  ASSERT_TRUE(outer.ok());
  auto inner = Transaction::Begin(db());
  EXPECT_EQ(inner.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_TRUE(db().InTransaction()) << "the failed Begin must not end outer";

  Transaction moved = std::move(*outer);
  EXPECT_EQ(outer->Commit().code(), StatusCode::kFailedPrecondition);
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('m')").ok());
  ASSERT_TRUE(moved.Commit().ok());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 1);
}

TEST_F(DatabaseTest, StatementMayOutliveItsDatabase) {
  auto stmt = db().Prepare("SELECT 1");
  ASSERT_TRUE(stmt.ok());
  db_.reset();
  Statement survivor = std::move(*stmt);
  EXPECT_EQ(survivor.sql(), "SELECT 1");
}

TEST_F(DatabaseTest,
       BackupIsOneSnapshotInOneFileWhileAWriterHoldsItsTransaction) {
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('a')").ok());
  // Another connection writes and has not committed: the copy has only what
  // was committed, and is taken without waiting for the writer.
  auto writer = Database::Open(path(), testing::ScratchOpenOptions());
  ASSERT_TRUE(writer.ok());
  auto tx = Transaction::Begin(*writer);
  ASSERT_TRUE(tx.ok());
  ASSERT_TRUE(writer->Exec("INSERT INTO parent (name) VALUES ('b')").ok());
  const auto copy = dir_.path() / "copy.db";
  ASSERT_TRUE(db().BackupTo(copy).ok());
  ASSERT_TRUE(tx->Commit().ok());
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "copy.db-wal"));
  // The copy is in rollback-journal mode until something opens it.
  std::ifstream header(copy, std::ios::binary);
  char bytes[20];
  header.read(bytes, sizeof(bytes));
  EXPECT_EQ(bytes[18], 1);  // File format 1: legacy (rollback) journal.
  OpenOptions as_found = testing::ScratchOpenOptions();
  as_found.create_if_missing = false;
  as_found.migrate = false;
  auto opened = Database::Open(copy, as_found);
  ASSERT_TRUE(opened.ok()) << opened.status();
  EXPECT_EQ(*opened->QueryInt64("SELECT COUNT(*) FROM parent"), 1);
  EXPECT_EQ(*opened->QueryInt64("PRAGMA user_version"),
            *db().QueryInt64("PRAGMA user_version"));
  EXPECT_EQ(db().BackupTo(copy).code(), StatusCode::kAlreadyExists);
  EXPECT_EQ(db().BackupTo(dir_.path() / "missing" / "copy.db").code(),
            StatusCode::kIoError);
}

TEST(DatabaseErrorMappingTest, EveryResultCodeFamilyHasItsStatusCode) {
  using internal::StatusCodeForSqlite;
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_OK), StatusCode::kOk);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_DONE), StatusCode::kOk);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_UNIQUE),
            StatusCode::kAlreadyExists);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_PRIMARYKEY),
            StatusCode::kAlreadyExists);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_FOREIGNKEY),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_TRIGGER),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_NOTNULL),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CONSTRAINT_CHECK),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_BUSY), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_BUSY_SNAPSHOT),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_LOCKED),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_READONLY),
            StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CORRUPT), StatusCode::kDataLoss);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CORRUPT_INDEX), StatusCode::kDataLoss);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_NOTADB), StatusCode::kDataLoss);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_FULL), StatusCode::kResourceExhausted);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_NOMEM), StatusCode::kResourceExhausted);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_TOOBIG), StatusCode::kResourceExhausted);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_IOERR), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_IOERR_FSYNC), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_CANTOPEN), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_PERM), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_PROTOCOL), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_INTERRUPT), StatusCode::kCancelled);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_ERROR), StatusCode::kInternal);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_MISUSE), StatusCode::kInternal);
  EXPECT_EQ(StatusCodeForSqlite(SQLITE_RANGE), StatusCode::kInternal);

  const Status s =
      internal::SqliteStatus(SQLITE_IOERR_FSYNC, "disk I/O error", "COMMIT");
  EXPECT_EQ(s.code(), StatusCode::kIoError);
  EXPECT_EQ(s.message(),
            "disk I/O error [SQLITE_IOERR/" +
                std::to_string(SQLITE_IOERR_FSYNC) + "] in: COMMIT");
}

}  // namespace
}  // namespace rfs::storage
