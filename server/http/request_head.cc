#include "server/http/request_head.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <vector>

#include "core/text.h"
#include "server/http/errors.h"

namespace rfs::server::http {
namespace {

// tchar of RFC 9110 section 5.6.2.
bool IsTokenChar(char c) {
  if (std::isalnum(static_cast<unsigned char>(c))) return true;
  return std::string_view("!#$%&'*+-.^_`|~").find(c) != std::string_view::npos;
}

bool IsToken(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), IsTokenChar);
}

bool EqualsIgnoreCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() &&
         std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

std::string_view TrimOws(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t'))
    s.remove_suffix(1);
  return s;
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

HeadError Refuse(int status, std::string_view error_code, std::string message) {
  return HeadError{status, std::string(error_code), std::move(message)};
}

HeadError BadRequest(std::string message) {
  return Refuse(400, code::kInvalidArgument, std::move(message));
}

// The request-target: origin-form ("/path?query") of visible ASCII, whose
// decoded path and query are UTF-8.
std::optional<HeadError> CheckTarget(std::string_view target,
                                     const HeadLimits& limits) {
  if (target.size() > limits.max_target_bytes) {
    return Refuse(414,
                  code::kUriTooLong,
                  "the request target is longer than the " +
                      std::to_string(limits.max_target_bytes) +
                      " bytes accepted");
  }
  if (target.empty() || target.front() != '/') {
    return BadRequest("the request target '" + EscapeBytes(target) +
                      "' is not a path starting with '/'");
  }
  for (char c : target) {
    const auto u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7F) {
      return BadRequest("the request target '" + EscapeBytes(target) +
                        "' holds a byte that is not visible ASCII; "
                        "percent-encode it");
    }
  }
  for (size_t i = 0; i + 1 < target.size(); ++i) {
    if (target[i] == '%' && (target[i + 1] == 'u' || target[i + 1] == 'U')) {
      return BadRequest("the request target '" + EscapeBytes(target) +
                        "' uses a non-standard %u escape");
    }
  }
  const std::string decoded = PercentDecode(target);
  if (!IsValidUtf8(decoded)) {
    return BadRequest(
        "the request target decodes to bytes that are not "
        "UTF-8: '" +
        EscapeBytes(decoded) + "'");
  }
  return std::nullopt;
}

struct RequestLine {
  std::string_view method;
  std::string_view target;
  std::string_view version;
};

std::optional<HeadError> ParseRequestLine(std::string_view line,
                                          const HeadLimits& limits,
                                          RequestLine& out) {
  const size_t sp1 = line.find(' ');
  const size_t sp2 =
      sp1 == std::string_view::npos ? sp1 : line.find(' ', sp1 + 1);
  if (sp2 == std::string_view::npos ||
      line.find(' ', sp2 + 1) != std::string_view::npos) {
    return BadRequest("the request line '" + EscapeBytes(line) +
                      "' is not 'METHOD TARGET HTTP/1.1'");
  }
  out.method = line.substr(0, sp1);
  out.target = line.substr(sp1 + 1, sp2 - sp1 - 1);
  out.version = line.substr(sp2 + 1);
  if (!IsToken(out.method)) {
    return BadRequest("the method '" + EscapeBytes(out.method) +
                      "' is not a token");
  }
  if (out.version != "HTTP/1.1" && out.version != "HTTP/1.0") {
    if (out.version.size() == 8 && out.version.starts_with("HTTP/") &&
        std::isdigit(static_cast<unsigned char>(out.version[5])) &&
        out.version[6] == '.' &&
        std::isdigit(static_cast<unsigned char>(out.version[7]))) {
      return Refuse(505,
                    code::kHttpVersion,
                    "HTTP version " + std::string(out.version.substr(5)) +
                        " is not supported; use HTTP/1.1");
    }
    return BadRequest("'" + EscapeBytes(out.version) +
                      "' is not an HTTP version");
  }
  static constexpr std::array<std::string_view, 7> kServed = {
      "GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"};
  if (std::find(kServed.begin(), kServed.end(), out.method) == kServed.end()) {
    return Refuse(
        501,
        code::kNotImplemented,
        "the method '" + std::string(out.method) + "' is not served here");
  }
  return CheckTarget(out.target, limits);
}

// What the header lines say about framing and the connection.
struct HeaderFacts {
  int hosts = 0;
  std::optional<uint64_t> content_length;
  std::optional<std::string_view> transfer_encoding;
  std::optional<std::string_view> expect;
  std::optional<std::string> range;
  std::optional<std::string> if_range;
  bool connection_close = false;
  bool connection_keep_alive = false;
};

void NoteConnection(std::string_view value, HeaderFacts& facts) {
  size_t pos = 0;
  while (pos <= value.size()) {
    size_t comma = value.find(',', pos);
    if (comma == std::string_view::npos) comma = value.size();
    const std::string_view option = TrimOws(value.substr(pos, comma - pos));
    if (EqualsIgnoreCase(option, "close")) facts.connection_close = true;
    if (EqualsIgnoreCase(option, "keep-alive")) {
      facts.connection_keep_alive = true;
    }
    pos = comma + 1;
  }
}

// One header line (without its CRLF). `forward` is cleared for lines the
// router must not see.
std::optional<HeadError> ParseHeaderLine(std::string_view line,
                                         HeaderFacts& facts,
                                         bool& forward) {
  forward = true;
  if (line.front() == ' ' || line.front() == '\t') {
    return BadRequest("obsolete line folding in the header line '" +
                      EscapeBytes(line) + "'");
  }
  const size_t colon = line.find(':');
  if (colon == std::string_view::npos) {
    return BadRequest("the header line '" + EscapeBytes(line) + "' has no ':'");
  }
  const std::string_view name = line.substr(0, colon);
  if (!IsToken(name)) {
    return BadRequest("the header name '" + EscapeBytes(name) +
                      "' is not a token (no spaces before ':')");
  }
  const std::string_view value = TrimOws(line.substr(colon + 1));
  for (char c : value) {
    const auto u = static_cast<unsigned char>(c);
    if ((u < 0x20 && c != '\t') || u == 0x7F) {
      return BadRequest("the value of header " + std::string(name) +
                        " holds a control character: '" + EscapeBytes(value) +
                        "'");
    }
  }
  if (!IsValidUtf8(value)) {
    return BadRequest("the value of header " + std::string(name) +
                      " is not UTF-8: '" + EscapeBytes(value) + "'");
  }
  if (EqualsIgnoreCase(name, "Host")) {
    ++facts.hosts;
  } else if (EqualsIgnoreCase(name, "Content-Length")) {
    // 1*DIGIT, at most 18 digits: what fits an int64 with room.
    const std::optional<int64_t> n = ParseNonNegative(value);
    if (!n) {
      return BadRequest("Content-Length '" + EscapeBytes(value) +
                        "' is not a length in bytes (1 to 18 digits)");
    }
    const auto length = static_cast<uint64_t>(*n);
    if (facts.content_length && *facts.content_length != length) {
      return BadRequest("two different Content-Length headers");
    }
    facts.content_length = length;
  } else if (EqualsIgnoreCase(name, "Transfer-Encoding")) {
    if (facts.transfer_encoding) {
      return BadRequest("more than one Transfer-Encoding header");
    }
    facts.transfer_encoding = value;
  } else if (EqualsIgnoreCase(name, "Expect")) {
    facts.expect = value;
  } else if (EqualsIgnoreCase(name, "Connection")) {
    NoteConnection(value, facts);
  } else if (EqualsIgnoreCase(name, "Range")) {
    if (facts.range) return BadRequest("more than one Range header");
    facts.range = std::string(value);
    forward = false;
  } else if (EqualsIgnoreCase(name, "If-Range")) {
    facts.if_range = std::string(value);
    forward = false;
  }
  return std::nullopt;
}

// The body's framing from the header facts (RFC 9112 section 6).
std::optional<HeadError> DecideFraming(const HeaderFacts& facts,
                                       RequestHead& head) {
  if (facts.transfer_encoding) {
    if (facts.content_length) {
      return BadRequest(
          "both Content-Length and Transfer-Encoding; send one of them");
    }
    if (head.http10) {
      return BadRequest("Transfer-Encoding in an HTTP/1.0 request");
    }
    if (!EqualsIgnoreCase(*facts.transfer_encoding, "chunked")) {
      return Refuse(501,
                    code::kNotImplemented,
                    "Transfer-Encoding '" +
                        std::string(*facts.transfer_encoding) +
                        "' is not supported; only 'chunked' is");
    }
    head.framing = BodyFraming::kChunked;
  } else if (facts.content_length) {
    head.content_length = *facts.content_length;
    head.framing =
        head.content_length > 0 ? BodyFraming::kLength : BodyFraming::kNone;
  } else if (head.method == "POST" || head.method == "PUT" ||
             head.method == "PATCH") {
    return Refuse(411,
                  code::kLengthRequired,
                  head.method +
                      " needs a Content-Length header (0 for no body) or "
                      "Transfer-Encoding: chunked");
  }
  if (facts.expect) {
    if (!EqualsIgnoreCase(*facts.expect, "100-continue")) {
      return Refuse(417,
                    code::kExpectationFailed,
                    "Expect '" + EscapeBytes(*facts.expect) +
                        "' is not supported; only '100-continue' is");
    }
    head.expect_continue = head.framing != BodyFraming::kNone;
  }
  return std::nullopt;
}

}  // namespace

std::string PercentDecode(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (size_t i = 0; i < text.size(); ++i) {
    if (text[i] == '%' && i + 2 < text.size()) {
      const int hi = HexValue(text[i + 1]);
      const int lo = HexValue(text[i + 2]);
      if (hi >= 0 && lo >= 0) {
        out += static_cast<char>(hi * 16 + lo);
        i += 2;
        continue;
      }
    }
    out += text[i];
  }
  return out;
}

size_t FindHeadEnd(std::string_view buffer, size_t scanned) {
  size_t from = scanned > 3 ? scanned - 3 : 0;
  while (true) {
    const size_t nl = buffer.find('\n', from);
    if (nl == std::string_view::npos) return 0;
    if (nl + 1 < buffer.size() && buffer[nl + 1] == '\n') return nl + 2;
    if (nl + 2 < buffer.size() && buffer[nl + 1] == '\r' &&
        buffer[nl + 2] == '\n') {
      return nl + 3;
    }
    from = nl + 1;
  }
}

ParsedHead ParseRequestHead(std::string_view head, const HeadLimits& limits) {
  ParsedHead out;
  RequestHead& h = out.head;
  std::vector<std::string_view> lines;
  size_t pos = 0;
  while (pos < head.size()) {
    const size_t nl = head.find('\n', pos);
    if (nl == std::string_view::npos) {
      out.error = BadRequest("the request head does not end in a blank line");
      return out;
    }
    if (nl == pos || head[nl - 1] != '\r') {
      if (nl == pos && lines.empty()) {
        out.error = BadRequest("the request starts with an empty line");
      } else {
        out.error = BadRequest("header lines must end in CRLF, not a bare LF");
      }
      return out;
    }
    const std::string_view line = head.substr(pos, nl - 1 - pos);
    pos = nl + 1;
    if (line.empty()) break;
    lines.push_back(line);
  }
  if (lines.empty()) {
    out.error = BadRequest("the request has no request line");
    return out;
  }
  if (lines.size() - 1 > limits.max_headers) {
    out.error = Refuse(
        431,
        code::kHeadersTooLarge,
        "more than " + std::to_string(limits.max_headers) + " header lines");
    return out;
  }
  RequestLine rl;
  if (auto e = ParseRequestLine(lines[0], limits, rl)) {
    out.error = std::move(e);
    return out;
  }
  h.method = std::string(rl.method);
  h.target = std::string(rl.target);
  h.http10 = rl.version == "HTTP/1.0";
  HeaderFacts facts;
  std::vector<bool> forward(lines.size(), true);
  for (size_t i = 1; i < lines.size(); ++i) {
    if (lines[i].size() > limits.max_line_bytes) {
      out.error =
          Refuse(431,
                 code::kHeadersTooLarge,
                 "a header line is longer than the " +
                     std::to_string(limits.max_line_bytes) + " bytes accepted");
      return out;
    }
    bool keep = true;
    if (auto e = ParseHeaderLine(lines[i], facts, keep)) {
      out.error = std::move(e);
      return out;
    }
    forward[i] = keep;
  }
  h.forwarded.reserve(head.size());
  for (size_t i = 0; i < lines.size(); ++i) {
    // A partial answer is a range of the identity encoding: the library must
    // not compress the parts it is handed.
    if (!forward[i] ||
        (facts.range && i > 0 &&
         EqualsIgnoreCase(lines[i].substr(0, 16), "accept-encoding:"))) {
      continue;
    }
    h.forwarded.append(lines[i]).append("\r\n");
  }
  h.forwarded.append("\r\n");
  if (!h.http10 && facts.hosts != 1) {
    out.error =
        BadRequest(facts.hosts == 0 ? "an HTTP/1.1 request needs a Host header"
                                    : "more than one Host header");
    return out;
  }
  if (auto e = DecideFraming(facts, h)) {
    out.error = std::move(e);
    return out;
  }
  h.close =
      facts.connection_close || (h.http10 && !facts.connection_keep_alive);
  h.range = std::move(facts.range);
  h.if_range = std::move(facts.if_range);
  return out;
}

}  // namespace rfs::server::http
