#ifndef RFS_INGEST_INTERNAL_CSV_H_
#define RFS_INGEST_INTERNAL_CSV_H_

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::ingest::internal {

// Splits a CSV byte stream, fed in arbitrary chunks, into rows of fields (RFC
// 4180: comma separated, fields optionally in double quotes with "" for a
// quote, LF or CRLF line ends). Memory is bounded by the longest line, which is
// refused past `max_line_bytes`. Empty lines are skipped but counted, so line
// numbers match what an editor shows.
class CsvSplitter {
 public:
  // Called for each row with its 1-based line number; the views live until the
  // call returns.
  using RowFn = std::function<void(
      int64_t line, const std::vector<std::string_view>& fields)>;

  CsvSplitter(size_t max_line_bytes, RowFn on_row)
      : max_line_bytes_(max_line_bytes), on_row_(std::move(on_row)) {}

  // Returns false once a fatal error (line too long, unterminated quote)
  // stopped the parse; error() then says why and line() where.
  bool Feed(std::string_view chunk);
  bool Finish();

  const std::optional<std::string>& error() const { return error_; }
  int64_t line() const { return line_; }

 private:
  bool EmitLine();

  size_t max_line_bytes_;
  RowFn on_row_;
  std::string pending_;
  int64_t line_ = 0;
  std::optional<std::string> error_;
  std::vector<std::string> unquoted_;
};

// Quotes a field when it holds a comma, quote or line break.
std::string CsvEscape(std::string_view field);

// Field parsers: InvalidArgument with a message that quotes the text. Numbers
// must be plain decimals or integers (no leading/trailing space); doubles must
// be finite.
StatusOr<int64_t> ParseInt64Field(std::string_view text);
StatusOr<double> ParseDoubleField(std::string_view text);

}  // namespace rfs::ingest::internal

#endif  // RFS_INGEST_INTERNAL_CSV_H_
