#ifndef RFS_SERVER_HTTP_REQUEST_HEAD_H_
#define RFS_SERVER_HTTP_REQUEST_HEAD_H_

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace rfs::server::http {

// Bounds on what a request head may be before any of it reaches a handler.
struct HeadLimits {
  // The request line and every header line with their CRLFs; a longer head
  // is answered 431 as soon as that many bytes arrived without its end.
  size_t max_head_bytes = 16 << 10;
  size_t max_headers = 100;           // More: 431.
  size_t max_line_bytes = 8 << 10;    // A longer header line: 431.
  size_t max_target_bytes = 8 << 10;  // A longer request-target: 414.
};

// How the request's body is delimited (RFC 9112 section 6.3).
enum class BodyFraming { kNone, kLength, kChunked };

// A head that passed every check, with what the router is to read.
struct RequestHead {
  std::string method;
  std::string target;  // As sent, still percent-encoded.
  bool http10 = false;
  BodyFraming framing = BodyFraming::kNone;
  uint64_t content_length = 0;  // With kLength.
  bool expect_continue = false;
  // "Connection: close", or HTTP/1.0 without "Connection: keep-alive".
  bool close = false;
  // Range and If-Range, taken out of `forwarded`: ranges are answered by
  // the server's own code (ranges.h), not by the HTTP library.
  std::optional<std::string> range;
  std::optional<std::string> if_range;
  // The head as the router reads it: the same lines without Range, then the
  // blank line.
  std::string forwarded;
};

// Why a head is refused: the status and the error body's code and message
// (offending bytes escaped).
struct HeadError {
  int status = 400;
  std::string code;
  std::string message;
};

struct ParsedHead {
  std::optional<HeadError> error;  // Set when refused.
  RequestHead head;
};

// Length of the head at the start of `buffer` (request line, header lines
// and the empty line that ends them, "\r\n\r\n" or a bare "\n\n"), or 0 when
// the empty line has not arrived. `scanned` is how far an earlier call got
// (0 at first); the search resumes a few bytes before it.
size_t FindHeadEnd(std::string_view buffer, size_t scanned = 0);

// Checks a complete head as RFC 9112 and RFC 9110 say: the request line
// (a method we serve, an origin-form target of visible ASCII whose
// percent-decoded path and query are UTF-8, HTTP/1.0 or 1.1), CRLF line
// ends, header names that are tokens and values without control characters
// and in UTF-8, no obsolete line folding, one Host for HTTP/1.1, the body's
// framing (one well-formed Content-Length or "Transfer-Encoding: chunked",
// never both; 411 for POST, PUT and PATCH with neither) and Expect.
ParsedHead ParseRequestHead(std::string_view head, const HeadLimits& limits);

// Percent-decodes `text` ('+' stays '+'); malformed escapes are kept as
// they are, as the router does.
std::string PercentDecode(std::string_view text);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_REQUEST_HEAD_H_
