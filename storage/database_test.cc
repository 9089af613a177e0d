#include "storage/database.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>

#include "core/testing/test_env.h"
#include "storage/internal/postgres_error.h"
#include "storage/internal/sqlite_error.h"
#include "storage/sql_dialect.h"
#include "storage/testing/backend_test.h"
#include "storage/testing/postgres_server.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

using ::testing::HasSubstr;

// The tables every test here uses, in SQLite's words; RenderDdl gives them
// to PostgreSQL.
constexpr std::string_view kTables =
    "CREATE TABLE parent (key INTEGER PRIMARY KEY,"
    " name TEXT NOT NULL UNIQUE) STRICT;"
    "CREATE TABLE child (key INTEGER PRIMARY KEY,"
    " parent INTEGER NOT NULL REFERENCES parent (key)"
    " ON DELETE CASCADE,"
    " value REAL CHECK (value IS NULL OR value >= 0))"
    " STRICT;";

class DatabaseTest : public testing::BackendTest {
 protected:
  void SetUp() override {
    auto db = OpenScratchDatabase();
    ASSERT_TRUE(db.ok()) << db.status();
    db_.emplace(std::move(*db));
    ASSERT_TRUE(db_->Exec(Ddl(kTables)).ok());
  }

  std::string Ddl(std::string_view sqlite_ddl) const {
    return RenderDdl(sqlite_ddl, DialectOf(GetParam()));
  }
  // Another connection to the same database.
  StatusOr<Database> Connect(
      const OpenOptions& options = testing::ScratchOpenOptions()) {
    return Database::OpenUrl(url(), options);
  }
  std::filesystem::path path() {
    return std::filesystem::path(url().substr(7));
  }
  Database& db() { return *db_; }

  std::optional<Database> db_;
};

RFS_INSTANTIATE_BACKEND_TESTS(DatabaseTest);

TEST_P(DatabaseTest, OpenAppliesTheSessionSettings) {
  if (pg()) {
    auto defaults = Connect(OpenOptions());
    ASSERT_TRUE(defaults.ok()) << defaults.status();
    auto show = [](Database& db, std::string_view setting) {
      auto stmt = db.Prepare("SHOW " + std::string(setting));
      EXPECT_TRUE(stmt.ok() && *stmt->Step()) << setting;
      return std::string(stmt->ColumnText(0));
    };
    EXPECT_EQ(show(*defaults, "synchronous_commit"), "off");
    EXPECT_EQ(show(*defaults, "lock_timeout"), "5s");
    EXPECT_EQ(defaults->backend(), SqlBackend::kPostgres);
    EXPECT_EQ(defaults->url(), url());
    EXPECT_TRUE(defaults->path().empty());
    OpenOptions full;
    full.synchronous = OpenOptions::Synchronous::kFull;
    full.busy_timeout_ms = 250;
    auto durable = Connect(full);
    ASSERT_TRUE(durable.ok()) << durable.status();
    EXPECT_EQ(show(*durable, "synchronous_commit"), "on");
    EXPECT_EQ(show(*durable, "lock_timeout"), "250ms");
    return;
  }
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
  EXPECT_EQ(defaults->url(), "sqlite:" + path().string());

  OpenOptions options;
  options.synchronous = OpenOptions::Synchronous::kFull;
  options.busy_timeout_ms = 250;
  auto full = Database::Open(path(), options);
  ASSERT_TRUE(full.ok()) << full.status();
  EXPECT_EQ(*full->QueryInt64("PRAGMA synchronous"), 2);  // FULL
  EXPECT_EQ(*full->QueryInt64("PRAGMA busy_timeout"), 250);
  EXPECT_EQ(*db().QueryInt64("PRAGMA synchronous"), 0);  // OFF (scratch)
}

TEST_P(DatabaseTest, UnreachableDatabaseIsIoErrorAndCreatesNothing) {
  OpenOptions negative;
  negative.busy_timeout_ms = -1;
  EXPECT_EQ(Database::OpenUrl(url(), negative).status().code(),
            StatusCode::kInvalidArgument);
  EXPECT_EQ(Database::OpenUrl("mysql://x/y").status().code(),
            StatusCode::kInvalidArgument);
  if (pg()) {
    auto server = testing::PostgresServer::Shared();
    ASSERT_TRUE(server.ok());
    auto missing = Database::OpenUrl((*server)->Url("no_such_database"));
    EXPECT_EQ(missing.status().code(), StatusCode::kIoError)
        << missing.status();
    EXPECT_THAT(missing.status().message(), HasSubstr("no_such_database"));
    // The server's port plus one is not PostgreSQL's (its socket dir is).
    auto closed = Database::OpenUrl("postgresql://rfs@127.0.0.1:1/postgres");
    EXPECT_EQ(closed.status().code(), StatusCode::kIoError) << closed.status();
    return;
  }
  const auto missing = dir_.path() / "no" / "such" / "dir" / "x.db";
  auto db = Database::Open(missing, testing::ScratchOpenOptions());
  ASSERT_FALSE(db.ok());
  EXPECT_EQ(db.status().code(), StatusCode::kIoError) << db.status();
  EXPECT_EQ(db.status().context(), missing.string());
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "no"));

  OpenOptions no_create;
  no_create.create_if_missing = false;
  auto absent = Database::OpenUrl(
      "sqlite:" + (dir_.path() / "absent.db").string(), no_create);
  EXPECT_EQ(absent.status().code(), StatusCode::kIoError) << absent.status();
  EXPECT_FALSE(std::filesystem::exists(dir_.path() / "absent.db"));
}

TEST(SqliteDatabaseTest, RandomBytesFileIsDataLossNotACrash) {
  rfs::testing::TempDir dir;
  const auto corrupt = dir.path() / "corrupt.db";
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

TEST_P(DatabaseTest, BindAndReadEveryType) {
  ASSERT_TRUE(db().Exec(Ddl("CREATE TABLE t (i INTEGER, r REAL, s TEXT,"
                            " b BLOB, n INTEGER, e BLOB, o REAL, p REAL,"
                            " big BLOB) STRICT"))
                  .ok());
  auto insert =
      db().Prepare("INSERT INTO t VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)");
  ASSERT_TRUE(insert.ok()) << insert.status();
  // PostgreSQL's text cannot hold a NUL byte; SQLite's can.
  const std::string text = pg() ? "a\\'b ? $1" : std::string("a\0b", 3);
  const std::string blob_bytes("\0\x01\xff\\x", 4);
  std::string big(300'000, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7);
  const Status bound = insert->BindAll(std::numeric_limits<int64_t>::min(),
                                       -1.5e-300,
                                       std::string_view(text),
                                       Blob{blob_bytes},
                                       std::nullopt,
                                       Blob{std::string_view()},
                                       std::optional<double>(),
                                       std::optional<double>(0.1));
  ASSERT_TRUE(bound.ok()) << bound;
  ASSERT_TRUE(insert->BindBlobNoCopy(9, big).ok());
  ASSERT_TRUE(insert->Run().ok());
  EXPECT_EQ(db().Changes(), 1);

  auto select = db().Prepare("SELECT * FROM t");
  ASSERT_TRUE(select.ok()) << select.status();
  auto row = select->Step();
  ASSERT_TRUE(row.ok()) << row.status();
  ASSERT_TRUE(*row);
  EXPECT_EQ(select->ColumnCount(), 9);
  EXPECT_EQ(select->ColumnInt64(0), std::numeric_limits<int64_t>::min());
  EXPECT_EQ(select->ColumnDouble(1), -1.5e-300);
  EXPECT_EQ(select->ColumnText(2), text);
  EXPECT_EQ(select->ColumnBlob(3), blob_bytes);
  EXPECT_TRUE(select->ColumnIsNull(4));
  EXPECT_FALSE(select->ColumnIsNull(5)) << "an empty blob is not NULL";
  EXPECT_EQ(select->ColumnBlob(5).size(), 0u);
  EXPECT_EQ(select->ColumnOptionalDouble(6), std::nullopt);
  EXPECT_EQ(select->ColumnOptionalDouble(7), 0.1) << "bit for bit";
  EXPECT_EQ(select->ColumnBlob(8), big);
  EXPECT_FALSE(*select->Step());

  // Reset keeps the bindings, so the same row goes in again.
  insert->Reset();
  ASSERT_TRUE(insert->Run().ok());
  insert->Reset();
  insert->ClearBindings();
  ASSERT_TRUE(insert->Run().ok());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM t WHERE s IS NULL"), 1);
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM t WHERE i < 0"), 2);
}

TEST_P(DatabaseTest, TextWithNulIsRefusedOnlyWherePostgresqlCannotStoreIt) {
  auto stmt = db().Prepare("INSERT INTO parent (name) VALUES (?)");
  ASSERT_TRUE(stmt.ok());
  const Status s = stmt->Bind(1, std::string_view("a\0b", 3));
  if (!pg()) {
    EXPECT_TRUE(s.ok()) << s;
    return;
  }
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s;
  EXPECT_THAT(s.message(), HasSubstr("NUL"));
}

TEST_P(DatabaseTest, ReadBlobReadsWholeValuesByRowid) {
  if (pg()) {
    EXPECT_EQ(db().ReadBlob("b", "data", 1).status().code(),
              StatusCode::kUnimplemented);
    return;
  }
  ASSERT_TRUE(db().Exec("CREATE TABLE b (data BLOB, n INTEGER) STRICT").ok());
  std::string big(300'000, '\0');
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<char>(i * 7);
  auto insert =
      db().Prepare("INSERT INTO b (data, n) VALUES (?, 1) RETURNING rowid");
  ASSERT_TRUE(insert.ok());
  ASSERT_TRUE(insert->Bind(1, Blob{big}).ok());
  const int64_t rowid = *insert->RunReturningInt64();
  insert->Reset();
  ASSERT_TRUE(insert->Bind(1, Blob{""}).ok());
  ASSERT_TRUE(insert->RunReturningInt64().ok());

  auto no_copy =
      db().Prepare("INSERT INTO b (data, n) VALUES (?, 2) RETURNING rowid");
  ASSERT_TRUE(no_copy.ok());
  ASSERT_TRUE(no_copy->BindBlobNoCopy(1, big).ok());
  EXPECT_EQ(*db().ReadBlob("b", "data", *no_copy->RunReturningInt64()), big);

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

TEST_P(DatabaseTest, NanIsRefusedBecauseSqliteWouldStoreNull) {
  auto stmt = db().Prepare("INSERT INTO child (parent, value) VALUES (1, ?)");
  ASSERT_TRUE(stmt.ok()) << stmt.status();
  const Status s = stmt->Bind(1, std::nan(""));
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_THAT(s.message(), HasSubstr("NaN"));
  EXPECT_TRUE(stmt->Bind(1, std::numeric_limits<double>::infinity()).ok());
}

TEST_P(DatabaseTest, InfinityRoundTrips) {
  ASSERT_TRUE(db().Exec(Ddl("CREATE TABLE f (v REAL) STRICT")).ok());
  auto insert = db().Prepare("INSERT INTO f (v) VALUES (?)");
  ASSERT_TRUE(insert.ok());
  for (double v : {std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::denorm_min(),
                   std::numeric_limits<double>::max()}) {
    ASSERT_TRUE(insert->Bind(1, v).ok());
    ASSERT_TRUE(insert->Run().ok());
    insert->Reset();
  }
  auto select = db().Prepare("SELECT v FROM f");
  ASSERT_TRUE(select.ok());
  std::vector<double> read;
  while (*select->Step()) read.push_back(select->ColumnDouble(0));
  EXPECT_EQ(read,
            (std::vector<double>{std::numeric_limits<double>::infinity(),
                                 -std::numeric_limits<double>::infinity(),
                                 std::numeric_limits<double>::denorm_min(),
                                 std::numeric_limits<double>::max()}));
}

TEST_P(DatabaseTest, NegativeZeroReadsAsZeroOnEveryBackend) {
  // SQLite stores an integral REAL as an integer; a run must read the same
  // inputs, bit for bit, from either backend.
  ASSERT_TRUE(db().Exec(Ddl("CREATE TABLE f (v REAL) STRICT")).ok());
  auto insert = db().Prepare("INSERT INTO f (v) VALUES (?)");
  ASSERT_TRUE(insert.ok());
  ASSERT_TRUE(insert->Bind(1, -0.0).ok());
  ASSERT_TRUE(insert->Run().ok());
  auto select = db().Prepare("SELECT v FROM f");
  ASSERT_TRUE(select.ok());
  ASSERT_TRUE(*select->Step());
  EXPECT_EQ(select->ColumnDouble(0), 0.0);
  EXPECT_FALSE(std::signbit(select->ColumnDouble(0)));
}

TEST_P(DatabaseTest, BadSqlIsInternalAndNamesTheSql) {
  auto bad = db().Prepare("SELEKT 1");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInternal);
  EXPECT_THAT(bad.status().message(), HasSubstr("SELEKT 1"));
  EXPECT_THAT(bad.status().message(), HasSubstr("syntax error"));
  if (pg()) {
    EXPECT_THAT(bad.status().message(), HasSubstr("SQLSTATE 42601"));
  }

  auto two = db().Prepare("SELECT 1; SELECT 2");
  EXPECT_EQ(two.status().code(), StatusCode::kInternal);
  EXPECT_THAT(two.status().message(), HasSubstr("one statement"));
  EXPECT_TRUE(db().Prepare("SELECT 1;  \n").ok());
  EXPECT_TRUE(db().Prepare("SELECT ';' -- ;\n").ok());
  EXPECT_EQ(db().Prepare("  ").status().code(), StatusCode::kInternal);

  const std::string long_sql = "SELECT " + std::string(500, 'x') + " FROM";
  const Status exec = db().Exec(long_sql);
  EXPECT_EQ(exec.code(), StatusCode::kInternal);
  EXPECT_THAT(exec.message(), HasSubstr("..."));
  EXPECT_LT(exec.message().size(), 400u);

  auto range = db().Prepare("SELECT key FROM parent WHERE key = ?");
  ASSERT_TRUE(range.ok());
  EXPECT_EQ(range->Bind(2, int64_t{1}).code(), StatusCode::kInternal);
}

TEST_P(DatabaseTest, ConstraintViolationsMapToTheirCodes) {
  auto first = db().Prepare(
      "INSERT INTO parent (name) VALUES ('a')"
      " RETURNING key");
  ASSERT_TRUE(first.ok()) << first.status();
  EXPECT_EQ(*first->RunReturningInt64(), 1);
  EXPECT_EQ(db().Changes(), 1);

  const Status unique = db().Exec("INSERT INTO parent (name) VALUES ('a')");
  EXPECT_EQ(unique.code(), StatusCode::kAlreadyExists) << unique;
  EXPECT_THAT(unique.message(),
              HasSubstr(pg() ? "SQLSTATE 23505" : "SQLITE_CONSTRAINT_UNIQUE"));

  const Status pk = db().Exec("INSERT INTO parent (key, name) VALUES (1, 'b')");
  EXPECT_EQ(pk.code(), StatusCode::kAlreadyExists) << pk;

  auto fk = db().Prepare("INSERT INTO child (parent, value) VALUES (?, ?)");
  ASSERT_TRUE(fk.ok());
  ASSERT_TRUE(fk->BindAll(int64_t{99}, 1.0).ok());
  const Status fk_status = fk->Run();
  EXPECT_EQ(fk_status.code(), StatusCode::kFailedPrecondition) << fk_status;
  EXPECT_THAT(fk_status.message(),
              HasSubstr(pg() ? "foreign key" : "FOREIGN KEY"));

  const Status not_null = db().Exec("INSERT INTO parent (name) VALUES (NULL)");
  EXPECT_EQ(not_null.code(), StatusCode::kInvalidArgument) << not_null;
  const Status check =
      db().Exec("INSERT INTO child (parent, value) VALUES (1, -1)");
  EXPECT_EQ(check.code(), StatusCode::kInvalidArgument) << check;
  const Status type =
      db().Exec("INSERT INTO child (parent, value) VALUES (1, 'text')");
  EXPECT_EQ(type.code(), StatusCode::kInvalidArgument) << type;

  // The cascade is on (SQLite: because foreign_keys=ON).
  ASSERT_TRUE(
      db().Exec("INSERT INTO child (parent, value) VALUES (1, 2)").ok());
  ASSERT_TRUE(db().Exec("DELETE FROM parent WHERE key = 1").ok());
  EXPECT_EQ(db().Changes(), 1);
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM child"), 0);
  EXPECT_EQ(db().QueryInt64("SELECT 1 WHERE 1 = 0").status().code(),
            StatusCode::kNotFound);
}

// SQLite: a second writer waits for the lock, then fails. PostgreSQL: a
// second writer of the same row waits for lock_timeout, and two SERIALIZABLE
// transactions that would not be serial fail at the second's commit.
TEST_P(DatabaseTest, BusyIsFailedPreconditionAfterTheTimeout) {
  OpenOptions impatient = testing::ScratchOpenOptions();
  impatient.busy_timeout_ms = 0;
  auto other = Connect(impatient);
  ASSERT_TRUE(other.ok()) << other.status();
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('x')").ok());
  auto held = Transaction::Begin(db());
  ASSERT_TRUE(held.ok()) << held.status();
  ASSERT_TRUE(db().Exec("UPDATE parent SET name = 'y'").ok());
  const Status blocked = pg() ? other->Exec("UPDATE parent SET name = 'z'")
                              : Transaction::Begin(*other).status();
  ASSERT_FALSE(blocked.ok());
  EXPECT_EQ(blocked.code(), StatusCode::kFailedPrecondition) << blocked;
  EXPECT_THAT(blocked.message(), HasSubstr("database is busy"));
  EXPECT_THAT(blocked.message(),
              HasSubstr(pg() ? "SQLSTATE 55P03" : "SQLITE_BUSY"));
  // Readers are not blocked by the writer (WAL; MVCC).
  EXPECT_EQ(*other->QueryInt64("SELECT COUNT(*) FROM parent"), 1);
  ASSERT_TRUE(held->Rollback().ok());
  if (!pg()) return;

  auto a = Transaction::Begin(db());
  auto b = Transaction::Begin(*other);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 1);
  EXPECT_EQ(*other->QueryInt64("SELECT COUNT(*) FROM parent"), 1);
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('a')").ok());
  ASSERT_TRUE(other->Exec("INSERT INTO parent (name) VALUES ('b')").ok());
  ASSERT_TRUE(a->Commit().ok());
  const Status serial = b->Commit();
  EXPECT_EQ(serial.code(), StatusCode::kFailedPrecondition) << serial;
  EXPECT_THAT(serial.message(), HasSubstr("database is busy"));
  EXPECT_THAT(serial.message(), HasSubstr("SQLSTATE 40001"));
  EXPECT_FALSE(other->InTransaction());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 2);
}

TEST_P(DatabaseTest, DiskFullIsResourceExhausted) {
  if (pg()) {
    // A sort that spills past temp_file_limit: class 53.
    ASSERT_TRUE(
        db().Exec("SET work_mem = '64kB'; SET temp_file_limit = '64kB'").ok());
    const Status full = db().Exec(
        "SELECT g FROM generate_series(1, 200000) g ORDER BY md5(g::text)");
    EXPECT_EQ(full.code(), StatusCode::kResourceExhausted) << full;
    EXPECT_THAT(full.message(), HasSubstr("SQLSTATE 53"));
    return;
  }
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

TEST_P(DatabaseTest, CancelledQueryIsCancelled) {
  if (!pg()) {
    // SQLite's interrupt comes from another thread; the code is checked in
    // the mapping test below.
    EXPECT_EQ(internal::StatusCodeForSqlite(SQLITE_INTERRUPT),
              StatusCode::kCancelled);
    return;
  }
  ASSERT_TRUE(db().Exec("SET statement_timeout = 20").ok());
  const Status s = db().Exec("SELECT pg_sleep(5)");
  EXPECT_EQ(s.code(), StatusCode::kCancelled) << s;
  EXPECT_THAT(s.message(), HasSubstr("SQLSTATE 57014"));
}

// PostgreSQL only: a SQLite connection is a file, nothing can drop it.
TEST(PostgresDatabaseTest, DroppedConnectionIsIoError) {
  rfs::testing::TempDir dir;
  auto url =
      testing::ScratchDatabaseUrl(SqlBackend::kPostgres, dir.path(), "dropped");
  ASSERT_TRUE(url.ok()) << url.status();
  auto db = Database::OpenUrl(*url, testing::ScratchOpenOptions());
  auto admin = Database::OpenUrl(*url, testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok() && admin.ok());
  ASSERT_TRUE(db->Exec("CREATE TABLE parent (key BIGINT)").ok());
  const int64_t pid = *db->QueryInt64("SELECT pg_backend_pid()");
  auto stmt = db->Prepare("SELECT COUNT(*) FROM parent");
  ASSERT_TRUE(stmt.ok());
  ASSERT_TRUE(
      admin->Exec("SELECT pg_terminate_backend(" + std::to_string(pid) + ")")
          .ok());
  auto row = stmt->Step();
  ASSERT_FALSE(row.ok());
  EXPECT_EQ(row.status().code(), StatusCode::kIoError) << row.status();
  const Status exec = db->Exec("SELECT 1");
  EXPECT_EQ(exec.code(), StatusCode::kIoError) << exec;
  EXPECT_EQ(db->Prepare("SELECT 2").status().code(), StatusCode::kIoError);
}

TEST_P(DatabaseTest, ErrorInsideATransactionAbortsItOnPostgresql) {
  auto tx = Transaction::Begin(db());
  ASSERT_TRUE(tx.ok());
  ASSERT_TRUE(db().Exec("INSERT INTO parent (name) VALUES ('a')").ok());
  EXPECT_EQ(db().Exec("INSERT INTO parent (name) VALUES ('a')").code(),
            StatusCode::kAlreadyExists);
  EXPECT_TRUE(db().InTransaction());
  const Status next = db().Exec("INSERT INTO parent (name) VALUES ('b')");
  const Status commit = tx->Commit();
  if (!pg()) {
    // SQLite undoes the failed statement only.
    EXPECT_TRUE(next.ok()) << next;
    EXPECT_TRUE(commit.ok()) << commit;
    EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 2);
    return;
  }
  EXPECT_EQ(next.code(), StatusCode::kFailedPrecondition) << next;
  EXPECT_THAT(next.message(), HasSubstr("SQLSTATE 25P02"));
  EXPECT_EQ(commit.code(), StatusCode::kFailedPrecondition) << commit;
  EXPECT_THAT(commit.message(), HasSubstr("nothing was committed"));
  EXPECT_FALSE(db().InTransaction());
  EXPECT_EQ(*db().QueryInt64("SELECT COUNT(*) FROM parent"), 0);
}

TEST_P(DatabaseTest, CommittedTransactionPersists) {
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
  auto reopened = Connect();
  ASSERT_TRUE(reopened.ok());
  EXPECT_EQ(*reopened->QueryInt64("SELECT COUNT(*) FROM parent"), 1);
}

TEST_P(DatabaseTest, DestroyedOrRolledBackTransactionLeavesNothing) {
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

TEST_P(DatabaseTest, TransactionsDoNotNestAndMoveKeepsOwnership) {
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

TEST_P(DatabaseTest, StatementMayOutliveItsDatabase) {
  auto stmt = db().Prepare("SELECT 1");
  ASSERT_TRUE(stmt.ok());
  db_.reset();
  Statement survivor = std::move(*stmt);
  EXPECT_EQ(survivor.sql(), "SELECT 1");
}

TEST_P(DatabaseTest, NumberedAndRepeatedParametersAndQuotedQuestionMarks) {
  auto stmt =
      db().Prepare("SELECT ?2 || '?' || ?1 || ? || ?2 -- what? \n /* ? */");
  ASSERT_TRUE(stmt.ok()) << stmt.status();
  ASSERT_TRUE(stmt->BindAll("a", "b", "c").ok());
  ASSERT_TRUE(*stmt->Step());
  EXPECT_EQ(stmt->ColumnText(0), "b?acb");
}

TEST_P(DatabaseTest,
       BackupIsOneSnapshotInOneFileWhileAWriterHoldsItsTransaction) {
  if (pg()) {
    EXPECT_EQ(db().BackupTo(dir_.path() / "copy.db").code(),
              StatusCode::kUnimplemented);
    return;
  }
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

TEST(DatabaseErrorMappingTest, EverySqlStateClassHasItsStatusCode) {
  using internal::StatusCodeForSqlState;
  EXPECT_EQ(StatusCodeForSqlState("23505"), StatusCode::kAlreadyExists);
  EXPECT_EQ(StatusCodeForSqlState("23503"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("23P01"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("23502"), StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlState("23514"), StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlState("22P02"), StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlState("22003"), StatusCode::kInvalidArgument);
  EXPECT_EQ(StatusCodeForSqlState("40001"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("40P01"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("55P03"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("25P02"), StatusCode::kFailedPrecondition);
  EXPECT_EQ(StatusCodeForSqlState("08006"), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlState("57P01"), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlState("58030"), StatusCode::kIoError);
  EXPECT_EQ(StatusCodeForSqlState("53100"), StatusCode::kResourceExhausted);
  EXPECT_EQ(StatusCodeForSqlState("54000"), StatusCode::kResourceExhausted);
  EXPECT_EQ(StatusCodeForSqlState("57014"), StatusCode::kCancelled);
  EXPECT_EQ(StatusCodeForSqlState("XX001"), StatusCode::kDataLoss);
  EXPECT_EQ(StatusCodeForSqlState("42P01"), StatusCode::kInternal);
  EXPECT_EQ(StatusCodeForSqlState("0A000"), StatusCode::kInternal);
  EXPECT_EQ(StatusCodeForSqlState(""), StatusCode::kInternal);

  const Status busy = internal::PostgresStatus(
      "40001", "could not serialize access\n", "Reason code: x.", "COMMIT");
  EXPECT_EQ(busy.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(busy.message(),
            "database is busy: could not serialize access (Reason code: x.)"
            " [SQLSTATE 40001] in: COMMIT");
  EXPECT_EQ(internal::PostgresStatus("42601", "x", "", "", true).code(),
            StatusCode::kIoError)
      << "a lost connection is an I/O error whatever the state says";
}

TEST(PostgresParametersTest, QuestionMarksBecomeNumberedOutsideQuotes) {
  int n = 0;
  EXPECT_EQ(*internal::ToPostgresParameters(
                "SELECT ?, '?''?', \"a?\", ?3, ?, ?1 -- ?\n/* ? */;", &n),
            "SELECT $1, '?''?', \"a?\", $3, $4, $1 -- ?\n/* ? */");
  EXPECT_EQ(n, 4);
  EXPECT_EQ(
      internal::ToPostgresParameters("SELECT 1; SELECT 2", &n).status().code(),
      StatusCode::kInternal);
  EXPECT_EQ(internal::ToPostgresParameters(" ;\n", &n).status().code(),
            StatusCode::kInternal);
  EXPECT_EQ(internal::ToPostgresParameters("SELECT ?0", &n).status().code(),
            StatusCode::kInternal);
}

}  // namespace
}  // namespace rfs::storage
