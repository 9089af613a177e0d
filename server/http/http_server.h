#ifndef RFS_SERVER_HTTP_HTTP_SERVER_H_
#define RFS_SERVER_HTTP_HTTP_SERVER_H_

#include <spdlog/logger.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "core/status.h"
#include "server/auth/auth.h"
#include "server/http/errors.h"
#include "server/http/httplib_include.h"
#include "server/http/metrics.h"

namespace rfs::server::http {

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0 binds any free port; Bind() returns it.
  // Both or neither: with them the server speaks only HTTPS.
  std::string tls_cert_file;
  std::string tls_key_file;
  // Threads serving connections. A keep-alive connection holds its thread
  // while it is open, so this bounds the concurrent connections served; more
  // wait in the accept queue.
  int workers = 64;
  double read_timeout_s = 15;   // Per socket read, also inside a body.
  double write_timeout_s = 15;  // Per socket write.
  double keep_alive_timeout_s = 5;
  int keep_alive_max_requests = 1000;
  // Bodies read into memory (JSON requests); larger ones get 413.
  uint64_t max_body_bytes = 1 << 20;
  // Bodies of streaming routes (upload chunks), checked by their handlers.
  uint64_t max_stream_bytes = 64ull << 20;
};

// One request as a handler sees it, once authenticated and authorised.
class Exchange {
 public:
  Exchange(const httplib::Request& req,
           httplib::Response& res,
           const std::string& request_id,
           const auth::Principal& principal)
      : req(req), res(res), request_id(request_id), principal(principal) {}

  // The i-th "{param}" of the route's path (from 1).
  std::string PathParam(size_t i) const;
  // Query parameter, or nullopt when absent.
  std::optional<std::string> Query(const std::string& name) const;

  void Json(int status, const nlohmann::json& body) {
    WriteJson(res, status, body);
  }
  void Error(const ApiError& error) { WriteError(res, error, request_id); }
  void Error(int status,
             std::string_view code,
             std::string message,
             nlohmann::json details = nlohmann::json::object()) {
    Error(ApiError{status, std::string(code), std::move(message), details});
  }
  void StatusError(const Status& status) { Error(ApiErrorFromStatus(status)); }

  const httplib::Request& req;
  httplib::Response& res;
  const std::string& request_id;
  const auth::Principal& principal;
  // The request body (at most HttpOptions::max_body_bytes); empty for
  // streaming routes, which read theirs.
  std::string body;
};

using Handler = std::function<void(Exchange&)>;
// For routes whose body must not be read into memory: the handler reads it
// through `content` (or not at all).
using StreamingHandler =
    std::function<void(Exchange&, const httplib::ContentReader& content)>;

struct Route {
  std::string method;  // GET, HEAD, POST, PATCH, DELETE or OPTIONS.
  std::string path;    // A template: "/api/v1/jobs/{id}".
  auth::ScopeSet scopes;
  Handler handler;             // Exactly one of the two.
  StreamingHandler streaming;  // POST, PATCH or DELETE only.
  // Served without a token (the web viewer's own files, which hold no data):
  // `scopes` is ignored and the handler sees an anonymous principal.
  bool public_access = false;
  // The path's last "{param}" takes the rest of the path, slashes included
  // ("/web/{path}" matches "/web/vendor/leaflet/leaflet.js").
  bool rest_of_path = false;
};

struct RouteInfo {
  std::string method;
  std::string path;
  std::vector<std::string> scopes;  // {"public"} for a public route.
};

// Looks a bearer token up: the principal, nullopt for an unknown or revoked
// token, or an error (the database) that becomes a 5xx.
using Authenticator = std::function<StatusOr<std::optional<auth::Principal>>(
    std::string_view token)>;

// The HTTP front of the server, over cpp-httplib: routes with path templates,
// bearer-token auth and scopes on every route, request ids (X-Request-Id,
// taken from the request when well-formed, generated otherwise), JSON error
// bodies for everything that goes wrong (also httplib's own 404/405/413), an
// access log line per request (JSON, through spdlog) and request metrics.
// Add routes, then Bind, then Start; Stop from any thread.
class HttpServer {
 public:
  // `metrics` must outlive the server; `access_log` may be null (no log).
  HttpServer(HttpOptions options,
             Authenticator authenticate,
             Metrics& metrics,
             std::shared_ptr<spdlog::logger> access_log);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  void Add(Route route);
  // Every route, in the order added.
  std::vector<RouteInfo> Routes() const;

  // Creates the socket and binds it; returns the port. kInvalidArgument when
  // the TLS files do not load, kFailedPrecondition when the address is taken.
  StatusOr<int> Bind();
  // Serves on a thread of its own until Stop.
  void Start();
  // Stops accepting connections and waits up to `grace` for the requests in
  // flight (and idle keep-alive connections, which close within the
  // keep-alive timeout). True when every connection was done in time; when
  // false, threads still run and the server must not be destroyed (the
  // process exits instead).
  bool Stop(std::chrono::milliseconds grace);

  bool tls() const { return !options_.tls_cert_file.empty(); }
  const HttpOptions& options() const { return options_; }

 private:
  struct Entry;
  void Install();
  void Dispatch(const Entry& entry,
                const httplib::Request& req,
                httplib::Response& res,
                const httplib::ContentReader* content);
  void FillLibraryError(const httplib::Request& req, httplib::Response& res);

  const HttpOptions options_;
  Authenticator authenticate_;
  Metrics& metrics_;
  std::shared_ptr<spdlog::logger> access_log_;
  std::vector<std::unique_ptr<Entry>> entries_;
  std::unique_ptr<httplib::Server> server_;
  std::thread thread_;
  std::future<void> done_;
  bool detached_ = false;
};

// Reads and drops a streaming body of up to `max_bytes` (so that a refused
// request leaves the connection usable); larger bodies are left unread and
// the connection is marked for closing.
void DiscardBody(const httplib::Request& req,
                 httplib::Response& res,
                 const httplib::ContentReader& content,
                 uint64_t max_bytes);

// The request's Content-Length, or nullopt when absent or malformed.
std::optional<uint64_t> ContentLength(const httplib::Request& req);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_HTTP_SERVER_H_
