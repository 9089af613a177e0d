#include "storage/stream_tables.h"

#include "storage/schema.h"

namespace rfs::storage {
namespace {

void AppendColumns(const std::vector<SqlColumn>& columns,
                   const SqlDialect& dialect,
                   std::string& out) {
  for (const SqlColumn& c : columns) {
    out +=
        ",\n  " + std::string(c.name) + " " + std::string(dialect.Name(c.type));
    if (!c.nullable) out += " NOT NULL";
    if (!c.check.empty()) out += " CHECK (" + std::string(c.check) + ")";
  }
}

std::string Names(const std::vector<SqlColumn>& columns,
                  std::string_view prefix) {
  std::string out;
  for (const SqlColumn& c : columns) {
    out +=
        (out.empty() ? "" : ", ") + std::string(prefix) + std::string(c.name);
  }
  return out;
}

std::string Parameters(size_t n) {
  std::string out;
  for (size_t i = 0; i < n; ++i) out += i ? ", ?" : "?";
  return out;
}

}  // namespace

StatusOr<int> IntFromSql(int64_t value, std::string_view what) {
  if (value < std::numeric_limits<int>::min() ||
      value > std::numeric_limits<int>::max()) {
    return DataLossError(std::string(what) + " " + std::to_string(value) +
                         " is out of range");
  }
  return static_cast<int>(value);
}

std::string EncodeFloats(const std::vector<float>& values) {
  std::string out(values.size() * 4, '\0');
  for (size_t i = 0; i < values.size(); ++i) {
    const uint32_t bits = std::bit_cast<uint32_t>(values[i]);
    for (int b = 0; b < 4; ++b)
      out[i * 4 + b] = static_cast<char>((bits >> (8 * b)) & 0xff);
  }
  return out;
}

StatusOr<std::vector<float>> DecodeFloats(std::string_view bytes) {
  if (bytes.size() % 4 != 0) {
    return DataLossError("scan ranges blob has " +
                         std::to_string(bytes.size()) +
                         " bytes, not a multiple of 4");
  }
  std::vector<float> out(bytes.size() / 4);
  for (size_t i = 0; i < out.size(); ++i) {
    uint32_t bits = 0;
    for (int b = 0; b < 4; ++b) {
      bits |=
          static_cast<uint32_t>(static_cast<unsigned char>(bytes[i * 4 + b]))
          << (8 * b);
    }
    out[i] = std::bit_cast<float>(bits);
  }
  return out;
}

std::string CreateStreamTablesSql(const StreamTableSpec& spec,
                                  const SqlDialect& dialect) {
  const std::string table(spec.table);
  std::string out = "CREATE TABLE " + table + " (\n  " +
                    std::string(dialect.key_column) + ",\n  survey " +
                    std::string(dialect.integer) +
                    " NOT NULL REFERENCES surveys (key) ON DELETE CASCADE";
  AppendColumns(spec.columns, dialect, out);
  if (!spec.unique.empty())
    out += ",\n  UNIQUE (survey, " + std::string(spec.unique) + ")";
  out += "\n)" + std::string(dialect.table_options) + ";\n";
  out +=
      "CREATE INDEX " + table + "_by_time ON " + table + " (survey, t_ns);\n";
  for (std::string_view c : spec.lookups) {
    out += "CREATE INDEX " + table + "_by_" + std::string(c) + " ON " + table +
           " (" + std::string(c) + ");\n";
  }
  if (spec.item_table.empty()) return out;
  const std::string items(spec.item_table), parent(spec.item_parent);
  out += "CREATE TABLE " + items + " (\n  " + std::string(dialect.key_column) +
         ",\n  " + parent + " " + std::string(dialect.integer) +
         " NOT NULL REFERENCES " + table + " (key) ON DELETE CASCADE";
  AppendColumns(spec.item_columns, dialect, out);
  out += "\n)" + std::string(dialect.table_options) + ";\n";
  out += "CREATE INDEX " + items + "_by_" + parent + " ON " + items + " (" +
         parent + ");\n";
  return out;
}

std::string InsertRowSql(const StreamTableSpec& spec) {
  // A grouped stream's items need their record's key.
  return "INSERT INTO " + std::string(spec.table) + " (survey, " +
         Names(spec.columns, "") + ") VALUES (" +
         Parameters(spec.columns.size() + 1) + ")" +
         (spec.item_table.empty() ? "" : " RETURNING key");
}

std::string InsertItemSql(const StreamTableSpec& spec) {
  return "INSERT INTO " + std::string(spec.item_table) + " (" +
         std::string(spec.item_parent) + ", " + Names(spec.item_columns, "") +
         ") VALUES (" + Parameters(spec.item_columns.size() + 1) + ")";
}

std::string SelectRowsSql(const StreamTableSpec& spec) {
  const std::string table(spec.table);
  if (spec.item_table.empty()) {
    return "SELECT " + Names(spec.columns, "") + " FROM " + table +
           " WHERE survey = ? AND t_ns BETWEEN ? AND ? ORDER BY t_ns, key";
  }
  return "SELECT s.key, s.t_ns, r.key, " + Names(spec.item_columns, "r.") +
         " FROM " + table + " s LEFT JOIN " + std::string(spec.item_table) +
         " r ON r." + std::string(spec.item_parent) +
         " = s.key WHERE s.survey = ? AND s.t_ns BETWEEN ? AND ?"
         " ORDER BY s.t_ns, s.key, r.key";
}

Status CreateStreamTablesIfMissing(Database& db, const StreamTableSpec& spec) {
  RFS_ASSIGN_OR_RETURN(const bool found, TableExists(db, spec.table));
  if (found) return Status::Ok();
  RFS_ASSIGN_OR_RETURN(SchemaLock lock, SchemaLock::Acquire(db));
  RFS_ASSIGN_OR_RETURN(Transaction tx, Transaction::Begin(db));
  // Another connection may have created it while this one waited.
  RFS_ASSIGN_OR_RETURN(const bool again, TableExists(db, spec.table));
  if (again) return Status::Ok();
  RFS_RETURN_IF_ERROR(
      db.Exec(CreateStreamTablesSql(spec, DialectOf(db.backend())))
          .WithContext("creating the tables of stream table " +
                       std::string(spec.table)));
  return tx.Commit();
}

}  // namespace rfs::storage
