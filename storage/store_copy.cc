#include "storage/store_copy.h"

#include <algorithm>
#include <map>
#include <optional>
#include <set>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "storage/object_gc.h"
#include "storage/schema.h"
#include "storage/sha256.h"

namespace rfs::storage {
namespace {

enum class ColumnType { kInteger, kReal, kText, kBlob };

struct Column {
  std::string name;
  ColumnType type = ColumnType::kText;
  bool primary_key = false;
};

struct Table {
  std::string name;
  std::vector<Column> columns;
  std::vector<std::string> parents;  // Tables its foreign keys name.
};

// One value read from a row, as the column's type keeps it.
struct Value {
  bool null = false;
  int64_t integer = 0;
  double real = 0;
  std::string bytes;  // TEXT and BLOB.
  bool operator==(const Value&) const = default;
};

using Row = std::vector<Value>;

StatusOr<ColumnType> ParseType(std::string_view declared,
                               const std::string& where) {
  if (declared == "INTEGER") return ColumnType::kInteger;
  if (declared == "REAL") return ColumnType::kReal;
  if (declared == "TEXT") return ColumnType::kText;
  if (declared == "BLOB") return ColumnType::kBlob;
  return InternalError(
      "column type '" + std::string(declared) + "' is not one of the schema's",
      where);
}

StatusOr<Table> DescribeTable(Database& db, const std::string& name) {
  Table table{.name = name};
  {
    RFS_ASSIGN_OR_RETURN(Statement info,
                         db.Prepare("SELECT name, type, pk FROM "
                                    "pragma_table_info(?) ORDER BY cid"));
    RFS_RETURN_IF_ERROR(info.Bind(1, name));
    while (true) {
      RFS_ASSIGN_OR_RETURN(const bool has_row, info.Step());
      if (!has_row) break;
      Column column{.name = std::string(info.ColumnText(0)),
                    .primary_key = info.ColumnInt64(2) > 0};
      RFS_ASSIGN_OR_RETURN(
          column.type, ParseType(info.ColumnText(1), name + "." + column.name));
      table.columns.push_back(std::move(column));
    }
  }
  RFS_ASSIGN_OR_RETURN(
      Statement fks,
      db.Prepare("SELECT DISTINCT \"table\" FROM pragma_foreign_key_list(?)"));
  RFS_RETURN_IF_ERROR(fks.Bind(1, name));
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, fks.Step());
    if (!has_row) break;
    if (fks.ColumnText(0) != name)
      table.parents.emplace_back(fks.ColumnText(0));
  }
  return table;
}

// The source's tables, every table after the tables it refers to.
StatusOr<std::vector<Table>> TablesInCopyOrder(Database& db) {
  std::map<std::string, Table> pending;
  {
    RFS_ASSIGN_OR_RETURN(
        Statement names,
        db.Prepare("SELECT name FROM sqlite_schema WHERE type = 'table' AND "
                   "name NOT LIKE 'sqlite\\_%' ESCAPE '\\' ORDER BY name"));
    while (true) {
      RFS_ASSIGN_OR_RETURN(const bool has_row, names.Step());
      if (!has_row) break;
      const std::string name(names.ColumnText(0));
      RFS_ASSIGN_OR_RETURN(Table table, DescribeTable(db, name));
      pending.emplace(name, std::move(table));
    }
  }
  std::vector<Table> ordered;
  std::set<std::string> placed;
  while (!pending.empty()) {
    auto ready = std::find_if(pending.begin(), pending.end(), [&](auto& t) {
      return std::all_of(
          t.second.parents.begin(),
          t.second.parents.end(),
          [&](const std::string& p) { return placed.contains(p); });
    });
    if (ready == pending.end())
      return InternalError("the schema's foreign keys form a cycle",
                           pending.begin()->first);
    placed.insert(ready->first);
    ordered.push_back(std::move(ready->second));
    pending.erase(ready);
  }
  return ordered;
}

Row ReadRow(const Statement& stmt, const std::vector<Column>& columns) {
  Row row(columns.size());
  for (size_t i = 0; i < columns.size(); ++i) {
    const int c = static_cast<int>(i);
    Value& v = row[i];
    v.null = stmt.ColumnIsNull(c);
    if (v.null) continue;
    switch (columns[i].type) {
      case ColumnType::kInteger:
        v.integer = stmt.ColumnInt64(c);
        break;
      case ColumnType::kReal:
        v.real = stmt.ColumnDouble(c);
        break;
      case ColumnType::kText:
        v.bytes = stmt.ColumnText(c);
        break;
      case ColumnType::kBlob:
        v.bytes = stmt.ColumnBlob(c);
        break;
    }
  }
  return row;
}

Status BindValue(Statement& stmt, int index, const Value& v, ColumnType type) {
  if (v.null) return stmt.BindNull(index);
  switch (type) {
    case ColumnType::kInteger:
      return stmt.Bind(index, v.integer);
    case ColumnType::kReal:
      return stmt.Bind(index, v.real);
    case ColumnType::kText:
      return stmt.Bind(index, std::string_view(v.bytes));
    case ColumnType::kBlob:
      return stmt.Bind(index, Blob{v.bytes});
  }
  return InternalError("unknown column type");
}

std::string ColumnList(const Table& t) {
  std::string out;
  for (const Column& c : t.columns) out += (out.empty() ? "" : ", ") + c.name;
  return out;
}

std::vector<size_t> KeyColumns(const Table& t) {
  std::vector<size_t> keys;
  for (size_t i = 0; i < t.columns.size(); ++i)
    if (t.columns[i].primary_key) keys.push_back(i);
  return keys;
}

std::string KeyCondition(const Table& t, const std::vector<size_t>& keys) {
  std::string out;
  int n = 0;
  for (size_t k : keys)
    out += std::string(n++ ? " AND " : "") + t.columns[k].name + " = ?";
  return out;
}

std::string DescribeKey(const Table& t,
                        const std::vector<size_t>& keys,
                        const Row& row) {
  std::string out;
  for (size_t k : keys) {
    if (!out.empty()) out += ", ";
    const Value& v = row[k];
    out +=
        t.columns[k].name + " = " +
        (t.columns[k].type == ColumnType::kInteger ? std::to_string(v.integer)
                                                   : "'" + v.bytes + "'");
  }
  return out;
}

// Copies one table's rows; returns its counts.
class TableCopier {
 public:
  TableCopier(Database& from,
              Database& to,
              const Table& table,
              const StoreCopyOptions& options)
      : from_(from),
        to_(to),
        t_(table),
        options_(options),
        keys_(KeyColumns(table)) {}

  StatusOr<TableCopyCount> Run(bool verify_only) {
    TableCopyCount count{.table = t_.name};
    RFS_ASSIGN_OR_RETURN(count.source_rows,
                         from_.QueryInt64("SELECT COUNT(*) FROM " + t_.name));
    if (keys_.empty())
      return InternalError("table has no primary key to resume by", t_.name);
    RFS_ASSIGN_OR_RETURN(
        Statement select,
        from_.Prepare("SELECT " + ColumnList(t_) + " FROM " + t_.name +
                      " ORDER BY " + t_.columns[keys_[0]].name));
    RFS_ASSIGN_OR_RETURN(
        Statement find,
        to_.Prepare("SELECT " + ColumnList(t_) + " FROM " + t_.name +
                    " WHERE " + KeyCondition(t_, keys_)));
    find_.emplace(std::move(find));
    RFS_ASSIGN_OR_RETURN(Statement insert, to_.Prepare(InsertSql()));
    insert_.emplace(std::move(insert));
    // A table the target has no row of needs no look-ups (the source's keys
    // are unique); one an interrupted copy began is compared row by row.
    RFS_ASSIGN_OR_RETURN(const int64_t target_rows,
                         to_.QueryInt64("SELECT COUNT(*) FROM " + t_.name));
    target_empty_ = target_rows == 0 && !verify_only;
    const std::string phase =
        (verify_only ? "verify rows of " : "rows of ") + t_.name;
    std::vector<Row> batch;
    int64_t done = 0;
    while (true) {
      RFS_ASSIGN_OR_RETURN(const bool has_row, select.Step());
      if (has_row) batch.push_back(ReadRow(select, t_.columns));
      if (batch.size() < static_cast<size_t>(options_.batch_rows) && has_row)
        continue;
      RFS_RETURN_IF_ERROR(CopyBatch(batch, verify_only, count));
      done += static_cast<int64_t>(batch.size());
      batch.clear();
      if (options_.progress)
        options_.progress({phase, done, count.source_rows});
      if (!has_row) break;
    }
    return count;
  }

 private:
  std::string InsertSql() const {
    std::string values;
    for (size_t i = 0; i < t_.columns.size(); ++i)
      values += i == 0 ? "?" : ", ?";
    return "INSERT INTO " + t_.name + " (" + ColumnList(t_) + ") VALUES (" +
           values + ")";
  }

  // The target's row with the key of `row`, if any.
  StatusOr<std::optional<Row>> FindInTarget(const Row& row) {
    if (target_empty_) return std::optional<Row>();
    Statement& find = *find_;
    find.Reset();
    int index = 0;
    for (size_t k : keys_)
      RFS_RETURN_IF_ERROR(BindValue(find, ++index, row[k], t_.columns[k].type));
    RFS_ASSIGN_OR_RETURN(const bool has_row, find.Step());
    if (!has_row) return std::optional<Row>();
    Row found = ReadRow(find, t_.columns);
    find.Reset();
    return std::optional<Row>(std::move(found));
  }

  Status CopyBatch(const std::vector<Row>& batch,
                   bool verify_only,
                   TableCopyCount& count) {
    if (batch.empty()) return Status::Ok();
    std::optional<Transaction> tx;
    if (!verify_only) {
      RFS_ASSIGN_OR_RETURN(Transaction begun, Transaction::Begin(to_));
      tx.emplace(std::move(begun));
    }
    for (const Row& row : batch) {
      RFS_ASSIGN_OR_RETURN(const std::optional<Row> there, FindInTarget(row));
      if (there) {
        if (*there != row)
          return AlreadyExistsError(
              "the target holds other data under the same key (" +
                  DescribeKey(t_, keys_, row) +
                  "): migrate into an empty database, or one that only "
                  "an earlier run of this copy wrote",
              t_.name);
        ++count.present;
        continue;
      }
      if (verify_only)
        return DataLossError(
            "the copy lacks the row with " + DescribeKey(t_, keys_, row),
            t_.name);
      Statement& insert = *insert_;
      insert.Reset();
      for (size_t i = 0; i < row.size(); ++i) {
        RFS_RETURN_IF_ERROR(BindValue(
            insert, static_cast<int>(i) + 1, row[i], t_.columns[i].type));
      }
      RFS_RETURN_IF_ERROR(insert.Run());
      ++count.copied;
    }
    if (tx) RFS_RETURN_IF_ERROR(tx->Commit());
    return Status::Ok();
  }

  Database& from_;
  Database& to_;
  const Table& t_;
  const StoreCopyOptions& options_;
  const std::vector<size_t> keys_;
  bool target_empty_ = false;
  std::optional<Statement> find_;
  std::optional<Statement> insert_;
};

// PostgreSQL's identity columns count on their own: after rows came in with
// their keys, the next generated key must follow the largest.
Status AdvanceIdentity(Database& to, const Table& t) {
  if (to.backend() != SqlBackend::kPostgres) return Status::Ok();
  const std::vector<size_t> keys = KeyColumns(t);
  if (keys.size() != 1 || t.columns[keys[0]].type != ColumnType::kInteger)
    return Status::Ok();
  const std::string& key = t.columns[keys[0]].name;
  RFS_ASSIGN_OR_RETURN(
      Statement stmt,
      to.Prepare("SELECT setval(pg_get_serial_sequence('" + t.name + "', '" +
                 key + "'), (SELECT COALESCE(MAX(" + key + "), 0) + 1 FROM " +
                 t.name + "), false)"));
  RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
  (void)has_row;
  return Status::Ok();
}

Status CopyObjects(const std::vector<std::string>& names,
                   FrameStore& from,
                   FrameStore& to,
                   const StoreCopyOptions& options,
                   StoreCopyReport& report) {
  // One listing of the target instead of a question per object.
  std::unordered_map<std::string, uint64_t> present;
  RFS_RETURN_IF_ERROR(to.ForEachObject([&](const StoredObject& object) {
    present.emplace(object.sha256, object.size_bytes);
    return Status::Ok();
  }));
  int64_t done = 0;
  for (const std::string& name : names) {
    if (!present.contains(name)) {
      RFS_ASSIGN_OR_RETURN(const std::string bytes, from.Get(name));
      // PutBytes checks that the bytes hash to the name.
      RFS_RETURN_IF_ERROR(to.PutBytes(name, bytes));
      ++report.objects_copied;
      report.bytes_copied += bytes.size();
    }
    if (options.progress &&
        (++done % 100 == 0 || done == static_cast<int64_t>(names.size())))
      options.progress({"objects", done, static_cast<int64_t>(names.size())});
  }
  return Status::Ok();
}

Status VerifyObjects(const std::vector<std::string>& names,
                     FrameStore& to,
                     const StoreCopyOptions& options,
                     StoreCopyReport& report) {
  int64_t done = 0;
  for (const std::string& name : names) {
    RFS_ASSIGN_OR_RETURN(const std::string bytes, to.Get(name));
    if (Sha256Hex(bytes) != name)
      return DataLossError("the copied object does not hash to its name", name);
    ++report.objects_verified;
    if (options.progress &&
        (++done % 100 == 0 || done == static_cast<int64_t>(names.size())))
      options.progress(
          {"verify objects", done, static_cast<int64_t>(names.size())});
  }
  return Status::Ok();
}

}  // namespace

StatusOr<StoreCopyReport> CopyStore(Database& from_db,
                                    FrameStore& from_objects,
                                    Database& to_db,
                                    FrameStore& to_objects,
                                    const StoreCopyOptions& options) {
  if (from_db.backend() != SqlBackend::kSqlite)
    return InvalidArgumentError("the source of a copy is a SQLite database");
  RFS_ASSIGN_OR_RETURN(const int from_version, SchemaVersion(from_db));
  RFS_ASSIGN_OR_RETURN(const int to_version, SchemaVersion(to_db));
  if (from_version != to_version)
    return FailedPreconditionError(
        "the source is at schema version " + std::to_string(from_version) +
        " and the target at " + std::to_string(to_version) +
        ": open both with this build first");
  RFS_ASSIGN_OR_RETURN(const std::vector<Table> tables,
                       TablesInCopyOrder(from_db));
  RFS_ASSIGN_OR_RETURN(const std::vector<std::string> objects,
                       ReferencedObjects(from_db));
  StoreCopyReport report;
  report.objects = static_cast<int64_t>(objects.size());
  RFS_RETURN_IF_ERROR(
      CopyObjects(objects, from_objects, to_objects, options, report));
  for (const Table& table : tables) {
    TableCopier copier(from_db, to_db, table, options);
    RFS_ASSIGN_OR_RETURN(TableCopyCount count, copier.Run(false));
    RFS_RETURN_IF_ERROR(AdvanceIdentity(to_db, table));
    report.tables.push_back(count);
  }
  for (const Table& table : tables) {
    TableCopier verifier(from_db, to_db, table, options);
    RFS_RETURN_IF_ERROR(verifier.Run(true));
  }
  RFS_RETURN_IF_ERROR(VerifyObjects(objects, to_objects, options, report));
  return report;
}

}  // namespace rfs::storage
