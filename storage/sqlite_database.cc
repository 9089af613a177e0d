// The SQLite backend of storage::Database (storage/internal/database_impl.h).
#include <sqlite3.h>

#include <limits>
#include <utility>

#include "storage/internal/database_impl.h"
#include "storage/internal/sqlite_error.h"

namespace rfs::storage {

namespace internal {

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

using internal::TruncatedSql;

// The error of the last failed call on `db`, with its extended code.
Status LastError(sqlite3* db, int rc, std::string_view sql) {
  const int extended = db != nullptr ? sqlite3_extended_errcode(db) : rc;
  // The connection's recorded code can lag behind `rc` for calls that fail
  // before touching the connection (misuse); trust `rc` then.
  const int code = (extended & 0xff) == (rc & 0xff) ? extended : rc;
  return internal::SqliteStatus(
      code, db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc), sql);
}

// The connection, shared with its statements: close_v2 defers the close
// until the last statement is finalized, so a Statement that outlives its
// Database does not dangle.
struct Connection {
  sqlite3* db = nullptr;
  ~Connection() {
    if (db != nullptr) sqlite3_close_v2(db);
  }
};

class SqliteStatement final : public internal::StatementImpl {
 public:
  SqliteStatement(std::shared_ptr<Connection> connection, std::string sql)
      : StatementImpl(std::move(sql)),
        connection_(std::move(connection)),
        db_(connection_->db) {}
  ~SqliteStatement() override {
    if (stmt_ != nullptr) sqlite3_finalize(stmt_);
  }
  sqlite3_stmt** handle() { return &stmt_; }

  Status BindInt64(int index, int64_t value) override {
    return Check(sqlite3_bind_int64(stmt_, index, value));
  }
  Status BindDouble(int index, double value) override {
    return Check(sqlite3_bind_double(stmt_, index, value));
  }
  Status BindText(int index, std::string_view text) override {
    return Check(sqlite3_bind_text64(
        stmt_, index, text.data(), text.size(), SQLITE_TRANSIENT, SQLITE_UTF8));
  }
  Status BindBlob(int index, std::string_view bytes, bool copy) override {
    // A null data pointer would bind NULL; an empty blob must stay a blob.
    static constexpr char kEmpty = 0;
    const char* data = bytes.data() != nullptr ? bytes.data() : &kEmpty;
    return Check(sqlite3_bind_blob64(stmt_,
                                     index,
                                     data,
                                     bytes.size(),
                                     copy ? SQLITE_TRANSIENT : SQLITE_STATIC));
  }
  Status BindNull(int index) override {
    return Check(sqlite3_bind_null(stmt_, index));
  }
  StatusOr<bool> Step() override {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    return LastError(db_, rc, sql());
  }
  void Reset() override { sqlite3_reset(stmt_); }
  void ClearBindings() override { sqlite3_clear_bindings(stmt_); }

  int ColumnCount() const override { return sqlite3_column_count(stmt_); }
  int64_t ColumnInt64(int column) const override {
    return sqlite3_column_int64(stmt_, column);
  }
  double ColumnDouble(int column) const override {
    return sqlite3_column_double(stmt_, column);
  }
  std::string_view ColumnText(int column) const override {
    // sqlite3_column_bytes must come after sqlite3_column_text so that it
    // measures the UTF-8 form.
    const auto* text = sqlite3_column_text(stmt_, column);
    const int size = sqlite3_column_bytes(stmt_, column);
    if (text == nullptr) return {};
    return std::string_view(reinterpret_cast<const char*>(text),
                            static_cast<size_t>(size));
  }
  std::string_view ColumnBlob(int column) const override {
    const void* data = sqlite3_column_blob(stmt_, column);
    const int size = sqlite3_column_bytes(stmt_, column);
    if (data == nullptr) return {};
    return std::string_view(static_cast<const char*>(data),
                            static_cast<size_t>(size));
  }
  bool ColumnIsNull(int column) const override {
    return sqlite3_column_type(stmt_, column) == SQLITE_NULL;
  }

 private:
  Status Check(int rc) const {
    return rc == SQLITE_OK ? Status::Ok() : LastError(db_, rc, sql());
  }

  std::shared_ptr<Connection> connection_;
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class SqliteDatabase final : public internal::DatabaseImpl {
 public:
  explicit SqliteDatabase(const std::filesystem::path& path)
      : DatabaseImpl(path, "sqlite:" + path.string()),
        connection_(std::make_shared<Connection>()) {}

  sqlite3* db() const { return connection_->db; }
  sqlite3** handle() { return &connection_->db; }

  SqlBackend backend() const override { return SqlBackend::kSqlite; }
  Status Exec(std::string_view sql) override;
  StatusOr<std::unique_ptr<internal::StatementImpl>> Prepare(
      std::string_view sql) override;
  Status Begin(Transaction::Mode mode) override {
    std::string_view sql = "BEGIN IMMEDIATE";
    if (mode == Transaction::Mode::kDeferred) sql = "BEGIN DEFERRED";
    if (mode == Transaction::Mode::kExclusive) sql = "BEGIN EXCLUSIVE";
    return Exec(sql);
  }
  StatusOr<std::string> ReadBlob(std::string_view table,
                                 std::string_view column,
                                 int64_t rowid) override;
  Status BackupTo(const std::filesystem::path& dest) override;
  int64_t Changes() const override { return sqlite3_changes64(db()); }
  bool InTransaction() const override {
    return sqlite3_get_autocommit(db()) == 0;
  }

 private:
  std::shared_ptr<Connection> connection_;
};

Status SqliteDatabase::Exec(std::string_view sql) {
  const std::string text(sql);
  char* errmsg = nullptr;
  const int rc = sqlite3_exec(db(), text.c_str(), nullptr, nullptr, &errmsg);
  if (rc == SQLITE_OK) return Status::Ok();
  const std::string message = errmsg != nullptr ? errmsg : "";
  sqlite3_free(errmsg);
  return internal::SqliteStatus(sqlite3_extended_errcode(db()), message, text);
}

StatusOr<std::unique_ptr<internal::StatementImpl>> SqliteDatabase::Prepare(
    std::string_view sql) {
  if (sql.size() > static_cast<size_t>(std::numeric_limits<int>::max()))
    return ResourceExhaustedError("SQL text is too long to prepare");
  auto stmt = std::make_unique<SqliteStatement>(connection_, std::string(sql));
  const std::string& text = stmt->sql();
  const char* tail = nullptr;
  const int rc = sqlite3_prepare_v2(
      db(), text.c_str(), static_cast<int>(text.size()), stmt->handle(), &tail);
  if (rc != SQLITE_OK) return LastError(db(), rc, text);
  if (*stmt->handle() == nullptr)
    return InternalError("no SQL statement to prepare in: '" + text + "'");
  if (tail != nullptr) {
    std::string_view rest(tail);
    while (!rest.empty() && (rest.front() == ' ' || rest.front() == '\n' ||
                             rest.front() == '\t' || rest.front() == ';'))
      rest.remove_prefix(1);
    if (!rest.empty()) {
      return InternalError("Prepare takes one statement; trailing SQL in: " +
                           TruncatedSql(text));
    }
  }
  return std::unique_ptr<internal::StatementImpl>(std::move(stmt));
}

StatusOr<std::string> SqliteDatabase::ReadBlob(std::string_view table,
                                               std::string_view column,
                                               int64_t rowid) {
  const std::string table_name(table);
  const std::string column_name(column);
  const std::string what = "read blob " + table_name + "." + column_name +
                           " of rowid " + std::to_string(rowid);
  sqlite3_blob* blob = nullptr;
  const int rc = sqlite3_blob_open(db(),
                                   "main",
                                   table_name.c_str(),
                                   column_name.c_str(),
                                   rowid,
                                   /*flags=*/0,
                                   &blob);
  if (rc != SQLITE_OK) {
    const std::string message = sqlite3_errmsg(db());
    Status s = LastError(db(), rc, what);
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
  if (read_rc != SQLITE_OK) s = LastError(db(), read_rc, what);
  sqlite3_blob_close(blob);
  if (!s.ok()) return s;
  return out;
}

Status SqliteDatabase::BackupTo(const std::filesystem::path& dest) {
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
  sqlite3_backup* backup = sqlite3_backup_init(out, "main", db(), "main");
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

// journal_mode=WAL, foreign_keys=ON and the synchronous setting.
Status ApplySettings(SqliteDatabase& db, const OpenOptions& options) {
  // Before the switch to WAL, so that kOff skips the fsyncs of the switch too.
  std::string_view synchronous = "PRAGMA synchronous=NORMAL";
  if (options.synchronous == OpenOptions::Synchronous::kFull)
    synchronous = "PRAGMA synchronous=FULL";
  if (options.synchronous == OpenOptions::Synchronous::kOff)
    synchronous = "PRAGMA synchronous=OFF";
  RFS_RETURN_IF_ERROR(db.Exec(synchronous));
  // The first statement that reads the file: where a file that is not a
  // database (kDataLoss) is found.
  RFS_ASSIGN_OR_RETURN(auto stmt, db.Prepare("PRAGMA journal_mode=WAL"));
  RFS_ASSIGN_OR_RETURN(const bool row, stmt->Step());
  const std::string mode(row ? stmt->ColumnText(0) : "");
  if (mode != "wal") {
    return FailedPreconditionError(
        "could not switch the database to WAL journal mode (got '" + mode +
        "'); it must be a file on a local file system");
  }
  return db.Exec("PRAGMA foreign_keys=ON");
}

}  // namespace

namespace internal {

StatusOr<std::unique_ptr<DatabaseImpl>> OpenSqlite(
    const std::filesystem::path& path, const OpenOptions& options) {
  auto db = std::make_unique<SqliteDatabase>(path);
  int flags = SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX;
  if (options.create_if_missing) flags |= SQLITE_OPEN_CREATE;
  const int rc = sqlite3_open_v2(path.c_str(), db->handle(), flags, nullptr);
  if (rc != SQLITE_OK) {
    // sqlite3_open_v2 hands out a handle even on failure; Connection closes
    // it.
    return LastError(db->db(), rc, "").WithContext(path.string());
  }
  sqlite3_extended_result_codes(db->db(), 1);
  sqlite3_busy_timeout(db->db(), options.busy_timeout_ms);
  if (Status s = ApplySettings(*db, options); !s.ok())
    return s.WithContext(path.string());
  return std::unique_ptr<DatabaseImpl>(std::move(db));
}

}  // namespace internal
}  // namespace rfs::storage
