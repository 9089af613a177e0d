#include "slam/internal/text_fields.h"

#include <charconv>
#include <cmath>
#include <string>

namespace rfs::slam::internal {

std::vector<std::string_view> SplitFields(std::string_view line, bool commas) {
  const auto separator = [commas](char c) {
    return c == ' ' || c == '\t' || c == '\r' || (commas && c == ',');
  };
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && separator(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !separator(line[j])) ++j;
    if (j > i) fields.push_back(line.substr(i, j - i));
    i = j;
  }
  return fields;
}

Status CheckFieldCount(size_t got,
                       size_t expected,
                       std::string_view layout,
                       const std::string& context) {
  if (got == expected) return Status::Ok();
  return InvalidArgumentError(
      "has " + std::to_string(got) + " fields, expected " +
          std::to_string(expected) + " (" + std::string(layout) + ")",
      context);
}

StatusOr<double> ParseFinite(std::string_view text) {
  double value = 0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (!text.empty() && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || ptr != end || !std::isfinite(value)) {
    return InvalidArgumentError("not a finite number: '" + std::string(text) +
                                "'");
  }
  return value;
}

StatusOr<std::vector<double>> ParseFiniteFields(
    std::span<const std::string_view> fields,
    std::span<const char* const> names,
    const std::string& context) {
  std::vector<double> values;
  values.reserve(fields.size());
  for (size_t k = 0; k < fields.size(); ++k) {
    StatusOr<double> value = ParseFinite(fields[k]);
    if (!value.ok()) {
      return InvalidArgumentError(value.status().message(),
                                  context + ": " + names[k]);
    }
    values.push_back(*value);
  }
  return values;
}

}  // namespace rfs::slam::internal
