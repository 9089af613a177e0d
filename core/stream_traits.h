#ifndef RFS_CORE_STREAM_TRAITS_H_
#define RFS_CORE_STREAM_TRAITS_H_

#include <concepts>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/time.h"

// The vocabulary of a survey's record streams (core/streams.h holds the
// table). A stream is a struct of traits: its name, its bundle member and SQL
// table, its columns (one per CSV field and SQL column) and how a typed record
// becomes a row of column values and back. The bundle reader and writer
// (ingest/) and the survey store (storage/) derive everything else from it, so
// adding a stream is one entry in the table plus its record type.
namespace rfs::streams {

// What is wrong with one field of a row: reported as file:line:field.
struct FieldError {
  std::string field;
  std::string message;
};

// A physical bound on a column's value: nullopt when the value is within it,
// otherwise the message ("-180 dBm is outside [-120, 0]").
template <typename T>
using CheckFn = std::optional<std::string> (*)(const T&);

// One column of a stream. The value types the two sides know how to encode
// are Time (nanoseconds), int64_t, int, double, std::optional<double> (an
// empty CSV field, SQL NULL), std::string (UTF-8), MotorCommandKind, Bssid and
// std::vector<float> (space-separated in CSV, little-endian float32 in SQL).
template <typename T>
struct Column {
  using Value = T;
  std::string_view name;  // The CSV header field and, by default, SQL column.
  CheckFn<T> check = nullptr;
  // A text that names a bundle member: the folder it must be under ("rgb/").
  // The reader checks that the member exists and counts it as referenced.
  std::string_view member_dir = {};
  // The SQL column when it differs from `name` (scans' `ranges` BLOB).
  std::string_view sql_name = {};
  // An SQL CHECK expression on the stored column, in standard SQL.
  std::string_view sql_check = {};

  constexpr std::string_view sql_column() const {
    return sql_name.empty() ? name : sql_name;
  }
};

// A grouped stream's count of distinct item values, under `name` in the
// store's counts ("distinct_bssids" of column "bssid").
struct DistinctCount {
  std::string_view name;
  std::string_view column;
};

// Every row starts with its time.
inline constexpr Column<Time> kTimeColumn{.name = "t_ns"};

namespace internal {
template <typename Row, typename Columns, size_t... I>
constexpr bool ColumnsMatch(std::index_sequence<I...>) {
  return (std::same_as<std::tuple_element_t<I, Row>,
                       typename std::remove_cvref_t<
                           std::tuple_element_t<I, Columns>>::Value> &&
          ...);
}
}  // namespace internal

// A tuple of Column<T> whose value types are those of `Row`, in order, the
// first of them the time.
template <typename Columns, typename Row>
concept ColumnsOf = std::tuple_size_v<Columns>
== std::tuple_size_v<Row>&& std::same_as<std::tuple_element_t<0, Row>, Time>&&
        internal::ColumnsMatch<Row, Columns>(
            std::make_index_sequence<std::tuple_size_v<Row>>());

// What every stream declares.
template <typename S>
concept StreamTraits = requires {
  typename S::Record;
  typename S::Row;
  { S::kName } -> std::convertible_to<std::string_view>;
  { S::kMember } -> std::convertible_to<std::string_view>;
  { S::kTable } -> std::convertible_to<std::string_view>;
}
&&ColumnsOf<std::remove_cvref_t<decltype(S::kColumns)>,
            typename S::Row>&& requires(const typename S::Record& r) {
  { r.t } -> std::convertible_to<Time>;
};

// A stream whose CSV row is one record.
template <typename S>
concept FlatStream = StreamTraits<S> &&
    requires(const typename S::Record& r, typename S::Row row) {
  { S::ToRow(r) } -> std::same_as<typename S::Row>;
  { S::FromRow(std::move(row)) } -> std::same_as<typename S::Record>;
};

// A stream whose record groups the consecutive rows of one time (a WiFi scan
// and its readings, one row per reading). In SQL the records are a table of
// (survey, t_ns) and the items a child table pointing at it.
template <typename S>
concept GroupedStream = StreamTraits<S> &&
    requires(typename S::Record& r,
             const typename S::Item& item,
             typename S::Row row) {
  { S::kItemTable } -> std::convertible_to<std::string_view>;
  { S::kItemParent } -> std::convertible_to<std::string_view>;
  { S::ToRow(r.t, item) } -> std::same_as<typename S::Row>;
  { S::ItemFromRow(std::move(row)) } -> std::same_as<typename S::Item>;
  { S::Items(r) } -> std::same_as<std::vector<typename S::Item>&>;
};

// Besides the members the concepts require, a stream may declare:
// - kEqualTimes: rows may share a time stamp (default: only grouped rows);
// - CheckRow(const Row&) -> optional<FieldError>: a rule over a whole row;
// - CheckAfter(const Row& previous, const Row&): a rule between rows;
// - CumulativeDistanceM(record) or DistanceM(previous, record): the distance
//   the stream measures, for the statistics;
// - grouped: CheckItem(record, item), DistinctKey(item), kDistinctCount;
// - kSqlUnique, kSqlLookups: a column unique within a survey, columns with
//   an index of their own;
// - CheckStored(const StoredRow&) -> Status: a stored row it cannot decode;
// - the stored form below.
template <typename S>
concept Stream = FlatStream<S> || GroupedStream<S>;

// A stream the store keeps in another form than the bundle's (frames: the
// store's rows name the frame store's objects). It declares StoredRecord,
// StoredRow, kStoredColumns, ToStoredRow and FromStoredRow.
template <typename S>
concept HasStoredForm = requires {
  typename S::StoredRecord;
};

template <typename S>
struct StoredFormOf {
  using Record = typename S::Record;
  using Row = typename S::Row;
  static constexpr const auto& Columns() { return S::kColumns; }
  static Row ToRow(const Record& r) { return S::ToRow(r); }
  static Record FromRow(Row row) { return S::FromRow(std::move(row)); }
};

template <HasStoredForm S>
struct StoredFormOf<S> {
  using Record = typename S::StoredRecord;
  using Row = typename S::StoredRow;
  static constexpr const auto& Columns() { return S::kStoredColumns; }
  static Row ToRow(const Record& r) { return S::ToStoredRow(r); }
  static Record FromRow(Row row) { return S::FromStoredRow(std::move(row)); }
};

// The record the store appends and reads for stream S.
template <typename S>
using StoredRecordOf = typename StoredFormOf<S>::Record;

// Whether rows of S may share a time stamp (several sonars, one WiFi scan's
// readings); otherwise times strictly increase.
template <typename S>
constexpr bool EqualTimesAllowed() {
  if constexpr (requires { S::kEqualTimes; }) {
    return S::kEqualTimes;
  } else {
    return GroupedStream<S>;
  }
}

// The position of stream T in the list S...
template <typename T, typename... S>
constexpr size_t IndexOf() {
  size_t index = 0;
  bool found = false;
  ((found = found || std::same_as<T, S>, index += found ? 0 : 1), ...);
  return index;
}

// An ordered list of streams: the reader's, the writer's and the store's set.
template <Stream... S>
struct StreamList {
  static constexpr size_t kSize = sizeof...(S);
  // Calls fn(S{}) for each stream in order; stops at the first error.
  template <typename Fn>
  static auto ForEach(Fn&& fn) {
    decltype(fn(std::tuple_element_t<0, std::tuple<S...>>{})) status;
    ((status.ok() ? (void)(status = fn(S{})) : (void)0), ...);
    return status;
  }
  // Calls fn(S{}) for each stream, all of them.
  template <typename Fn>
  static void Visit(Fn&& fn) {
    (fn(S{}), ...);
  }
  template <typename T>
  static constexpr bool kContains = (std::same_as<T, S> || ...);
  // T's position in the list.
  template <typename T>
  static constexpr size_t Index() {
    static_assert(kContains<T>);
    return IndexOf<T, S...>();
  }
};

// One vector of records per stream of a list, by stream: what a consumer
// that asks for several streams (a variant's inputs) holds.
template <typename List, template <typename> typename RecordOf>
class RecordsOf;
template <Stream... S, template <typename> typename RecordOf>
class RecordsOf<StreamList<S...>, RecordOf> {
 public:
  template <Stream T>
  std::vector<RecordOf<T>>& Of() {
    static_assert(StreamList<S...>::template kContains<T>);
    return std::get<IndexOf<T, S...>()>(records_);
  }
  template <Stream T>
  const std::vector<RecordOf<T>>& Of() const {
    static_assert(StreamList<S...>::template kContains<T>);
    return std::get<IndexOf<T, S...>()>(records_);
  }

 private:
  std::tuple<std::vector<RecordOf<S>>...> records_;
};

template <typename List, typename... More>
struct Extend;
template <typename... S, typename... More>
struct Extend<StreamList<S...>, More...> {
  using type = StreamList<S..., More...>;
};
// A list with more streams after those of `List` (a test adds one).
template <typename List, typename... More>
using ExtendedList = typename Extend<List, More...>::type;

}  // namespace rfs::streams

#endif  // RFS_CORE_STREAM_TRAITS_H_
