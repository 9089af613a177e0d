#ifndef RFS_STORAGE_INTERNAL_DATABASE_IMPL_H_
#define RFS_STORAGE_INTERNAL_DATABASE_IMPL_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "storage/database.h"

// What a database engine implements behind storage::Database and
// storage::Statement (storage/database.h): SQLite in sqlite_database.cc,
// PostgreSQL in postgres_database.cc. The public classes forward to these and
// keep what is common (NaN refusal, Run, QueryInt64, transaction nesting).
namespace rfs::storage::internal {

constexpr size_t kMaxSqlInMessage = 160;

// The SQL as error messages show it: the first kMaxSqlInMessage characters.
std::string TruncatedSql(std::string_view sql);

class StatementImpl {
 public:
  explicit StatementImpl(std::string sql) : sql_(std::move(sql)) {}
  virtual ~StatementImpl() = default;

  // Parameters are 1-based, columns 0-based, as in storage::Statement.
  virtual Status BindInt64(int index, int64_t value) = 0;
  virtual Status BindDouble(int index, double value) = 0;
  virtual Status BindText(int index, std::string_view text) = 0;
  // Without `copy`, the bytes must outlive the statement's next run.
  virtual Status BindBlob(int index, std::string_view bytes, bool copy) = 0;
  virtual Status BindNull(int index) = 0;
  virtual StatusOr<bool> Step() = 0;
  virtual void Reset() = 0;
  virtual void ClearBindings() = 0;

  virtual int ColumnCount() const = 0;
  virtual int64_t ColumnInt64(int column) const = 0;
  virtual double ColumnDouble(int column) const = 0;
  virtual std::string_view ColumnText(int column) const = 0;
  virtual std::string_view ColumnBlob(int column) const = 0;
  virtual bool ColumnIsNull(int column) const = 0;

  const std::string& sql() const { return sql_; }

 private:
  std::string sql_;
};

class DatabaseImpl {
 public:
  virtual ~DatabaseImpl() = default;

  virtual SqlBackend backend() const = 0;
  virtual Status Exec(std::string_view sql) = 0;
  virtual StatusOr<std::unique_ptr<StatementImpl>> Prepare(
      std::string_view sql) = 0;
  // Starts a transaction of `mode`; the caller checked that none is open.
  virtual Status Begin(Transaction::Mode mode) = 0;
  virtual StatusOr<std::string> ReadBlob(std::string_view table,
                                         std::string_view column,
                                         int64_t rowid) = 0;
  virtual Status BackupTo(const std::filesystem::path& dest) = 0;
  virtual int64_t Changes() const = 0;
  virtual bool InTransaction() const = 0;

  const std::filesystem::path& path() const { return path_; }
  const std::string& url() const { return url_; }

 protected:
  DatabaseImpl(std::filesystem::path path, std::string url)
      : path_(std::move(path)), url_(std::move(url)) {}

 private:
  std::filesystem::path path_;
  std::string url_;
};

// A connected engine, its session settings applied, not yet migrated. Errors
// as Database::Open and Database::OpenUrl document.
StatusOr<std::unique_ptr<DatabaseImpl>> OpenSqlite(
    const std::filesystem::path& path, const OpenOptions& options);
StatusOr<std::unique_ptr<DatabaseImpl>> OpenPostgres(
    std::string_view url, const OpenOptions& options);

}  // namespace rfs::storage::internal

#endif  // RFS_STORAGE_INTERNAL_DATABASE_IMPL_H_
