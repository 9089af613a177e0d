#include "ingest/internal/csv.h"

#include <charconv>
#include <cmath>

namespace rfs::ingest::internal {

bool CsvSplitter::Feed(std::string_view chunk) {
  if (error_) return false;
  size_t start = 0;
  while (start < chunk.size()) {
    const size_t nl = chunk.find('\n', start);
    if (nl == std::string_view::npos) {
      pending_.append(chunk.substr(start));
      if (pending_.size() > max_line_bytes_) {
        error_ = "line " + std::to_string(line_ + 1) + " is longer than " +
                 std::to_string(max_line_bytes_) + " bytes";
        return false;
      }
      return true;
    }
    pending_.append(chunk.substr(start, nl - start));
    start = nl + 1;
    // A newline inside an open quote belongs to the field.
    size_t quotes = 0;
    for (char c : pending_) quotes += c == '"';
    if (quotes % 2 == 1) {
      pending_.push_back('\n');
      if (pending_.size() > max_line_bytes_) {
        error_ = "line " + std::to_string(line_ + 1) + " is longer than " +
                 std::to_string(max_line_bytes_) + " bytes";
        return false;
      }
      continue;
    }
    if (pending_.size() > max_line_bytes_) {
      error_ = "line " + std::to_string(line_ + 1) + " is longer than " +
               std::to_string(max_line_bytes_) + " bytes";
      return false;
    }
    if (!EmitLine()) return false;
  }
  return true;
}

bool CsvSplitter::Finish() {
  if (error_) return false;
  if (pending_.empty()) return true;
  size_t quotes = 0;
  for (char c : pending_) quotes += c == '"';
  if (quotes % 2 == 1) {
    error_ = "line " + std::to_string(line_ + 1) + " has an unterminated quote";
    return false;
  }
  return EmitLine();
}

bool CsvSplitter::EmitLine() {
  const int64_t first_line = line_ + 1;
  for (char c : pending_) line_ += c == '\n';
  ++line_;
  std::string_view text = pending_;
  if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
  if (text.empty()) {
    pending_.clear();
    return true;
  }
  std::vector<std::string_view> fields;
  unquoted_.clear();
  // Quoted fields are unescaped into unquoted_; reserving an upper bound on
  // their number first keeps the views into it valid (no reallocation moves a
  // short string's inline buffer).
  size_t quote_chars = 0;
  for (char c : text) quote_chars += c == '"';
  unquoted_.reserve(quote_chars / 2 + 1);
  size_t i = 0;
  while (true) {
    if (i < text.size() && text[i] == '"') {
      std::string value;
      ++i;
      while (true) {
        if (i >= text.size()) {
          error_ = "line " + std::to_string(first_line) +
                   " has an unterminated quote";
          return false;
        }
        if (text[i] == '"') {
          if (i + 1 < text.size() && text[i + 1] == '"') {
            value.push_back('"');
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        value.push_back(text[i++]);
      }
      if (i < text.size() && text[i] != ',') {
        error_ = "line " + std::to_string(first_line) +
                 " has characters after a closing quote";
        return false;
      }
      unquoted_.push_back(std::move(value));
      fields.push_back(unquoted_.back());
    } else {
      const size_t comma = text.find(',', i);
      const size_t end = comma == std::string_view::npos ? text.size() : comma;
      fields.push_back(text.substr(i, end - i));
      i = end;
    }
    if (i >= text.size()) break;
    ++i;  // Skips the comma.
    if (i == text.size()) {
      fields.emplace_back();
      break;
    }
  }
  on_row_(first_line, fields);
  pending_.clear();
  return true;
}

std::string CsvEscape(std::string_view field) {
  if (field.find_first_of(",\"\r\n") == std::string_view::npos)
    return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out.push_back('"');
    out.push_back(c);
  }
  out.push_back('"');
  return out;
}

StatusOr<int64_t> ParseInt64Field(std::string_view text) {
  int64_t value = 0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  if (!text.empty() && text.front() == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return InvalidArgumentError("'" + std::string(text) +
                                "' is not an integer");
  }
  return value;
}

StatusOr<double> ParseDoubleField(std::string_view text) {
  if (text.empty())
    return InvalidArgumentError("empty where a number is required");
  // from_chars accepts "inf", "nan" and hex forms; the bundle format allows
  // decimal numbers only.
  for (char c : text) {
    const bool ok = (c >= '0' && c <= '9') || c == '-' || c == '+' ||
                    c == '.' || c == 'e' || c == 'E';
    if (!ok) {
      return InvalidArgumentError("'" + std::string(text) +
                                  "' is not a finite number");
    }
  }
  double value = 0;
  const char* begin = text.data();
  if (text.front() == '+') ++begin;
  const auto [ptr, ec] =
      std::from_chars(begin, text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() ||
      !std::isfinite(value)) {
    return InvalidArgumentError("'" + std::string(text) +
                                "' is not a finite number");
  }
  return value;
}

}  // namespace rfs::ingest::internal
