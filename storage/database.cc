#include "storage/database.h"

#include <sqlite3.h>

#include <cmath>
#include <limits>
#include <utility>

#include "storage/internal/sqlite_error.h"
#include "storage/schema.h"

namespace rfs::storage {

namespace internal {

constexpr size_t kMaxSqlInMessage = 160;

namespace {

std::string_view PrimaryCodeName(int primary) {
  switch (primary) {
    case SQLITE_ERROR:
      return "SQLITE_ERROR";
    case SQLITE_INTERNAL:
      return "SQLITE_INTERNAL";
    case SQLITE_PERM:
      return "SQLITE_PERM";
    case SQLITE_ABORT:
      return "SQLITE_ABORT";
    case SQLITE_BUSY:
      return "SQLITE_BUSY";
    case SQLITE_LOCKED:
      return "SQLITE_LOCKED";
    case SQLITE_NOMEM:
      return "SQLITE_NOMEM";
    case SQLITE_READONLY:
      return "SQLITE_READONLY";
    case SQLITE_INTERRUPT:
      return "SQLITE_INTERRUPT";
    case SQLITE_IOERR:
      return "SQLITE_IOERR";
    case SQLITE_CORRUPT:
      return "SQLITE_CORRUPT";
    case SQLITE_NOTFOUND:
      return "SQLITE_NOTFOUND";
    case SQLITE_FULL:
      return "SQLITE_FULL";
    case SQLITE_CANTOPEN:
      return "SQLITE_CANTOPEN";
    case SQLITE_PROTOCOL:
      return "SQLITE_PROTOCOL";
    case SQLITE_SCHEMA:
      return "SQLITE_SCHEMA";
    case SQLITE_TOOBIG:
      return "SQLITE_TOOBIG";
    case SQLITE_CONSTRAINT:
      return "SQLITE_CONSTRAINT";
    case SQLITE_MISMATCH:
      return "SQLITE_MISMATCH";
    case SQLITE_MISUSE:
      return "SQLITE_MISUSE";
    case SQLITE_RANGE:
      return "SQLITE_RANGE";
    case SQLITE_NOTADB:
      return "SQLITE_NOTADB";
    default:
      return "SQLITE_UNKNOWN";
  }
}

std::string_view ConstraintName(int extended) {
  switch (extended) {
    case SQLITE_CONSTRAINT_UNIQUE:
      return "SQLITE_CONSTRAINT_UNIQUE";
    case SQLITE_CONSTRAINT_PRIMARYKEY:
      return "SQLITE_CONSTRAINT_PRIMARYKEY";
    case SQLITE_CONSTRAINT_FOREIGNKEY:
      return "SQLITE_CONSTRAINT_FOREIGNKEY";
    case SQLITE_CONSTRAINT_NOTNULL:
      return "SQLITE_CONSTRAINT_NOTNULL";
    case SQLITE_CONSTRAINT_CHECK:
      return "SQLITE_CONSTRAINT_CHECK";
    case SQLITE_CONSTRAINT_DATATYPE:
      return "SQLITE_CONSTRAINT_DATATYPE";
    default:
      return "SQLITE_CONSTRAINT";
  }
}

}  // namespace

StatusCode StatusCodeForSqlite(int extended_result_code) {
  switch (extended_result_code) {
    case SQLITE_CONSTRAINT_UNIQUE:
    case SQLITE_CONSTRAINT_PRIMARYKEY:
      return StatusCode::kAlreadyExists;
    case SQLITE_CONSTRAINT_NOTNULL:
    case SQLITE_CONSTRAINT_CHECK:
    case SQLITE_CONSTRAINT_DATATYPE:
      return StatusCode::kInvalidArgument;
    default:
      break;
  }
  switch (extended_result_code & 0xff) {
    case SQLITE_OK:
    case SQLITE_ROW:
    case SQLITE_DONE:
      return StatusCode::kOk;
    case SQLITE_CONSTRAINT:
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_READONLY:
      return StatusCode::kFailedPrecondition;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return StatusCode::kDataLoss;
    case SQLITE_FULL:
    case SQLITE_NOMEM:
    case SQLITE_TOOBIG:
      return StatusCode::kResourceExhausted;
    case SQLITE_IOERR:
    case SQLITE_CANTOPEN:
    case SQLITE_PERM:
    case SQLITE_PROTOCOL:
      return StatusCode::kIoError;
    case SQLITE_INTERRUPT:
      return StatusCode::kCancelled;
    default:
      return StatusCode::kInternal;
  }
}

Status SqliteStatus(int extended_result_code,
                    std::string_view errmsg,
                    std::string_view sql) {
  const StatusCode code = StatusCodeForSqlite(extended_result_code);
  if (code == StatusCode::kOk) return Status::Ok();
  const int primary = extended_result_code & 0xff;
  std::string message;
  if (primary == SQLITE_BUSY || primary == SQLITE_LOCKED)
    message = "database is busy: ";
  message +=
      errmsg.empty() ? std::string_view(sqlite3_errstr(primary)) : errmsg;
  message += " [";
  message += primary == SQLITE_CONSTRAINT ? ConstraintName(extended_result_code)
                                          : PrimaryCodeName(primary);
  if (primary != SQLITE_CONSTRAINT && extended_result_code != primary)
    message += "/" + std::to_string(extended_result_code);
  message += "]";
  if (!sql.empty()) {
    message += " in: ";
    message += sql.substr(0, kMaxSqlInMessage);
    if (sql.size() > kMaxSqlInMessage) message += "...";
  }
  return Status(code, std::move(message));
}

}  // namespace internal

namespace {

std::string TruncatedSql(std::string_view sql) {
  if (sql.size() <= internal::kMaxSqlInMessage) return std::string(sql);
  return std::string(sql.substr(0, internal::kMaxSqlInMessage)) + "...";
}

// The error of the last failed call on `db`, with its extended code.
Status LastError(sqlite3* db, int rc, std::string_view sql) {
  const int extended = db != nullptr ? sqlite3_extended_errcode(db) : rc;
  // The connection's recorded code can lag behind `rc` for calls that fail
  // before touching the connection (misuse); trust `rc` then.
  const int code = (extended & 0xff) == (rc & 0xff) ? extended : rc;
  return internal::SqliteStatus(
      code, db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc), sql);
}

}  // namespace

// ---------------------------------------------------------------------------
// Statement

struct Statement::Impl {
  sqlite3* db = nullptr;
  sqlite3_stmt* stmt = nullptr;
  std::string sql;

  ~Impl() {
    if (stmt != nullptr) sqlite3_finalize(stmt);
  }
};

Statement::Statement(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Statement::Statement(Statement&&) noexcept = default;
Statement& Statement::operator=(Statement&&) noexcept = default;
Statement::~Statement() = default;

Status Statement::Bind(int index, int64_t value) {
  const int rc = sqlite3_bind_int64(impl_->stmt, index, value);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

Status Statement::Bind(int index, double value) {
  if (std::isnan(value)) {
    return InvalidArgumentError("parameter " + std::to_string(index) +
                                " is NaN, which SQLite would store as NULL, "
                                "in: " +
                                TruncatedSql(impl_->sql));
  }
  const int rc = sqlite3_bind_double(impl_->stmt, index, value);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

Status Statement::Bind(int index, std::string_view text) {
  const int rc = sqlite3_bind_text64(impl_->stmt,
                                     index,
                                     text.data(),
                                     text.size(),
                                     SQLITE_TRANSIENT,
                                     SQLITE_UTF8);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

Status Statement::Bind(int index, Blob blob) {
  // A null data pointer would bind NULL; an empty blob must stay a blob.
  static constexpr char kEmpty = 0;
  const char* data = blob.bytes.data() != nullptr ? blob.bytes.data() : &kEmpty;
  const int rc = sqlite3_bind_blob64(
      impl_->stmt, index, data, blob.bytes.size(), SQLITE_TRANSIENT);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

Status Statement::BindBlobNoCopy(int index, std::string_view bytes) {
  static constexpr char kEmpty = 0;
  const char* data = bytes.data() != nullptr ? bytes.data() : &kEmpty;
  const int rc = sqlite3_bind_blob64(
      impl_->stmt, index, data, bytes.size(), SQLITE_STATIC);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

Status Statement::BindNull(int index) {
  const int rc = sqlite3_bind_null(impl_->stmt, index);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl_->sql);
  return Status::Ok();
}

StatusOr<bool> Statement::Step() {
  const int rc = sqlite3_step(impl_->stmt);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  return LastError(impl_->db, rc, impl_->sql);
}

Status Statement::Run() {
  RFS_ASSIGN_OR_RETURN(const bool has_row, Step());
  if (has_row) {
    return InternalError("statement returned a row where none was expected: " +
                         TruncatedSql(impl_->sql));
  }
  return Status::Ok();
}

void Statement::Reset() { sqlite3_reset(impl_->stmt); }

void Statement::ClearBindings() { sqlite3_clear_bindings(impl_->stmt); }

int Statement::ColumnCount() const { return sqlite3_column_count(impl_->stmt); }

int64_t Statement::ColumnInt64(int column) const {
  return sqlite3_column_int64(impl_->stmt, column);
}

double Statement::ColumnDouble(int column) const {
  return sqlite3_column_double(impl_->stmt, column);
}

std::string_view Statement::ColumnText(int column) const {
  // sqlite3_column_bytes must come after sqlite3_column_text so that it
  // measures the UTF-8 form.
  const auto* text = sqlite3_column_text(impl_->stmt, column);
  const int size = sqlite3_column_bytes(impl_->stmt, column);
  if (text == nullptr) return {};
  return std::string_view(reinterpret_cast<const char*>(text),
                          static_cast<size_t>(size));
}

std::string_view Statement::ColumnBlob(int column) const {
  const void* data = sqlite3_column_blob(impl_->stmt, column);
  const int size = sqlite3_column_bytes(impl_->stmt, column);
  if (data == nullptr) return {};
  return std::string_view(static_cast<const char*>(data),
                          static_cast<size_t>(size));
}

bool Statement::ColumnIsNull(int column) const {
  return sqlite3_column_type(impl_->stmt, column) == SQLITE_NULL;
}

const std::string& Statement::sql() const { return impl_->sql; }

// ---------------------------------------------------------------------------
// Database

struct Database::Impl {
  sqlite3* db = nullptr;
  std::filesystem::path path;

  ~Impl() {
    // close_v2 defers the close until the last statement is finalized, so a
    // Statement that outlives its Database does not dangle.
    if (db != nullptr) sqlite3_close_v2(db);
  }
};

Database::Database(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;

StatusOr<Database> Database::Open(const std::filesystem::path& path,
                                  const OpenOptions& options) {
  if (options.busy_timeout_ms < 0) {
    return InvalidArgumentError("busy_timeout_ms must be >= 0, got " +
                                    std::to_string(options.busy_timeout_ms),
                                path.string());
  }
  auto impl = std::make_unique<Impl>();
  impl->path = path;
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;
  if (options.create_if_missing) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), &impl->db, flags, nullptr);
  if (rc != SQLITE_OK) {
    // sqlite3_open_v2 hands out a handle even on failure; Impl closes it.
    return LastError(impl->db, rc, "").WithContext(path.string());
  }
  sqlite3_extended_result_codes(impl->db, 1);
  sqlite3_busy_timeout(impl->db, options.busy_timeout_ms);

  Database db(std::move(impl));
  auto context = [&](const Status& s) { return s.WithContext(path.string()); };

  // Before the switch to WAL, so that kOff skips the fsyncs of the switch too.
  std::string_view synchronous = "PRAGMA synchronous=NORMAL";
  if (options.synchronous == OpenOptions::Synchronous::kFull)
    synchronous = "PRAGMA synchronous=FULL";
  if (options.synchronous == OpenOptions::Synchronous::kOff)
    synchronous = "PRAGMA synchronous=OFF";
  if (Status s = db.Exec(synchronous); !s.ok()) return context(s);
  // The first statement that reads the file: where a file that is not a
  // database (kDataLoss) is found.
  {
    auto stmt = db.Prepare("PRAGMA journal_mode=WAL");
    if (!stmt.ok()) return context(stmt.status());
    auto row = stmt->Step();
    if (!row.ok()) return context(row.status());
    const std::string mode(*row ? stmt->ColumnText(0) : "");
    if (mode != "wal") {
      return FailedPreconditionError(
          "could not switch the database to WAL journal mode (got '" + mode +
              "'); it must be a file on a local file system",
          path.string());
    }
  }
  if (Status s = db.Exec("PRAGMA foreign_keys=ON"); !s.ok()) return context(s);
  if (options.migrate) {
    if (Status s = Migrate(db); !s.ok()) return context(s);
  }
  return db;
}

Status Database::BackupTo(const std::filesystem::path& dest) {
  std::error_code ec;
  if (std::filesystem::exists(dest, ec)) {
    return AlreadyExistsError("the backup's database file exists",
                              dest.string());
  }
  sqlite3* out = nullptr;
  int rc = sqlite3_open_v2(
      dest.c_str(),
      &out,
      SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
      nullptr);
  // Closed on every path; a handle is handed out even when opening failed.
  std::unique_ptr<sqlite3, int (*)(sqlite3*)> closer(out, sqlite3_close_v2);
  if (rc != SQLITE_OK) return LastError(out, rc, "").WithContext(dest.string());
  sqlite3_extended_result_codes(out, 1);
  sqlite3_backup* backup = sqlite3_backup_init(out, "main", impl_->db, "main");
  if (backup == nullptr) {
    return LastError(out, sqlite3_errcode(out), "").WithContext(dest.string());
  }
  // All pages in one step: the source's read lock is held for the whole copy,
  // so it is one snapshot (a step by step copy restarts when another
  // connection writes). A busy source is retried for the busy timeout.
  for (int waited_ms = 0;; waited_ms += 10) {
    rc = sqlite3_backup_step(backup, -1);
    if ((rc != SQLITE_BUSY && rc != SQLITE_LOCKED) || waited_ms >= 30'000) {
      break;
    }
    sqlite3_sleep(10);
  }
  const int finished = sqlite3_backup_finish(backup);
  if (rc != SQLITE_DONE) {
    return LastError(out, rc == SQLITE_OK ? finished : rc, "backup")
        .WithContext(dest.string());
  }
  // The copy carries the source's WAL mode in its header; a backup is one
  // file. synchronous=FULL (the default here) syncs the switch.
  char* errmsg = nullptr;
  rc = sqlite3_exec(
      out, "PRAGMA journal_mode=DELETE", nullptr, nullptr, &errmsg);
  sqlite3_free(errmsg);
  if (rc != SQLITE_OK) return LastError(out, rc, "").WithContext(dest.string());
  return Status::Ok();
}

Status Database::Exec(std::string_view sql) {
  const std::string text(sql);
  char* errmsg = nullptr;
  const int rc =
      sqlite3_exec(impl_->db, text.c_str(), nullptr, nullptr, &errmsg);
  if (rc == SQLITE_OK) return Status::Ok();
  const std::string message = errmsg != nullptr ? errmsg : "";
  sqlite3_free(errmsg);
  return internal::SqliteStatus(
      sqlite3_extended_errcode(impl_->db), message, text);
}

StatusOr<Statement> Database::Prepare(std::string_view sql) {
  if (sql.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    return ResourceExhaustedError("SQL text is too long to prepare");
  auto impl = std::make_unique<Statement::Impl>();
  impl->db = impl_->db;
  impl->sql = std::string(sql);
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(impl_->db,
                                    impl->sql.c_str(),
                                    static_cast<int>(impl->sql.size()),
                                    &impl->stmt,
                                    &tail);
  if (rc != SQLITE_OK) return LastError(impl_->db, rc, impl->sql);
  if (impl->stmt == nullptr)
    return InternalError("no SQL statement to prepare in: '" + impl->sql + "'");
  if (tail != nullptr) {
    std::string_view rest(tail);
    while (!rest.empty() && (rest.front() == ' ' || rest.front() == '\n' ||
                             rest.front() == '\t' || rest.front() == ';'))
      rest.remove_prefix(1);
    if (!rest.empty()) {
      return InternalError("Prepare takes one statement; trailing SQL in: " +
                           TruncatedSql(impl->sql));
    }
  }
  return Statement(std::move(impl));
}

StatusOr<int64_t> Database::QueryInt64(std::string_view sql) {
  RFS_ASSIGN_OR_RETURN(Statement stmt, Prepare(sql));
  RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
  if (!has_row) return NotFoundError("query returned no row: " + stmt.sql());
  return stmt.ColumnInt64(0);
}

StatusOr<std::string> Database::ReadBlob(std::string_view table,
                                         std::string_view column,
                                         int64_t rowid) {
  const std::string table_name(table);
  const std::string column_name(column);
  const std::string what = "read blob " + table_name + "." + column_name +
                           " of rowid " + std::to_string(rowid);
  sqlite3_blob* blob = nullptr;
  const int rc = sqlite3_blob_open(impl_->db,
                                   "main",
                                   table_name.c_str(),
                                   column_name.c_str(),
                                   rowid,
                                   /*flags=*/0,
                                   &blob);
  if (rc != SQLITE_OK) {
    const std::string message = sqlite3_errmsg(impl_->db);
    Status s = LastError(impl_->db, rc, what);
    sqlite3_blob_close(blob);
    // sqlite3_blob_open reports a missing row and a value of the wrong type
    // as SQLITE_ERROR; only its message tells them apart.
    if (message.starts_with("no such rowid")) return NotFoundError(s.message());
    if (message.starts_with("cannot open value of type"))
      return InvalidArgumentError(s.message());
    return s;
  }
  const int size = sqlite3_blob_bytes(blob);
  std::string out(static_cast<size_t>(size), '\0');
  const int read_rc =
      size > 0 ? sqlite3_blob_read(blob, out.data(), size, 0) : SQLITE_OK;
  Status s;
  if (read_rc != SQLITE_OK) s = LastError(impl_->db, read_rc, what);
  sqlite3_blob_close(blob);
  if (!s.ok()) return s;
  return out;
}

int64_t Database::LastInsertRowId() const {
  return sqlite3_last_insert_rowid(impl_->db);
}

int64_t Database::Changes() const { return sqlite3_changes64(impl_->db); }

bool Database::InTransaction() const {
  return sqlite3_get_autocommit(impl_->db) == 0;
}

const std::filesystem::path& Database::path() const { return impl_->path; }

// ---------------------------------------------------------------------------
// Transaction

StatusOr<Transaction> Transaction::Begin(Database& db, Mode mode) {
  if (db.InTransaction()) {
    return FailedPreconditionError(
        "a transaction is already open on this connection; transactions do "
        "not nest");
  }
  std::string_view sql = "BEGIN IMMEDIATE";
  if (mode == Mode::kDeferred) sql = "BEGIN DEFERRED";
  if (mode == Mode::kExclusive) sql = "BEGIN EXCLUSIVE";
  RFS_RETURN_IF_ERROR(db.Exec(sql));
  return Transaction(&db);
}

Transaction::Transaction(Transaction&& other) noexcept
    : db_(std::exchange(other.db_, nullptr)) {}

Transaction& Transaction::operator=(Transaction&& other) noexcept {
  if (this != &other) {
    if (db_ != nullptr) (void)Rollback();
    db_ = std::exchange(other.db_, nullptr);
  }
  return *this;
}

Transaction::~Transaction() {
  // A destructor cannot report; a failed rollback leaves the transaction to
  // SQLite, which rolls it back when the connection closes.
  if (db_ != nullptr) (void)Rollback();
}

Status Transaction::Commit() {
  if (db_ == nullptr)
    return FailedPreconditionError("transaction already ended");
  RFS_RETURN_IF_ERROR(db_->Exec("COMMIT"));
  db_ = nullptr;
  return Status::Ok();
}

Status Transaction::Rollback() {
  if (db_ == nullptr)
    return FailedPreconditionError("transaction already ended");
  Database* db = std::exchange(db_, nullptr);
  // SQLite may already have rolled back by itself (after SQLITE_FULL, say);
  // a ROLLBACK then would fail for no reason.
  if (!db->InTransaction()) return Status::Ok();
  return db->Exec("ROLLBACK");
}

}  // namespace rfs::storage
