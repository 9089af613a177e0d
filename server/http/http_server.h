#ifndef RFS_SERVER_HTTP_HTTP_SERVER_H_
#define RFS_SERVER_HTTP_HTTP_SERVER_H_

#include <spdlog/logger.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "server/auth/auth.h"
#include "server/http/connection.h"
#include "server/http/errors.h"
#include "server/http/front.h"
#include "server/http/httplib_include.h"
#include "server/http/metrics.h"

namespace rfs::server::http {

struct HttpOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0 binds any free port; Bind() returns it.
  // Both or neither: with them the server speaks only HTTPS.
  std::string tls_cert_file;
  std::string tls_key_file;
  // Threads that wait for connections and serve them. A connection holds
  // one only while one of its requests is served: idle connections, TLS
  // handshakes and request heads still arriving hold none.
  int workers = 64;
  int max_connections = 4096;
  // More from one client address are answered 429 and closed.
  int max_connections_per_address = 256;
  // Deadlines (whole head, body and write rates, keep-alive) and head
  // limits (size, header count, target length): connection.h.
  ConnectionOptions connection;
  int keep_alive_max_requests = 1000;
  // Bodies read into memory (JSON requests); larger ones get 413.
  uint64_t max_body_bytes = 1 << 20;
  // Bodies of streaming routes (upload chunks), checked by their handlers.
  uint64_t max_stream_bytes = 64ull << 20;
  // JSON bodies nested deeper are refused (400) before they are parsed.
  int max_json_depth = 64;
  // Unknown bearer tokens a client address may present at once, and how
  // many more a second after that; past it such requests get 429 without a
  // lookup, while tokens that authenticated recently still pass.
  int auth_failure_burst = 20;
  double auth_failure_refill_per_s = 0.5;
  // Load balancers whose X-Forwarded-For is believed: for a request from
  // one of these addresses, the client is the last address that header
  // names (for the token rate limit and the access log).
  std::vector<std::string> trusted_proxies;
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
  // For `handler` routes: a non-empty body must be application/json (415
  // otherwise), UTF-8 and nested at most HttpOptions::max_json_depth deep
  // (400 otherwise), checked before the handler runs.
  bool json_body = true;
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

// The HTTP front of the server: a connection front of its own (worker
// threads sharing one epoll set, whole-head and body-rate deadlines, limits
// per client address, TLS; front.h) serves each whole request head through
// cpp-httplib's parser and router. On every route: path
// templates, bearer-token auth and scopes (with failed tokens rate-limited
// per address), request ids (X-Request-Id, taken from the request when
// well-formed, generated otherwise), byte ranges (ranges.h), JSON error
// bodies for everything that goes wrong (also the library's own 404/405/413
// and the front's 4xx), an access log line per request (JSON, through
// spdlog) and request metrics. Add routes, then Bind, then Start; Stop from
// any thread.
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
  // Serves on threads of its own until Stop.
  void Start();
  // Stops accepting connections, closes idle ones and waits up to `grace`
  // for the requests in flight. True when every request was done in time;
  // when false, threads still run and the server must not be destroyed (the
  // process exits instead).
  bool Stop(std::chrono::milliseconds grace);

  // After Bind: serves `bytes` as one connection from `remote_ip` would be,
  // in this thread and without a socket, and returns the bytes it would have
  // been sent (ConnectionFront::ServeBuffered).
  std::string ServeBuffered(std::string bytes,
                            const std::string& remote_ip = "127.0.0.1");

  bool tls() const { return !options_.tls_cert_file.empty(); }
  const HttpOptions& options() const { return options_; }
  int open_connections() const;

 private:
  struct Entry;
  class Router;
  class AuthThrottle;
  void Install();
  bool Serve(Connection& c, RequestHead& head, size_t head_bytes);
  void Dispatch(const Entry& entry,
                const httplib::Request& req,
                httplib::Response& res,
                const httplib::ContentReader* content);
  // The principal of the request's bearer token, or nullopt after writing
  // the refusal (401, 403, 429 or a storage error).
  std::optional<auth::Principal> Authorize(const Entry& entry,
                                           const httplib::Request& req,
                                           httplib::Response& res);
  // Reads a handler route's body into `ex.body` and checks it; false after
  // writing the refusal.
  bool ReadBody(const Entry& entry,
                Exchange& ex,
                const httplib::ContentReader* content);
  void FillLibraryError(const httplib::Request& req, httplib::Response& res);
  // The client's address: the peer's, or a trusted proxy's X-Forwarded-For.
  std::string ClientAddress(const httplib::Request& req) const;
  // One access log line and the request metrics.
  struct LogLine {
    std::string remote;
    std::string method;
    std::string path;  // Escaped (no bytes that are not UTF-8).
    std::string route;
    int status = 0;
    double seconds = 0;
    uint64_t bytes_in = 0;
    uint64_t bytes_out = 0;
    std::string request_id;
    std::string token_name;
  };
  void LogRequest(const LogLine& l);

  const HttpOptions options_;
  Authenticator authenticate_;
  Metrics& metrics_;
  std::shared_ptr<spdlog::logger> access_log_;
  std::vector<std::unique_ptr<Entry>> entries_;
  std::unique_ptr<Router> router_;
  std::unique_ptr<AuthThrottle> throttle_;
  std::unique_ptr<TlsContext> tls_context_;
  std::unique_ptr<ConnectionFront> front_;
  std::atomic<bool> stopping_{false};
  bool started_ = false;
  bool detached_ = false;
};

// Reads and drops a streaming body of up to `max_bytes` (so that a refused
// request leaves the connection usable); larger bodies are left unread and
// the connection is marked for closing (the front then half-closes it and
// drains a little, so that the answer still reaches the client).
void DiscardBody(const httplib::Request& req,
                 httplib::Response& res,
                 const httplib::ContentReader& content,
                 uint64_t max_bytes);

// The request's Content-Length, or nullopt when absent or malformed.
std::optional<uint64_t> ContentLength(const httplib::Request& req);

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_HTTP_SERVER_H_
