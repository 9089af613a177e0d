// storage::Database, Statement and Transaction over the engine behind them
// (storage/internal/database_impl.h): what every backend shares.
#include "storage/database.h"

#include <cmath>
#include <utility>

#include "storage/internal/database_impl.h"
#include "storage/schema.h"

namespace rfs::storage {

namespace internal {

std::string TruncatedSql(std::string_view sql) {
  if (sql.size() <= kMaxSqlInMessage) return std::string(sql);
  return std::string(sql.substr(0, kMaxSqlInMessage)) + "...";
}

}  // namespace internal

// ---------------------------------------------------------------------------
// Statement

Statement::Statement(std::unique_ptr<internal::StatementImpl> impl)
    : impl_(std::move(impl)) {}
Statement::Statement(Statement&&) noexcept = default;
Statement& Statement::operator=(Statement&&) noexcept = default;
Statement::~Statement() = default;

Status Statement::Bind(int index, int64_t value) {
  return impl_->BindInt64(index, value);
}

Status Statement::Bind(int index, double value) {
  if (std::isnan(value)) {
    return InvalidArgumentError("parameter " + std::to_string(index) +
                                " is NaN, which SQLite would store as NULL, "
                                "in: " +
                                internal::TruncatedSql(impl_->sql()));
  }
  return impl_->BindDouble(index, value);
}

Status Statement::Bind(int index, std::string_view text) {
  return impl_->BindText(index, text);
}

Status Statement::Bind(int index, Blob blob) {
  return impl_->BindBlob(index, blob.bytes, /*copy=*/true);
}

Status Statement::BindBlobNoCopy(int index, std::string_view bytes) {
  return impl_->BindBlob(index, bytes, /*copy=*/false);
}

Status Statement::BindNull(int index) { return impl_->BindNull(index); }

StatusOr<bool> Statement::Step() { return impl_->Step(); }

Status Statement::Run() {
  RFS_ASSIGN_OR_RETURN(const bool has_row, Step());
  if (has_row) {
    return InternalError("statement returned a row where none was expected: " +
                         internal::TruncatedSql(impl_->sql()));
  }
  return Status::Ok();
}

StatusOr<int64_t> Statement::RunReturningInt64() {
  RFS_ASSIGN_OR_RETURN(const bool has_row, Step());
  if (!has_row) {
    return InternalError("statement returned no row where one was expected: " +
                         internal::TruncatedSql(impl_->sql()));
  }
  const int64_t value = ColumnInt64(0);
  RFS_ASSIGN_OR_RETURN(const bool more, Step());
  if (more) {
    return InternalError("statement returned more than one row: " +
                         internal::TruncatedSql(impl_->sql()));
  }
  return value;
}

void Statement::Reset() { impl_->Reset(); }

void Statement::ClearBindings() { impl_->ClearBindings(); }

int Statement::ColumnCount() const { return impl_->ColumnCount(); }

int64_t Statement::ColumnInt64(int column) const {
  return impl_->ColumnInt64(column);
}

double Statement::ColumnDouble(int column) const {
  return impl_->ColumnDouble(column);
}

std::string_view Statement::ColumnText(int column) const {
  return impl_->ColumnText(column);
}

std::string_view Statement::ColumnBlob(int column) const {
  return impl_->ColumnBlob(column);
}

bool Statement::ColumnIsNull(int column) const {
  return impl_->ColumnIsNull(column);
}

const std::string& Statement::sql() const { return impl_->sql(); }

// ---------------------------------------------------------------------------
// Database

Database::Database(std::unique_ptr<internal::DatabaseImpl> impl)
    : impl_(std::move(impl)) {}
Database::Database(Database&&) noexcept = default;
Database& Database::operator=(Database&&) noexcept = default;
Database::~Database() = default;

namespace {

StatusOr<Database> Migrated(Database db,
                            const OpenOptions& options,
                            std::string_view context) {
  if (options.migrate) {
    if (Status s = Migrate(db); !s.ok()) return s.WithContext(context);
  }
  return db;
}

Status CheckOptions(const OpenOptions& options, std::string_view context) {
  if (options.busy_timeout_ms >= 0) return Status::Ok();
  return InvalidArgumentError("busy_timeout_ms must be >= 0, got " +
                                  std::to_string(options.busy_timeout_ms),
                              std::string(context));
}

}  // namespace

StatusOr<Database> Database::Open(const std::filesystem::path& path,
                                  const OpenOptions& options) {
  RFS_RETURN_IF_ERROR(CheckOptions(options, path.string()));
  RFS_ASSIGN_OR_RETURN(auto impl, internal::OpenSqlite(path, options));
  return Migrated(Database(std::move(impl)), options, path.string());
}

StatusOr<Database> Database::OpenUrl(std::string_view url,
                                     const OpenOptions& options) {
  if (url.starts_with("sqlite:")) {
    return Open(std::filesystem::path(url.substr(7)), options);
  }
  if (!url.starts_with("postgresql://") && !url.starts_with("postgres://")) {
    return InvalidArgumentError(
        "a database URL is sqlite:PATH or postgresql://USER@HOST:PORT/DB, "
        "got '" +
        std::string(url) + "'");
  }
  RFS_RETURN_IF_ERROR(CheckOptions(options, url));
  RFS_ASSIGN_OR_RETURN(auto impl, internal::OpenPostgres(url, options));
  // The URL may hold a password: the context names the database only by its
  // kind and what follows the '@'.
  const size_t at = url.rfind('@');
  const std::string where =
      "postgresql://" + std::string(at == std::string_view::npos
                                        ? url.substr(url.find("//") + 2)
                                        : url.substr(at + 1));
  return Migrated(Database(std::move(impl)), options, where);
}

Status Database::Exec(std::string_view sql) { return impl_->Exec(sql); }

StatusOr<Statement> Database::Prepare(std::string_view sql) {
  RFS_ASSIGN_OR_RETURN(auto impl, impl_->Prepare(sql));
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
  return impl_->ReadBlob(table, column, rowid);
}

Status Database::BackupTo(const std::filesystem::path& dest) {
  return impl_->BackupTo(dest);
}

int64_t Database::Changes() const { return impl_->Changes(); }

bool Database::InTransaction() const { return impl_->InTransaction(); }

SqlBackend Database::backend() const { return impl_->backend(); }

const std::filesystem::path& Database::path() const { return impl_->path(); }

const std::string& Database::url() const { return impl_->url(); }

// ---------------------------------------------------------------------------
// Transaction

StatusOr<Transaction> Transaction::Begin(Database& db, Mode mode) {
  if (db.InTransaction()) {
    return FailedPreconditionError(
        "a transaction is already open on this connection; transactions do "
        "not nest");
  }
  RFS_RETURN_IF_ERROR(db.impl_->Begin(mode));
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
  // the engine, which rolls it back when the connection closes.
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
