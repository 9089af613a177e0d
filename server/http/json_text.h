#ifndef RFS_SERVER_HTTP_JSON_TEXT_H_
#define RFS_SERVER_HTTP_JSON_TEXT_H_

#include <string>
#include <string_view>

namespace rfs::server::http {

// Appends `text` as a JSON string literal (quotes, backslashes and control
// characters escaped; text that is not UTF-8 is written as EscapeBytes gives
// it, so the output is always valid JSON).
// For hot paths (the access log, survey lists) that would otherwise build a
// JSON document just to print it.
void AppendJsonString(std::string& out, std::string_view text);

// Appends a double as JSON: shortest round-trip form, null for NaN or Inf.
void AppendJsonNumber(std::string& out, double value);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_JSON_TEXT_H_
