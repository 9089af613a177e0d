#ifndef RFS_SERVER_HTTP_ERRORS_H_
#define RFS_SERVER_HTTP_ERRORS_H_

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "core/status.h"
#include "server/http/httplib_include.h"

namespace rfs::server::http {

// The error codes of the API (docs/api.md, "Errors"): each response that is
// not 2xx carries {"error": {"code", "message", "details", "request_id"}}
// with one of these codes and the status given here.
namespace code {
inline constexpr std::string_view kInvalidArgument = "invalid_argument";  // 400
inline constexpr std::string_view kUnauthorized = "unauthorized";         // 401
inline constexpr std::string_view kForbidden = "forbidden";               // 403
inline constexpr std::string_view kNotFound = "not_found";                // 404
inline constexpr std::string_view kMethodNotAllowed =
    "method_not_allowed";                                               // 405
inline constexpr std::string_view kRequestTimeout = "request_timeout";  // 408
inline constexpr std::string_view kConflict = "conflict";               // 409
inline constexpr std::string_view kOffsetMismatch = "offset_mismatch";  // 409
inline constexpr std::string_view kUploadExpired = "upload_expired";    // 410
inline constexpr std::string_view kUploadFailed = "upload_failed";      // 410
inline constexpr std::string_view kLengthRequired = "length_required";  // 411
inline constexpr std::string_view kTusVersion =
    "unsupported_tus_version";  // 412
inline constexpr std::string_view kPayloadTooLarge =
    "payload_too_large";                                         // 413
inline constexpr std::string_view kUriTooLong = "uri_too_long";  // 414
inline constexpr std::string_view kUnsupportedMediaType =
    "unsupported_media_type";  // 415
inline constexpr std::string_view kRangeNotSatisfiable =
    "range_not_satisfiable";  // 416
inline constexpr std::string_view kExpectationFailed =
    "expectation_failed";                                               // 417
inline constexpr std::string_view kUnknownVariant = "unknown_variant";  // 422
inline constexpr std::string_view kUploadLocked = "upload_locked";      // 423
inline constexpr std::string_view kTooManyRequests =
    "too_many_requests";  // 429
inline constexpr std::string_view kHeadersTooLarge =
    "request_header_fields_too_large";  // 431
inline constexpr std::string_view kChecksumMismatch =
    "checksum_mismatch";                                                // 460
inline constexpr std::string_view kInternal = "internal";               // 500
inline constexpr std::string_view kNotImplemented = "not_implemented";  // 501
inline constexpr std::string_view kUnavailable = "unavailable";         // 503
inline constexpr std::string_view kHttpVersion =
    "http_version_not_supported";  // 505
}  // namespace code

// An error response before it is written.
struct ApiError {
  int status = 500;
  std::string code{code::kInternal};
  std::string message;
  nlohmann::json details = nlohmann::json::object();
};

// The response for a Status from the layers below: kInvalidArgument 400,
// kNotFound 404, kAlreadyExists 409 conflict, kFailedPrecondition 503
// unavailable when the database is busy (a transient state) and 409
// otherwise, kResourceExhausted 413, kUnimplemented 501, kCancelled 409,
// anything else 500 internal. The Status's context goes into details.
ApiError ApiErrorFromStatus(const Status& status);

// Writes the JSON error body and status; `request_id` goes into the body.
// A 503 or 429 also gets "Retry-After" (details.retry_after_s, or 1). A 500
// is answered with a generic message naming the request id, while its
// message and details go to the server log: answers never carry exception
// texts, file paths or library names. Every message is scrubbed of the
// folders registered with RedactInAnswers.
void WriteError(httplib::Response& res,
                const ApiError& error,
                std::string_view request_id);

// The error body as text: {"error": {"code", "message", "details",
// "request_id"}} (after the same 500 and path rules as WriteError).
std::string ErrorBodyText(const ApiError& error, std::string_view request_id);

// A whole HTTP/1.1 response carrying an error, with "Connection: close", for
// answers written before any handler runs.
std::string FormatErrorResponse(const ApiError& error,
                                std::string_view request_id);

// Writes `body` as application/json with `status`. Text that is not UTF-8
// (stored before it was checked at entry) is written with U+FFFD in place of
// the bad bytes, so one such row cannot fail a whole listing.
void WriteJson(httplib::Response& res, int status, const nlohmann::json& body);

// Registers a folder of the server's (the data directory, the web viewer's
// folder) whose path must not appear in answers: messages show it as
// "<server>". Call before serving; thread-safe.
void RedactInAnswers(const std::string& folder);

// 16 random hex digits, for a request that brought no usable X-Request-Id.
std::string NewRequestId();

// The reason phrase of an HTTP status ("Not Found").
std::string_view StatusReason(int status);

// "10 s", "0.5 s": a duration in a message.
std::string FormatSeconds(double seconds);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_ERRORS_H_
