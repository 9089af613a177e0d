#include "storage/sql_dialect.h"

#include <cctype>

namespace rfs::storage {
namespace {

bool IsWordChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
}

// The end of the quoted run or comment starting at `i`, or `i` if none does.
size_t SkipVerbatim(std::string_view sql, size_t i) {
  const char c = sql[i];
  if (c == '\'' || c == '"') {
    const size_t end = sql.find(c, i + 1);
    return end == std::string_view::npos ? sql.size() : end + 1;
  }
  if (sql.substr(i, 2) == "--") {
    const size_t end = sql.find('\n', i);
    return end == std::string_view::npos ? sql.size() : end;
  }
  return i;
}

// Drops the blanks and commas that separated a table option from what came
// before it.
void TrimSeparators(std::string& out) {
  while (!out.empty() && (out.back() == ' ' || out.back() == ',')) {
    out.pop_back();
  }
}

}  // namespace

const SqlDialect& DialectOf(SqlBackend backend) {
  return backend == SqlBackend::kPostgres ? kPostgresDialect : kSqliteDialect;
}

std::string RenderDdl(std::string_view sql, const SqlDialect& dialect) {
  const bool keep_options = !dialect.table_options.empty();
  std::string out;
  out.reserve(sql.size() * 5 / 4);
  for (size_t i = 0; i < sql.size();) {
    if (const size_t end = SkipVerbatim(sql, i); end != i) {
      out.append(sql.substr(i, end - i));
      i = end;
      continue;
    }
    if (!IsWordChar(sql[i]) || (i > 0 && IsWordChar(sql[i - 1]))) {
      out += sql[i++];
      continue;
    }
    size_t end = i;
    while (end < sql.size() && IsWordChar(sql[end])) ++end;
    const std::string_view word = sql.substr(i, end - i);
    const std::string_view rest = sql.substr(i);
    if (rest.starts_with("INTEGER PRIMARY KEY") &&
        (i + 19 == sql.size() || !IsWordChar(sql[i + 19]))) {
      out += dialect.integer_primary_key;
      end = i + 19;
    } else if (!keep_options && word == "STRICT") {
      TrimSeparators(out);
    } else if (!keep_options && rest.starts_with("WITHOUT ROWID")) {
      TrimSeparators(out);
      end = i + 13;
    } else if (word == "INTEGER") {
      out += dialect.integer;
    } else if (word == "REAL") {
      out += dialect.real;
    } else if (word == "TEXT") {
      out += dialect.text;
    } else if (word == "BLOB") {
      out += dialect.blob;
    } else {
      out += word;
    }
    i = end;
  }
  return out;
}

}  // namespace rfs::storage
