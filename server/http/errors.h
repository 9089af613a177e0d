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
inline constexpr std::string_view kConflict = "conflict";               // 409
inline constexpr std::string_view kOffsetMismatch = "offset_mismatch";  // 409
inline constexpr std::string_view kUploadExpired = "upload_expired";    // 410
inline constexpr std::string_view kUploadFailed = "upload_failed";      // 410
inline constexpr std::string_view kTusVersion =
    "unsupported_tus_version";  // 412
inline constexpr std::string_view kPayloadTooLarge =
    "payload_too_large";  // 413
inline constexpr std::string_view kUnsupportedMediaType =
    "unsupported_media_type";                                           // 415
inline constexpr std::string_view kUnknownVariant = "unknown_variant";  // 422
inline constexpr std::string_view kUploadLocked = "upload_locked";      // 423
inline constexpr std::string_view kChecksumMismatch =
    "checksum_mismatch";                                                // 460
inline constexpr std::string_view kInternal = "internal";               // 500
inline constexpr std::string_view kNotImplemented = "not_implemented";  // 501
inline constexpr std::string_view kUnavailable = "unavailable";         // 503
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
// A 503 also gets "Retry-After: 1".
void WriteError(httplib::Response& res,
                const ApiError& error,
                std::string_view request_id);

// Writes `body` as application/json with `status`.
void WriteJson(httplib::Response& res, int status, const nlohmann::json& body);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_ERRORS_H_
