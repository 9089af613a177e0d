#include "storage/stream_tables.h"

#include <gtest/gtest.h>

#include <functional>
#include <set>
#include <string>
#include <tuple>
#include <vector>

#include "core/streams.h"
#include "core/testing/test_env.h"
#include "storage/database.h"
#include "storage/testing/postgres_server.h"
#include "storage/testing/scratch_database.h"

namespace rfs::storage {
namespace {

// What a table is, as far as statements and constraints can tell: its
// columns (name, type, NOT NULL), its indexes' column lists (the rowid key's
// included), its foreign keys and its CHECK and UNIQUE clauses.
struct TableShape {
  std::set<std::tuple<std::string, std::string, int64_t>> columns;
  std::set<std::string> indexes;
  std::set<std::string> foreign_keys;
  friend bool operator==(const TableShape&, const TableShape&) = default;
};

StatusOr<std::vector<std::vector<std::string>>> Rows(Database& db,
                                                     const std::string& sql,
                                                     int columns) {
  RFS_ASSIGN_OR_RETURN(Statement stmt, db.Prepare(sql));
  std::vector<std::vector<std::string>> out;
  while (true) {
    RFS_ASSIGN_OR_RETURN(const bool has_row, stmt.Step());
    if (!has_row) break;
    std::vector<std::string> row;
    for (int c = 0; c < columns; ++c)
      row.emplace_back(stmt.ColumnIsNull(c) ? "" : stmt.ColumnText(c));
    out.push_back(std::move(row));
  }
  return out;
}

TableShape ShapeOf(Database& db, const std::string& table) {
  TableShape shape;
  auto columns = Rows(db, "PRAGMA table_info(" + table + ")", 4);
  EXPECT_TRUE(columns.ok()) << columns.status();
  for (const auto& c : *columns)
    shape.columns.insert({c[1], c[2], std::stoll(c[3])});
  auto indexes = Rows(db, "PRAGMA index_list(" + table + ")", 4);
  EXPECT_TRUE(indexes.ok());
  for (const auto& index : *indexes) {
    auto info = Rows(db, "PRAGMA index_info(" + index[1] + ")", 3);
    EXPECT_TRUE(info.ok());
    std::string columns_of;
    for (const auto& i : *info) columns_of += i[2] + ",";
    shape.indexes.insert(columns_of + " unique=" + index[2]);
  }
  auto keys = Rows(db, "PRAGMA foreign_key_list(" + table + ")", 7);
  EXPECT_TRUE(keys.ok());
  for (const auto& k : *keys) {
    // A generated item table points at the generated record table.
    std::string parent = k[2];
    if (parent.starts_with("gen_")) parent.erase(0, 4);
    shape.foreign_keys.insert(parent + "." + k[4] + "<-" + k[3] + " " + k[6]);
  }
  return shape;
}

// The CHECK clauses of a table's CREATE statement, in order.
std::vector<std::string> Checks(Database& db, const std::string& table) {
  auto sql = Rows(db,
                  "SELECT sql FROM sqlite_schema WHERE type = 'table' AND "
                  "name = '" +
                      table + "'",
                  1);
  EXPECT_TRUE(sql.ok() && sql->size() == 1u) << table;
  std::vector<std::string> out;
  const std::string& text = (*sql)[0][0];
  for (size_t at = text.find("CHECK ("); at != std::string::npos;
       at = text.find("CHECK (", at + 1)) {
    int depth = 0;
    size_t end = at + 6;
    do {
      if (text[end] == '(') ++depth;
      if (text[end] == ')') --depth;
      ++end;
    } while (depth > 0 && end < text.size());
    out.push_back(text.substr(at, end - at));
  }
  return out;
}

// The tables the stream table generates are the tables the versioned schema
// made, so stores written before the stream table keep working.
// Creates every stream's tables under "gen_" names in `dialect` and calls
// `compare(generated, migrated)` for each of them; returns how many.
int CompareGeneratedTables(
    Database& db,
    const SqlDialect& dialect,
    const std::function<void(const std::string&, const std::string&)>&
        compare) {
  int compared = 0;
  streams::BuiltinStreams::Visit([&](auto stream) {
    StreamTableSpec spec = TableSpecOf<decltype(stream)>();
    const std::string table(spec.table), items(spec.item_table);
    StreamTableSpec renamed = spec;
    const std::string gen_table = "gen_" + table, gen_items = "gen_" + items;
    renamed.table = gen_table;
    if (!items.empty()) renamed.item_table = gen_items;
    ASSERT_TRUE(db.Exec(CreateStreamTablesSql(renamed, dialect)).ok()) << table;
    compare(gen_table, table);
    ++compared;
    if (!items.empty()) {
      compare(gen_items, items);
      ++compared;
    }
  });
  return compared;
}

TEST(StreamTablesTest, GeneratedTablesMatchTheMigratedSchema) {
  rfs::testing::TempDir dir;
  auto db = Database::Open(dir.path() / "s.db", testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_EQ(CompareGeneratedTables(
                *db,
                kSqliteDialect,
                [&](const std::string& generated, const std::string& migrated) {
                  EXPECT_EQ(ShapeOf(*db, generated), ShapeOf(*db, migrated))
                      << migrated;
                  EXPECT_EQ(Checks(*db, generated), Checks(*db, migrated))
                      << migrated;
                }),
            10);
}

// What a PostgreSQL table is, from the catalogue: its columns (name, type,
// nullable, identity), its constraints' definitions and its indexes'
// definitions without their names.
std::set<std::string> PostgresShapeOf(Database& db, const std::string& table) {
  std::set<std::string> shape;
  const auto add = [&](const std::string& sql) {
    auto rows = Rows(db, sql, 1);
    EXPECT_TRUE(rows.ok()) << rows.status();
    for (const auto& r : *rows) {
      // A generated item table points at the generated record table.
      std::string text = r[0];
      for (size_t at = text.find("gen_"); at != std::string::npos;
           at = text.find("gen_"))
        text.erase(at, 4);
      shape.insert(text);
    }
  };
  const std::string where = "'" + table + "'";
  add("SELECT column_name || ' ' || data_type || ' ' || is_nullable || ' ' ||"
      " is_identity FROM information_schema.columns WHERE table_name = " +
      where);
  add("SELECT pg_get_constraintdef(oid) FROM pg_constraint WHERE conrelid = " +
      where + "::regclass");
  add("SELECT regexp_replace(indexdef, 'INDEX \\S+ ON', 'INDEX ON') FROM"
      " pg_indexes WHERE tablename = " +
      where);
  return shape;
}

// The same check on PostgreSQL: the generator in kPostgresDialect makes what
// the rendered migrations made.
TEST(StreamTablesTest, GeneratedTablesMatchTheMigratedSchemaOnPostgresql) {
  rfs::testing::TempDir dir;
  auto url = testing::ScratchDatabaseUrl(
      SqlBackend::kPostgres, dir.path(), "stream_tables");
  ASSERT_TRUE(url.ok()) << url.status();
  auto db = Database::OpenUrl(*url, testing::ScratchOpenOptions());
  ASSERT_TRUE(db.ok()) << db.status();
  EXPECT_EQ(CompareGeneratedTables(
                *db,
                kPostgresDialect,
                [&](const std::string& generated, const std::string& migrated) {
                  const auto shape = PostgresShapeOf(*db, migrated);
                  EXPECT_FALSE(shape.empty()) << migrated;
                  EXPECT_EQ(PostgresShapeOf(*db, generated), shape) << migrated;
                }),
            10);
}

TEST(StreamTablesTest, StatementsNameTheTraitsColumns) {
  const StreamTableSpec odometry = TableSpecOf<streams::Odometry>();
  EXPECT_EQ(InsertRowSql(odometry),
            "INSERT INTO odometry (survey, t_ns, distance_m) VALUES (?, ?, ?)");
  EXPECT_EQ(SelectRowsSql(odometry),
            "SELECT t_ns, distance_m FROM odometry WHERE survey = ? AND t_ns "
            "BETWEEN ? AND ? ORDER BY t_ns, key");
  const StreamTableSpec wifi = TableSpecOf<streams::Wifi>();
  EXPECT_EQ(InsertItemSql(wifi),
            "INSERT INTO wifi_readings (scan, bssid, ssid, freq_mhz, rssi_dbm,"
            " noise_dbm) VALUES (?, ?, ?, ?, ?, ?)");
  // The scans' beams are a BLOB named apart from the CSV column.
  EXPECT_EQ(TableSpecOf<streams::Scans>().columns.back().name, "ranges");
}

}  // namespace
}  // namespace rfs::storage
