#ifndef RFS_SLAM_INTERNAL_TEXT_FIELDS_H_
#define RFS_SLAM_INTERNAL_TEXT_FIELDS_H_

#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::slam::internal {

// Splits a line of a text file (TUM trajectories, relations files) at
// blanks, tabs and carriage returns, and at commas when `commas` is set.
// Empty fields are dropped.
std::vector<std::string_view> SplitFields(std::string_view line, bool commas);

// Calls `row(context, fields)` for every line of `text` with fields that does
// not start with '#' (SplitFields; `context` is "name:line", 1-based) and
// returns the first error `row` returns.
template <typename RowFn>
Status ForEachFieldLine(std::string_view text,
                        std::string_view name,
                        bool commas,
                        RowFn&& row) {
  int line_number = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) eol = text.size();
    const std::string_view line = text.substr(pos, eol - pos);
    pos = eol + 1;
    ++line_number;
    const std::vector<std::string_view> fields = SplitFields(line, commas);
    if (fields.empty() || fields[0].front() == '#') continue;
    RFS_RETURN_IF_ERROR(
        row(std::string(name) + ":" + std::to_string(line_number), fields));
  }
  return Status::Ok();
}

// InvalidArgument at `context` unless a line has `expected` fields; the
// message names the `layout` ("t1 t2 x y z roll pitch yaw").
Status CheckFieldCount(size_t got,
                       size_t expected,
                       std::string_view layout,
                       const std::string& context);

// A finite number, with an optional leading '+'; InvalidArgument otherwise
// (the caller adds the file and line).
StatusOr<double> ParseFinite(std::string_view text);

// ParseFinite of every field, in order; an error names `context` and the
// field's entry in `names` (as long as `fields`).
StatusOr<std::vector<double>> ParseFiniteFields(
    std::span<const std::string_view> fields,
    std::span<const char* const> names,
    const std::string& context);

}  // namespace rfs::slam::internal

#endif  // RFS_SLAM_INTERNAL_TEXT_FIELDS_H_
