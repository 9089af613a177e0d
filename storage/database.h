#ifndef RFS_STORAGE_DATABASE_H_
#define RFS_STORAGE_DATABASE_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs::storage {

namespace internal {
class DatabaseImpl;
class StatementImpl;
}  // namespace internal

// The engine behind a Database. Both run the same schema and statements;
// docs/storage.md says where they differ.
enum class SqlBackend { kSqlite, kPostgres };

// How SQLite result codes become Status codes, for every call in this file:
//   SQLITE_CONSTRAINT_UNIQUE / _PRIMARYKEY   -> kAlreadyExists
//   SQLITE_CONSTRAINT_FOREIGNKEY (and other constraint kinds not listed)
//                                            -> kFailedPrecondition (the row
//                                               it refers to is missing)
//   SQLITE_CONSTRAINT_NOTNULL / _CHECK / _DATATYPE
//                                            -> kInvalidArgument (the row
//                                               itself is malformed)
//   SQLITE_BUSY, SQLITE_LOCKED               -> kFailedPrecondition: another
//      connection held the lock for longer than the busy timeout. The state
//      is transient, so the caller may retry; the message starts with
//      "database is busy" so that logs tell it from other preconditions.
//   SQLITE_READONLY                          -> kFailedPrecondition
//   SQLITE_CORRUPT, SQLITE_NOTADB            -> kDataLoss
//   SQLITE_FULL, SQLITE_NOMEM, SQLITE_TOOBIG -> kResourceExhausted
//   SQLITE_IOERR*, SQLITE_CANTOPEN, SQLITE_PERM, SQLITE_PROTOCOL -> kIoError
//   SQLITE_INTERRUPT                         -> kCancelled
//   anything else (SQL errors, misuse, range) -> kInternal (a bug here)
// Messages hold sqlite3_errmsg, the extended result code name and the SQL
// (truncated to 160 characters). No SQLite error aborts the process.
//
// PostgreSQL errors map by SQLSTATE (storage/internal/postgres_error.h has
// the whole table): 23505 -> kAlreadyExists; 23503 -> kFailedPrecondition;
// 23502, 23514, class 22 -> kInvalidArgument; 40001, 40P01, 55P03 ->
// kFailedPrecondition "database is busy"; class 08 and a lost connection ->
// kIoError; class 53 -> kResourceExhausted; 57014 -> kCancelled; class 42
// and anything else -> kInternal. Messages hold the server's message, the
// SQLSTATE and the SQL.

// A BLOB parameter, so that bytes are not bound as TEXT by accident. The bytes
// are copied by Bind.
struct Blob {
  std::string_view bytes;
};

// A prepared SQL statement. Move-only; finalized on destruction. Obtained
// from Database::Prepare; must not be used after its Database is destroyed,
// though it may be destroyed after it. Not thread-safe.
//
// Typical use: bind parameters (1-based, as in SQLite), Step() until it returns
// false, read columns (0-based) after each true, Reset() to run it again.
class Statement {
 public:
  Statement(Statement&&) noexcept;
  Statement& operator=(Statement&&) noexcept;
  ~Statement();

  // Binds parameter `index` (1-based). A NaN double is refused with
  // kInvalidArgument because SQLite would silently store it as NULL.
  Status Bind(int index, int64_t value);
  Status Bind(int index, int value) {
    return Bind(index, static_cast<int64_t>(value));
  }
  Status Bind(int index, double value);
  Status Bind(int index, std::string_view text);
  Status Bind(int index, const char* text) {
    return Bind(index, std::string_view(text));
  }
  Status Bind(int index, Blob blob);
  Status Bind(int index, std::nullopt_t) { return BindNull(index); }
  Status Bind(int index, const std::optional<double>& value) {
    return value ? Bind(index, *value) : BindNull(index);
  }
  Status BindNull(int index);
  // Binds a BLOB without copying it: `bytes` must stay valid and unchanged
  // until the statement is stepped to completion and reset, rebound or
  // destroyed. For values of hundreds of KB, where the copy costs more than
  // the insert.
  Status BindBlobNoCopy(int index, std::string_view bytes);

  // Binds `args` to parameters 1, 2, ... in order; stops at the first error.
  template <typename... Args>
  Status BindAll(const Args&... args) {
    int index = 0;
    Status status;
    ((status.ok() ? (void)(status = Bind(++index, args)) : (void)0), ...);
    return status;
  }

  // Runs the statement one step: true when a row is available to read, false
  // when the statement is done.
  StatusOr<bool> Step();

  // Steps to completion and fails if the statement produced a row: for
  // INSERT/UPDATE/DELETE.
  Status Run();

  // Runs a statement that returns one row whose first column is an integer
  // (an INSERT ... RETURNING key: the one way to learn a new row's key on
  // every backend) to completion, and returns that integer.
  StatusOr<int64_t> RunReturningInt64();

  // Makes the statement ready to run again; bindings are kept. SQLite's return
  // value here repeats the last Step's error, which Step already reported, so
  // there is nothing to return.
  void Reset();
  void ClearBindings();

  // Column accessors, 0-based, valid after Step() returned true. Text and blob
  // views stay valid until the next Step, Reset or destruction. NULL reads as
  // 0, 0.0 or an empty view.
  int ColumnCount() const;
  int64_t ColumnInt64(int column) const;
  double ColumnDouble(int column) const;
  std::string_view ColumnText(int column) const;
  std::string_view ColumnBlob(int column) const;
  bool ColumnIsNull(int column) const;
  std::optional<double> ColumnOptionalDouble(int column) const {
    return ColumnIsNull(column) ? std::nullopt
                                : std::optional<double>(ColumnDouble(column));
  }

  // The SQL text the statement was prepared from.
  const std::string& sql() const;

 private:
  friend class Database;
  explicit Statement(std::unique_ptr<internal::StatementImpl> impl);
  std::unique_ptr<internal::StatementImpl> impl_;
};

struct OpenOptions {
  // PRAGMA synchronous: how hard commits insist on reaching the disk.
  enum class Synchronous {
    // In WAL mode the database stays consistent after a crash or power loss
    // but may lose the last commits on power loss (not on a process crash).
    // The server's setting: no fsync per commit, only at checkpoints.
    kNormal,
    // Every commit is durable when Commit() returns, at the cost of an fsync
    // per commit.
    kFull,
    // Never fsync: a power loss or OS crash may corrupt the database. Only for
    // scratch databases that can be rebuilt (tests, temporary exports).
    kOff,
  };
  Synchronous synchronous = Synchronous::kNormal;
  // How long a call waits for another connection's lock before it fails with
  // "database is busy" (kFailedPrecondition). Raising it trades latency for
  // fewer busy errors under write contention.
  int busy_timeout_ms = 5000;
  // Create the file when it does not exist (never its parent directories).
  bool create_if_missing = true;
  // Apply pending migrations when opened. Off for tools that must leave a
  // database as they found it (a backup of an older data directory, taken
  // before the upgrade); such a connection may see any schema version.
  bool migrate = true;
};

// One connection, to a SQLite database file in WAL mode with foreign keys on
// (Open) or to a PostgreSQL database (OpenUrl), migrated to the schema
// version of this build (storage/schema.h) when opened. Move-only; closes on
// destruction (statements still alive keep the connection open until they are
// finalized). A connection is not thread-safe: use one per thread. Several
// connections, also from other processes, may use the same file: WAL lets
// readers run while one writer writes.
//
// Moving a Database invalidates references to it held by stores; create the
// stores after the Database has its final home.
class Database {
 public:
  Database(Database&&) noexcept;
  Database& operator=(Database&&) noexcept;
  ~Database();

  // Opens (and with create_if_missing, creates) the database at `path`, sets
  // journal_mode=WAL, foreign_keys=ON, synchronous and busy_timeout, then
  // applies pending migrations. Errors: kIoError when the file cannot be
  // opened or created (missing directory, permissions), kDataLoss when it is
  // not a SQLite database or is corrupt, kFailedPrecondition when its schema
  // is newer than this build knows or WAL cannot be enabled.
  static StatusOr<Database> Open(const std::filesystem::path& path,
                                 const OpenOptions& options = {});

  // Opens a database by URL: `sqlite:PATH` is Open(PATH, options);
  // `postgresql://USER@HOST:PORT/DB` (any libpq connection URI, also
  // `postgres://`) connects to an existing PostgreSQL database and migrates
  // it. On PostgreSQL `synchronous` sets synchronous_commit (kFull: on,
  // otherwise off, which like SQLite's NORMAL may lose the last commits on a
  // crash of the server's machine but never corrupts), busy_timeout_ms sets
  // lock_timeout, and create_if_missing is ignored (the database must exist).
  // kInvalidArgument for another scheme; kIoError when the server cannot be
  // reached or refuses the connection.
  static StatusOr<Database> OpenUrl(std::string_view url,
                                    const OpenOptions& options = {});

  // Runs one or more ';'-separated statements, discarding any rows they
  // return.
  Status Exec(std::string_view sql);

  // Prepares exactly one statement; kInternal for SQL errors or trailing
  // statements (both are bugs in the caller's SQL).
  StatusOr<Statement> Prepare(std::string_view sql);

  // Runs a query whose first row's first column is an integer (COUNT(*),
  // PRAGMA user_version). kNotFound when it returns no row.
  StatusOr<int64_t> QueryInt64(std::string_view sql);

  // Reads a whole BLOB value, `table`.`column` of the row with `rowid`,
  // through SQLite's incremental blob I/O: one copy straight into the result
  // instead of two, several times faster for values of hundreds of KB.
  // kNotFound when no row has that rowid; kInvalidArgument when the value is
  // not a BLOB or TEXT. SQLite only (PostgreSQL has no rowid): kUnimplemented
  // there.
  StatusOr<std::string> ReadBlob(std::string_view table,
                                 std::string_view column,
                                 int64_t rowid);

  // Copies the database to a new file `dest` with SQLite's online backup
  // API in one step: the copy is the database as one read transaction saw
  // it, while writers on other connections (and processes) go on (WAL). The
  // copy is in rollback-journal mode, one self-contained file, synced.
  // kAlreadyExists when `dest` exists; kIoError when it cannot be written;
  // kFailedPrecondition when the source stays locked past the busy timeout.
  // SQLite only: kUnimplemented on PostgreSQL (back it up with pg_dump).
  Status BackupTo(const std::filesystem::path& dest);

  // Rows changed by the last INSERT, UPDATE or DELETE on this connection.
  int64_t Changes() const;
  // True while a transaction is open on this connection (on PostgreSQL also
  // one that an error aborted and that awaits its rollback).
  bool InTransaction() const;

  SqlBackend backend() const;
  // The file of a SQLite database; empty for PostgreSQL.
  const std::filesystem::path& path() const;
  // `sqlite:PATH` or the PostgreSQL URL it was opened with.
  const std::string& url() const;

 private:
  friend class Transaction;
  explicit Database(std::unique_ptr<internal::DatabaseImpl> impl);
  std::unique_ptr<internal::DatabaseImpl> impl_;
};

// A transaction on one Database, rolled back on destruction unless Commit()
// succeeded. Move-only. Transactions do not nest: Begin fails with
// kFailedPrecondition while the connection already has one open.
//
//   RFS_ASSIGN_OR_RETURN(auto tx, Transaction::Begin(db));
//   RFS_RETURN_IF_ERROR(store.Append<streams::Odometry>(key, samples));
//   return tx.Commit();
class Transaction {
 public:
  enum class Mode {
    // Takes the write lock at the first write. Use for read-only
    // transactions that want one consistent snapshot.
    kDeferred,
    // Takes the write lock at Begin, so that the transaction cannot fail
    // later with a busy error when it upgrades from read to write. The
    // default, for any transaction that writes.
    kImmediate,
    // As kImmediate; in WAL mode SQLite treats the two alike.
    kExclusive,
  };
  // On PostgreSQL every mode is BEGIN ISOLATION LEVEL SERIALIZABLE: the
  // stores were written for SQLite's one writer at a time, and SERIALIZABLE
  // keeps that meaning; a conflict fails with "database is busy"
  // (kFailedPrecondition), which callers already retry.

  static StatusOr<Transaction> Begin(Database& db,
                                     Mode mode = Mode::kImmediate);

  Transaction(Transaction&& other) noexcept;
  Transaction& operator=(Transaction&& other) noexcept;
  ~Transaction();

  // Commits. On failure (busy, disk full) the transaction stays open and is
  // rolled back by Rollback() or the destructor. kFailedPrecondition if it
  // already ended.
  Status Commit();
  // Rolls back now; kFailedPrecondition if it already ended.
  Status Rollback();

 private:
  explicit Transaction(Database* db) : db_(db) {}
  Database* db_ = nullptr;  // Null once committed, rolled back or moved from.
};

}  // namespace rfs::storage

#endif  // RFS_STORAGE_DATABASE_H_
