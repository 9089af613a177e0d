// SQLSTATE to Status, and SQLite-style parameters to PostgreSQL's: the parts
// of the PostgreSQL backend that need no server (storage/postgres_database.cc).
#include "storage/internal/postgres_error.h"

#include <cctype>
#include <charconv>

#include "storage/internal/database_impl.h"

namespace rfs::storage::internal {

StatusCode StatusCodeForSqlState(std::string_view s) {
  if (s.size() != 5) return StatusCode::kInternal;
  const std::string_view cls = s.substr(0, 2);
  if (s == "23505") return StatusCode::kAlreadyExists;
  if (s == "23502" || s == "23514" || cls == "22")
    return StatusCode::kInvalidArgument;
  if (cls == "23" || cls == "40" || cls == "25" || cls == "55")
    return StatusCode::kFailedPrecondition;
  if (s == "57014") return StatusCode::kCancelled;
  if (cls == "08" || cls == "58" || s.starts_with("57P"))
    return StatusCode::kIoError;
  if (cls == "53" || cls == "54") return StatusCode::kResourceExhausted;
  if (s == "XX001" || s == "XX002") return StatusCode::kDataLoss;
  return StatusCode::kInternal;
}

bool IsBusySqlState(std::string_view s) {
  return s == "40001" || s == "40P01" || s == "55P03";
}

Status PostgresStatus(std::string_view sqlstate,
                      std::string_view message,
                      std::string_view detail,
                      std::string_view sql,
                      bool connection_lost) {
  const StatusCode code =
      connection_lost ? StatusCode::kIoError : StatusCodeForSqlState(sqlstate);
  std::string text = IsBusySqlState(sqlstate) ? "database is busy: " : "";
  // libpq's messages end with a newline and may span lines.
  while (!message.empty() && std::isspace(message.back()))
    message.remove_suffix(1);
  text += message.empty() ? std::string_view("unknown error") : message;
  if (!detail.empty()) text += " (" + std::string(detail) + ")";
  text += " [SQLSTATE ";
  text += sqlstate.empty() ? std::string_view("none") : sqlstate;
  text += "]";
  if (!sql.empty()) text += " in: " + TruncatedSql(sql);
  return Status(code, std::move(text));
}

namespace {

// The index just past the quoted run that starts at `i` (quote `q`; a
// doubled quote is part of the run), or sql.size() when unterminated.
size_t SkipQuoted(std::string_view sql, size_t i, char q) {
  for (++i; i < sql.size(); ++i) {
    if (sql[i] != q) continue;
    if (i + 1 < sql.size() && sql[i + 1] == q) {
      ++i;
      continue;
    }
    return i + 1;
  }
  return sql.size();
}

// The index just past the comment at `i`, or `i` when none starts there.
size_t SkipComment(std::string_view sql, size_t i) {
  if (sql.substr(i, 2) == "--") {
    const size_t end = sql.find('\n', i);
    return end == std::string_view::npos ? sql.size() : end;
  }
  if (sql.substr(i, 2) == "/*") {
    const size_t end = sql.find("*/", i + 2);
    return end == std::string_view::npos ? sql.size() : end + 2;
  }
  return i;
}

bool OnlyBlanks(std::string_view rest) {
  for (char c : rest) {
    if (!std::isspace(static_cast<unsigned char>(c)) && c != ';') return false;
  }
  return true;
}

}  // namespace

StatusOr<std::string> ToPostgresParameters(std::string_view sql,
                                           int* parameters) {
  std::string out;
  out.reserve(sql.size() + 16);
  int highest = 0;
  for (size_t i = 0; i < sql.size();) {
    const char c = sql[i];
    size_t next = SkipComment(sql, i);
    if (next == i && (c == '\'' || c == '"')) next = SkipQuoted(sql, i, c);
    if (next != i) {
      out.append(sql.substr(i, next - i));
      i = next;
      continue;
    }
    if (c == ';') {
      if (!OnlyBlanks(sql.substr(i))) {
        return InternalError("Prepare takes one statement; trailing SQL in: " +
                             TruncatedSql(sql));
      }
      break;
    }
    if (c != '?') {
      out += c;
      ++i;
      continue;
    }
    // ?NNN names its parameter; a bare ? is one more than the highest yet,
    // as SQLite numbers them.
    int number = highest + 1;
    size_t end = i + 1;
    while (end < sql.size() &&
           std::isdigit(static_cast<unsigned char>(sql[end])))
      ++end;
    if (end > i + 1) {
      std::from_chars(sql.data() + i + 1, sql.data() + end, number);
      if (number < 1) {
        return InternalError("parameter ?" + std::to_string(number) +
                             " is not 1 or more in: " + TruncatedSql(sql));
      }
    }
    highest = std::max(highest, number);
    out += "$" + std::to_string(number);
    i = end;
  }
  if (OnlyBlanks(out))
    return InternalError("no SQL statement to prepare in: '" +
                         std::string(sql) + "'");
  *parameters = highest;
  return out;
}

}  // namespace rfs::storage::internal
