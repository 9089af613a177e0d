#include "server/http/errors.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <mutex>
#include <random>
#include <vector>

#include "core/text.h"

namespace rfs::server::http {

ApiError ApiErrorFromStatus(const Status& status) {
  ApiError e;
  e.message = status.message();
  if (!status.context().empty()) e.details["context"] = status.context();
  switch (status.code()) {
    case StatusCode::kOk:
      e.status = 500;
      e.code = code::kInternal;
      e.message = "an error response was made from an ok status";
      break;
    case StatusCode::kInvalidArgument:
    case StatusCode::kDataLoss:
      e.status = 400;
      e.code = code::kInvalidArgument;
      break;
    case StatusCode::kNotFound:
      e.status = 404;
      e.code = code::kNotFound;
      break;
    case StatusCode::kAlreadyExists:
    case StatusCode::kCancelled:
      e.status = 409;
      e.code = code::kConflict;
      break;
    case StatusCode::kFailedPrecondition:
      if (status.message().starts_with("database is busy")) {
        e.status = 503;
        e.code = code::kUnavailable;
      } else {
        e.status = 409;
        e.code = code::kConflict;
      }
      break;
    case StatusCode::kResourceExhausted:
      e.status = 413;
      e.code = code::kPayloadTooLarge;
      break;
    case StatusCode::kUnimplemented:
      e.status = 501;
      e.code = code::kNotImplemented;
      break;
    case StatusCode::kIoError:
    case StatusCode::kInternal:
      e.status = 500;
      e.code = code::kInternal;
      break;
  }
  return e;
}

namespace {

std::mutex g_redact_mu;
std::vector<std::string> g_redacted;

std::string Redact(std::string text) {
  std::lock_guard lock(g_redact_mu);
  for (const std::string& folder : g_redacted) {
    for (size_t at = text.find(folder); at != std::string::npos;
         at = text.find(folder, at)) {
      text.replace(at, folder.size(), "<server>");
    }
  }
  return text;
}

nlohmann::json RedactJson(const nlohmann::json& j) {
  if (j.is_string()) return Redact(j.get<std::string>());
  if (!j.is_structured()) return j;
  nlohmann::json out = j;
  for (auto& v : out) v = RedactJson(v);
  return out;
}

std::string Dump(const nlohmann::json& body) {
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// What an answer says of an error: 500s become generic (the detail is
// logged), everything is scrubbed of the server's folders.
ApiError Answerable(const ApiError& error, std::string_view request_id) {
  ApiError out = error;
  if (error.status == 500) {
    spdlog::error("request {}: {}: {} {}",
                  request_id,
                  error.code,
                  EscapeBytes(error.message),
                  Dump(error.details));
    out.message =
        "internal error; the server log has the details under "
        "request id " +
        std::string(request_id);
    out.details = nlohmann::json::object();
    return out;
  }
  out.message = Redact(std::move(out.message));
  // Error details are shallow (a field, a context path, a limit): redacting
  // them costs nothing on the success path.
  out.details = RedactJson(out.details);
  return out;
}

nlohmann::json ErrorJson(const ApiError& e, std::string_view request_id) {
  return {{"error",
           {{"code", e.code},
            {"message", e.message},
            {"details", e.details},
            {"request_id", request_id}}}};
}

std::string RetryAfter(const ApiError& e) {
  if (e.details.is_object() && e.details.contains("retry_after_s") &&
      e.details["retry_after_s"].is_number_integer()) {
    return std::to_string(e.details["retry_after_s"].get<int64_t>());
  }
  return "1";
}

}  // namespace

void WriteJson(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(Dump(body), "application/json");
}

void WriteError(httplib::Response& res,
                const ApiError& error,
                std::string_view request_id) {
  const ApiError e = Answerable(error, request_id);
  if (e.status == 503 || e.status == 429) {
    res.headers.erase("Retry-After");
    res.set_header("Retry-After", RetryAfter(e));
  }
  WriteJson(res, e.status, ErrorJson(e, request_id));
}

std::string ErrorBodyText(const ApiError& error, std::string_view request_id) {
  return Dump(ErrorJson(Answerable(error, request_id), request_id));
}

std::string FormatErrorResponse(const ApiError& error,
                                std::string_view request_id) {
  const std::string body = ErrorBodyText(error, request_id);
  std::string out = "HTTP/1.1 " + std::to_string(error.status) + " " +
                    std::string(StatusReason(error.status)) + "\r\n";
  out += "Content-Type: application/json\r\n";
  out += "Content-Length: " + std::to_string(body.size()) + "\r\n";
  out += "X-Request-Id: " + std::string(request_id) + "\r\n";
  if (error.status == 503 || error.status == 429) {
    out += "Retry-After: " + RetryAfter(error) + "\r\n";
  }
  out += "Connection: close\r\n\r\n";
  out += body;
  return out;
}

void RedactInAnswers(const std::string& folder) {
  if (folder.size() < 2) return;  // Never "/" or "".
  std::string f = folder;
  while (f.size() > 1 && f.back() == '/') f.pop_back();
  std::lock_guard lock(g_redact_mu);
  if (std::find(g_redacted.begin(), g_redacted.end(), f) == g_redacted.end()) {
    g_redacted.push_back(f);
    // Longest first, so that a folder inside another is replaced whole.
    std::sort(g_redacted.begin(), g_redacted.end(), [](auto& a, auto& b) {
      return a.size() > b.size();
    });
  }
}

std::string NewRequestId() {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  static constexpr char kHex[] = "0123456789abcdef";
  uint64_t v = rng();
  std::string id(16, '0');
  for (int i = 15; i >= 0; --i, v >>= 4) id[i] = kHex[v & 15];
  return id;
}

std::string_view StatusReason(int status) {
  switch (status) {
    case 100:
      return "Continue";
    case 200:
      return "OK";
    case 201:
      return "Created";
    case 204:
      return "No Content";
    case 206:
      return "Partial Content";
    case 400:
      return "Bad Request";
    case 401:
      return "Unauthorized";
    case 403:
      return "Forbidden";
    case 404:
      return "Not Found";
    case 405:
      return "Method Not Allowed";
    case 408:
      return "Request Timeout";
    case 409:
      return "Conflict";
    case 410:
      return "Gone";
    case 411:
      return "Length Required";
    case 412:
      return "Precondition Failed";
    case 413:
      return "Content Too Large";
    case 414:
      return "URI Too Long";
    case 415:
      return "Unsupported Media Type";
    case 416:
      return "Range Not Satisfiable";
    case 417:
      return "Expectation Failed";
    case 422:
      return "Unprocessable Content";
    case 423:
      return "Locked";
    case 429:
      return "Too Many Requests";
    case 431:
      return "Request Header Fields Too Large";
    case 500:
      return "Internal Server Error";
    case 501:
      return "Not Implemented";
    case 503:
      return "Service Unavailable";
    case 505:
      return "HTTP Version Not Supported";
    default:
      return "Error";
  }
}

std::string FormatSeconds(double seconds) {
  char text[32];
  std::snprintf(text, sizeof(text), "%g s", seconds);
  return text;
}

}  // namespace rfs::server::http
