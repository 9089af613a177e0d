#ifndef RFS_STORAGE_STREAM_TABLES_H_
#define RFS_STORAGE_STREAM_TABLES_H_

#include <bit>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "core/stream_traits.h"
#include "core/time.h"
#include "storage/database.h"
#include "storage/sql_dialect.h"

// The SQL side of the record streams (core/streams.h): each column value
// type's SQL type, binding and decoding, and the tables and statements of a
// stream, generated once from its traits. Statements use only standard SQL
// with ? parameters; what a dialect spells differently is in SqlDialect
// (storage/sql_dialect.h).
namespace rfs::storage {

StatusOr<int> IntFromSql(int64_t value, std::string_view what);
std::string EncodeFloats(const std::vector<float>& values);
StatusOr<std::vector<float>> DecodeFloats(std::string_view bytes);

template <typename T>
struct SqlCodec;

template <>
struct SqlCodec<Time> {
  static constexpr SqlType kType = SqlType::kInteger;
  static Status Bind(Statement& s, int i, Time v) { return s.Bind(i, v.ns()); }
  static StatusOr<Time> Read(const Statement& s, int c) {
    return Time::FromNs(s.ColumnInt64(c));
  }
};
template <>
struct SqlCodec<int64_t> {
  static constexpr SqlType kType = SqlType::kInteger;
  static Status Bind(Statement& s, int i, int64_t v) { return s.Bind(i, v); }
  static StatusOr<int64_t> Read(const Statement& s, int c) {
    return s.ColumnInt64(c);
  }
};
template <>
struct SqlCodec<int> {
  static constexpr SqlType kType = SqlType::kInteger;
  static Status Bind(Statement& s, int i, int v) { return s.Bind(i, v); }
  static StatusOr<int> Read(const Statement& s, int c) {
    return IntFromSql(s.ColumnInt64(c), "integer");
  }
};
template <>
struct SqlCodec<double> {
  static constexpr SqlType kType = SqlType::kReal;
  static Status Bind(Statement& s, int i, double v) { return s.Bind(i, v); }
  static StatusOr<double> Read(const Statement& s, int c) {
    return s.ColumnDouble(c);
  }
};
// The one nullable type.
template <>
struct SqlCodec<std::optional<double>> {
  static constexpr SqlType kType = SqlType::kReal;
  static constexpr bool kNullable = true;
  static Status Bind(Statement& s, int i, const std::optional<double>& v) {
    return s.Bind(i, v);
  }
  static StatusOr<std::optional<double>> Read(const Statement& s, int c) {
    return s.ColumnOptionalDouble(c);
  }
};
template <>
struct SqlCodec<std::string> {
  static constexpr SqlType kType = SqlType::kText;
  static Status Bind(Statement& s, int i, const std::string& v) {
    return s.Bind(i, std::string_view(v));
  }
  static StatusOr<std::string> Read(const Statement& s, int c) {
    return std::string(s.ColumnText(c));
  }
};
template <>
struct SqlCodec<MotorCommandKind> {
  static constexpr SqlType kType = SqlType::kText;
  static Status Bind(Statement& s, int i, MotorCommandKind v) {
    return s.Bind(i, MotorCommandName(v));
  }
  static StatusOr<MotorCommandKind> Read(const Statement& s, int c) {
    auto kind = ParseMotorCommand(s.ColumnText(c));
    if (!kind.ok()) return DataLossError(kind.status().message(), "commands");
    return *kind;
  }
};
// The 48 bits as an integer.
template <>
struct SqlCodec<Bssid> {
  static constexpr SqlType kType = SqlType::kInteger;
  static Status Bind(Statement& s, int i, const Bssid& v) {
    return s.Bind(i, static_cast<int64_t>(v.bits()));
  }
  static StatusOr<Bssid> Read(const Statement& s, int c) {
    const int64_t bits = s.ColumnInt64(c);
    if (bits < 0 || bits > 0xffff'ffff'ffffLL) {
      return DataLossError(
          "stored BSSID " + std::to_string(bits) + " is not 48 bits",
          "wifi_readings");
    }
    return Bssid(static_cast<uint64_t>(bits));
  }
};
// Little-endian IEEE float32 per value, whatever the host's byte order; NaN
// and Inf survive.
template <>
struct SqlCodec<std::vector<float>> {
  static constexpr SqlType kType = SqlType::kBlob;
  static Status Bind(Statement& s, int i, const std::vector<float>& v) {
    return s.Bind(i, Blob{EncodeFloats(v)});
  }
  static StatusOr<std::vector<float>> Read(const Statement& s, int c) {
    return DecodeFloats(s.ColumnBlob(c));
  }
};

template <typename T>
constexpr bool IsNullable() {
  if constexpr (requires { SqlCodec<T>::kNullable; }) {
    return SqlCodec<T>::kNullable;
  } else {
    return false;
  }
}

// One column's name and DDL, for the generators in stream_tables.cc.
struct SqlColumn {
  std::string_view name;
  SqlType type;
  bool nullable;
  std::string_view check;
};

template <typename Columns, typename Row>
std::vector<SqlColumn> SqlColumnsOf(const Columns& columns, size_t first) {
  std::vector<SqlColumn> out;
  [&]<size_t... I>(std::index_sequence<I...>) {
    (((I >= first)
          ? out.push_back({std::get<I>(columns).sql_column(),
                           SqlCodec<std::tuple_element_t<I, Row>>::kType,
                           IsNullable<std::tuple_element_t<I, Row>>(),
                           std::get<I>(columns).sql_check})
          : void()),
     ...);
  }
  (std::make_index_sequence<std::tuple_size_v<Row>>());
  return out;
}

// A stream's tables as the generators see them.
struct StreamTableSpec {
  std::string_view table;
  std::vector<SqlColumn> columns;  // Of `table`, t_ns among them.
  std::string_view unique;         // A column unique within a survey, if any.
  std::vector<std::string_view> lookups;  // Columns with an index of their own.
  // A grouped stream's item table: its name, the column naming the parent
  // row, and its columns.
  std::string_view item_table;
  std::string_view item_parent;
  std::vector<SqlColumn> item_columns;
};

template <streams::Stream S>
StreamTableSpec TableSpecOf() {
  using Form = streams::StoredFormOf<S>;
  StreamTableSpec spec;
  spec.table = S::kTable;
  if constexpr (streams::GroupedStream<S>) {
    spec.columns =
        SqlColumnsOf<decltype(S::kColumns), typename S::Row>(S::kColumns, 0);
    spec.columns.resize(1);  // The record's own table holds its time.
    spec.item_table = S::kItemTable;
    spec.item_parent = S::kItemParent;
    spec.item_columns =
        SqlColumnsOf<decltype(S::kColumns), typename S::Row>(S::kColumns, 1);
  } else {
    spec.columns = SqlColumnsOf<std::remove_cvref_t<decltype(Form::Columns())>,
                                typename Form::Row>(Form::Columns(), 0);
  }
  if constexpr (requires { S::kSqlUnique; }) spec.unique = S::kSqlUnique;
  if constexpr (requires { S::kSqlLookups; }) {
    for (std::string_view c : S::kSqlLookups) spec.lookups.push_back(c);
  }
  return spec;
}

// CREATE TABLE and CREATE INDEX statements of a stream's tables: rows point
// at their survey (ON DELETE CASCADE) and are indexed on (survey, t_ns).
std::string CreateStreamTablesSql(const StreamTableSpec& spec,
                                  const SqlDialect& dialect = kSqliteDialect);
// INSERT of one record row (survey first; a grouped stream's returns the
// new row's key), and of one item row (parent first).
std::string InsertRowSql(const StreamTableSpec& spec);
std::string InsertItemSql(const StreamTableSpec& spec);
// SELECT of a survey's rows in [from, to] in time order, the columns in
// spec order; for a grouped stream the record key, time, item key and the
// item columns, LEFT JOINed so that records without items are kept.
std::string SelectRowsSql(const StreamTableSpec& spec);

// Creates the stream's tables and indexes when the database lacks its
// record table, inside a transaction; a database that has it is left alone.
Status CreateStreamTablesIfMissing(Database& db, const StreamTableSpec& spec);

// The same for every stream of `List`. The versioned migrations
// (storage/schema.h) made the tables of the streams that existed when they
// were written, which are those the specs generate; a stream added to the
// table later gets its tables here, at open, with no migration step.
template <typename List>
Status CreateMissingStreamTables(Database& db) {
  return List::ForEach([&db](auto stream) {
    return CreateStreamTablesIfMissing(db, TableSpecOf<decltype(stream)>());
  });
}

// Binds `row` to parameters first, first + 1, ...
template <typename Row>
Status BindRow(Statement& stmt, int first, const Row& row, size_t skip = 0) {
  Status status;
  [&]<size_t... I>(std::index_sequence<I...>) {
    int index = first;
    (((I >= skip && status.ok())
          ? (void)(status = SqlCodec<std::tuple_element_t<I, Row>>::Bind(
                       stmt, index++, std::get<I>(row)))
          : void()),
     ...);
  }
  (std::make_index_sequence<std::tuple_size_v<Row>>());
  return status;
}

// Reads columns first, first + 1, ... into the row's elements from `skip`.
template <typename Row>
Status ReadRow(const Statement& stmt, int first, Row& row, size_t skip = 0) {
  Status status;
  [&]<size_t... I>(std::index_sequence<I...>) {
    int column = first;
    auto read = [&]<size_t J>() {
      using T = std::tuple_element_t<J, Row>;
      StatusOr<T> v = SqlCodec<T>::Read(stmt, column++);
      if (!v.ok()) {
        status = v.status();
        return;
      }
      std::get<J>(row) = std::move(*v);
    };
    (((I >= skip && status.ok()) ? read.template operator()<I>() : void()),
     ...);
  }
  (std::make_index_sequence<std::tuple_size_v<Row>>());
  return status;
}

}  // namespace rfs::storage

#endif  // RFS_STORAGE_STREAM_TABLES_H_
