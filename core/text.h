#ifndef RFS_CORE_TEXT_H_
#define RFS_CORE_TEXT_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rfs {

// Offset of the first byte of `text` that is not part of well-formed UTF-8
// (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF), or
// std::string_view::npos when the whole text is well formed.
size_t FindInvalidUtf8(std::string_view text);

inline bool IsValidUtf8(std::string_view text) {
  return FindInvalidUtf8(text) == std::string_view::npos;
}

// `text` made safe to quote in a message or a log: well-formed UTF-8 stays
// as it is, every other byte and every ASCII control character becomes
// "\xHH". The result is always valid UTF-8.
std::string EscapeBytes(std::string_view text);

// The longest prefix of `text` of at most `max_bytes` that does not cut a
// multi-byte character in two (for well-formed input).
std::string_view TruncateUtf8(std::string_view text, size_t max_bytes);

// A non-negative decimal integer: 1 to 18 digits, nothing else (no sign, no
// blanks), so that it always fits an int64_t; nullopt for anything else.
std::optional<int64_t> ParseNonNegative(std::string_view text);

// The deepest nesting of arrays and objects in JSON text, counted without
// parsing it (brackets inside strings do not count), stopping as soon as it
// exceeds `stop_above`. Lets a caller refuse a document before a recursive
// parser or printer meets it: nlohmann::json's dump and copy recurse once a
// level and overflow the stack at about 100,000 levels.
int JsonNestingDepth(std::string_view text, int stop_above);

// Shortest text that parses back to exactly the same double (float): how
// bundles write numbers and messages quote them.
std::string FormatDouble(double value);
std::string FormatFloat(float value);

}  // namespace rfs

#endif  // RFS_CORE_TEXT_H_
