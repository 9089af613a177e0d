#include "server/http/errors.h"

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

void WriteJson(httplib::Response& res, int status, const nlohmann::json& body) {
  res.status = status;
  res.set_content(body.dump(), "application/json");
}

void WriteError(httplib::Response& res,
                const ApiError& error,
                std::string_view request_id) {
  nlohmann::json body = {{"error",
                          {{"code", error.code},
                           {"message", error.message},
                           {"details", error.details},
                           {"request_id", request_id}}}};
  if (error.status == 503) res.set_header("Retry-After", "1");
  WriteJson(res, error.status, body);
}

}  // namespace rfs::server::http
