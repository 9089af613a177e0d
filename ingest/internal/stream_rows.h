#ifndef RFS_INGEST_INTERNAL_STREAM_ROWS_H_
#define RFS_INGEST_INTERNAL_STREAM_ROWS_H_

#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include "core/stream_traits.h"
#include "ingest/internal/csv_codec.h"

// A stream's CSV rows, derived from its columns (core/streams.h): the header,
// parsing a row's fields with each column's bounds, and formatting one.
namespace rfs::ingest::internal {

// "t_ns,distance_m": the stream's header line, without the line end.
template <streams::StreamTraits S>
std::string HeaderOf() {
  std::string out;
  std::apply(
      [&out](const auto&... column) {
        ((out += (out.empty() ? "" : ","), out += column.name), ...);
      },
      S::kColumns);
  return out;
}

// The names of the stream's columns, in order.
template <streams::StreamTraits S>
std::vector<std::string_view> ColumnNames() {
  return std::apply(
      [](const auto&... c) { return std::vector<std::string_view>{c.name...}; },
      S::kColumns);
}

// Reports one problem of one row; the reader adds file and line.
using FieldErrorFn = std::function<void(const streams::FieldError&)>;

// Checks one parsed value against its column's bounds.
template <typename T>
std::optional<streams::FieldError> CheckValue(const streams::Column<T>& column,
                                              const T& value) {
  if (column.check == nullptr) return std::nullopt;
  std::optional<std::string> message = column.check(value);
  if (!message) return std::nullopt;
  return streams::FieldError{std::string(column.name), std::move(*message)};
}

// Parses `fields` (as many as the stream has columns) into `row`, checking
// every column's bounds; each problem goes to `error`. Returns whether the
// row is good.
template <streams::StreamTraits S>
bool ParseRow(const std::vector<std::string_view>& fields,
              typename S::Row& row,
              const FieldErrorFn& error) {
  auto parse_one = [&]<size_t I>() {
    const auto& column = std::get<I>(S::kColumns);
    using T = std::tuple_element_t<I, typename S::Row>;
    StatusOr<T> parsed = CsvCodec<T>::Parse(fields[I]);
    if (!parsed.ok()) {
      error({std::string(column.name), parsed.status().message()});
      return false;
    }
    std::get<I>(row) = std::move(*parsed);
    if (auto bad = CheckValue(column, std::get<I>(row))) {
      error(*bad);
      return false;
    }
    return true;
  };
  bool ok = true;
  [&]<size_t... I>(std::index_sequence<I...>) {
    ((ok = parse_one.template operator()<I>() && ok), ...);
  }
  (std::make_index_sequence<std::tuple_size_v<typename S::Row>>());
  if (!ok) return false;
  if constexpr (requires { S::CheckRow(row); }) {
    if (auto bad = S::CheckRow(row)) {
      error(*bad);
      return false;
    }
  }
  return true;
}

// The first problem the reader would report for `row` (the writer refuses to
// write what the reader would refuse).
template <streams::StreamTraits S>
std::optional<streams::FieldError> ValidateRow(const typename S::Row& row) {
  std::optional<streams::FieldError> first;
  [&]<size_t... I>(std::index_sequence<I...>) {
    ((first = first ? first
                    : CheckValue(std::get<I>(S::kColumns), std::get<I>(row))),
     ...);
  }
  (std::make_index_sequence<std::tuple_size_v<typename S::Row>>());
  if constexpr (requires { S::CheckRow(row); }) {
    if (!first) first = S::CheckRow(row);
  }
  return first;
}

// Appends `row` as one CSV line to `out`.
template <streams::StreamTraits S>
void FormatRow(const typename S::Row& row, std::string& out) {
  [&]<size_t... I>(std::index_sequence<I...>) {
    ((out += (I == 0 ? "" : ","),
      CsvCodec<std::tuple_element_t<I, typename S::Row>>::Format(
          std::get<I>(row), out)),
     ...);
  }
  (std::make_index_sequence<std::tuple_size_v<typename S::Row>>());
  out += '\n';
}

}  // namespace rfs::ingest::internal

#endif  // RFS_INGEST_INTERNAL_STREAM_ROWS_H_
