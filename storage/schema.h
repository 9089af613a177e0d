#ifndef RFS_STORAGE_SCHEMA_H_
#define RFS_STORAGE_SCHEMA_H_

#include <span>
#include <string_view>

#include "core/status.h"
#include "storage/database.h"

namespace rfs::storage {

// One step of the schema history. A database at version `version - 1` runs
// `sql` and is then at `version` (SQLite: PRAGMA user_version; PostgreSQL:
// the one row of table schema_version), both in one transaction, so a failed
// step leaves the database at the version before it. `sql` is SQLite's DDL;
// on PostgreSQL it runs as RenderDdl (storage/sql_dialect.h) renders it.
// Steps are append-only: a released step is never edited, a change is a new
// step. docs/storage.md describes the policy and every version.
struct Migration {
  int version = 0;
  std::string_view description;
  std::string_view sql;
};

// The built-in history, versions 1, 2, ... in order.
std::span<const Migration> SchemaMigrations();

// The version a database has after Migrate(): the last built-in step's.
int LatestSchemaVersion();

// The schema version of the database (0 for a new one).
StatusOr<int> SchemaVersion(Database& db);

// Sets the schema version, inside the caller's transaction if one is open.
// Migrate's; tests and tools use it to fake a database from another build.
Status SetSchemaVersion(Database& db, int version);

// Whether the database has a table named `table`.
StatusOr<bool> TableExists(Database& db, std::string_view table);

// Serializes schema changes between connections for as long as it lives. On
// SQLite the write lock of BEGIN IMMEDIATE does that and this holds nothing;
// on PostgreSQL it is a session advisory lock, taken before the change's
// transaction begins (so that the transaction's snapshot, taken at its first
// statement, sees what the previous holder committed).
class SchemaLock {
 public:
  static StatusOr<SchemaLock> Acquire(Database& db);
  SchemaLock(SchemaLock&& other) noexcept;
  SchemaLock& operator=(SchemaLock&&) = delete;
  ~SchemaLock();

 private:
  explicit SchemaLock(Database* db) : db_(db) {}
  Database* db_ = nullptr;  // Null when nothing is held.
};

// Applies the built-in steps the database has not had yet, then creates the
// tables of any stream of the stream table (core/streams.h) that the steps
// did not make (a stream added after them needs no step). Database::Open
// calls this; there is no need to call it again.
Status Migrate(Database& db);

// Applies the steps of `steps` (which must be numbered 1, 2, ... without gaps;
// kInternal otherwise) that are newer than the database. kFailedPrecondition
// when the database's version is newer than the last step: it was written by
// a newer build and this one must not touch it. Safe against another process
// migrating the same file at the same time: each step rechecks the version
// inside its write transaction. Foreign keys are not enforced while a step
// runs, so that a step may rebuild a parent table without the DROP cascading
// into its children; a step that leaves a dangling reference fails with
// kFailedPrecondition and is rolled back. Must not be called inside a
// transaction.
Status Migrate(Database& db, std::span<const Migration> steps);

}  // namespace rfs::storage

#endif  // RFS_STORAGE_SCHEMA_H_
