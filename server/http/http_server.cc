#include "server/http/http_server.h"

#include <sys/socket.h>

#include <exception>
#include <random>
#include <regex>
#include <set>

#include "server/http/encoding.h"
#include "server/http/json_text.h"

namespace rfs::server::http {
namespace {

// Per-request bookkeeping between httplib's pre-routing hook, the route and
// the logger, which all run on the connection's thread, one request at a
// time.
struct RequestState {
  std::chrono::steady_clock::time_point start;
  std::string route = "unmatched";
  std::string token_name;
  std::string request_id;
  bool active = false;
};
thread_local RequestState t_request;

std::string NewRequestId() {
  thread_local std::mt19937_64 rng{std::random_device{}()};
  static constexpr char kHex[] = "0123456789abcdef";
  uint64_t v = rng();
  std::string id(16, '0');
  for (int i = 15; i >= 0; --i, v >>= 4) id[i] = kHex[v & 15];
  return id;
}

bool IsGoodRequestId(std::string_view id) {
  if (id.empty() || id.size() > 128) return false;
  for (char c : id) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
                    (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

// "/api/v1/jobs/{id}" -> "/api/v1/jobs/([^/]+)"; with `rest_of_path` the
// last parameter matches slashes too.
std::string TemplateToRegex(const std::string& path, bool rest_of_path) {
  std::string out;
  const size_t last_param = path.rfind('{');
  for (size_t i = 0; i < path.size(); ++i) {
    const char c = path[i];
    if (c == '{') {
      const size_t end = path.find('}', i);
      out += rest_of_path && i == last_param ? "(.+)" : "([^/]+)";
      i = end;
    } else if (std::string_view(".^$|()[]*+?\\").find(c) !=
               std::string_view::npos) {
      out += '\\';
      out += c;
    } else {
      out += c;
    }
  }
  return out;
}

// httplib's handler table a method goes to (HEAD shares GET's).
std::string LibraryMethod(const std::string& method) {
  return method == "HEAD" ? "GET" : method;
}

void SetTimeout(double seconds, const std::function<void(time_t, time_t)>& f) {
  const auto total_us = static_cast<int64_t>(seconds * 1e6);
  f(static_cast<time_t>(total_us / 1'000'000),
    static_cast<time_t>(total_us % 1'000'000));
}

// httplib listens with a backlog of 5 (a compile-time constant of the
// library): a burst of connections beyond it waits for SYN retransmissions
// (a second or more). Listening again on the bound socket raises it.
template <typename Base>
class DeepBacklog : public Base {
 public:
  using Base::Base;
  void RaiseBacklog(int backlog) {
    if (this->svr_sock_ != INVALID_SOCKET) ::listen(this->svr_sock_, backlog);
  }
};

}  // namespace

struct HttpServer::Entry {
  Route route;
  std::regex regex;
  std::string pattern;
};

std::string Exchange::PathParam(size_t i) const {
  return i < req.matches.size() ? std::string(req.matches[i]) : std::string();
}

std::optional<std::string> Exchange::Query(const std::string& name) const {
  if (!req.has_param(name)) return std::nullopt;
  return req.get_param_value(name);
}

std::optional<uint64_t> ContentLength(const httplib::Request& req) {
  if (!req.has_header("Content-Length")) return std::nullopt;
  const std::string v = req.get_header_value("Content-Length");
  if (v.empty() || v.size() > 19) return std::nullopt;
  uint64_t n = 0;
  for (char c : v) {
    if (c < '0' || c > '9') return std::nullopt;
    n = n * 10 + static_cast<uint64_t>(c - '0');
  }
  return n;
}

void DiscardBody(const httplib::Request& req,
                 httplib::Response& res,
                 const httplib::ContentReader& content,
                 uint64_t max_bytes) {
  const std::optional<uint64_t> length = ContentLength(req);
  const bool chunked =
      req.get_header_value("Transfer-Encoding").find("chunked") !=
      std::string::npos;
  if (!chunked && (!length || *length == 0)) return;  // No body.
  if (chunked || *length <= max_bytes) {
    uint64_t seen = 0;
    const bool whole = content([&](const char*, size_t n) {
      seen += n;
      return seen <= max_bytes;
    });
    if (whole) return;
  }
  // The rest of the body is still on the connection: it cannot carry
  // another request.
  res.set_header("Connection", "close");
}

HttpServer::HttpServer(HttpOptions options,
                       Authenticator authenticate,
                       Metrics& metrics,
                       std::shared_ptr<spdlog::logger> access_log)
    : options_(std::move(options)),
      authenticate_(std::move(authenticate)),
      metrics_(metrics),
      access_log_(std::move(access_log)) {}

HttpServer::~HttpServer() {
  if (thread_.joinable()) Stop(std::chrono::seconds(30));
  if (detached_) {
    // Threads may still use the server: leak it rather than destroy it under
    // them (the process is exiting).
    (void)server_.release();
  }
}

void HttpServer::Add(Route route) {
  auto entry = std::make_unique<Entry>();
  entry->pattern = TemplateToRegex(route.path, route.rest_of_path);
  entry->regex = std::regex(entry->pattern);
  entry->route = std::move(route);
  entries_.push_back(std::move(entry));
}

std::vector<RouteInfo> HttpServer::Routes() const {
  std::vector<RouteInfo> out;
  for (const auto& e : entries_) {
    out.push_back({e->route.method,
                   e->route.path,
                   e->route.public_access ? std::vector<std::string>{"public"}
                                          : e->route.scopes.Names()});
  }
  return out;
}

void HttpServer::Dispatch(const Entry& entry,
                          const httplib::Request& req,
                          httplib::Response& res,
                          const httplib::ContentReader* content) {
  t_request.route = entry.route.path;
  metrics_.RequestStarted();
  struct InFlight {
    Metrics& m;
    ~InFlight() { m.RequestFinished(); }
  } in_flight{metrics_};
  const std::string& request_id = t_request.request_id;
  auto refuse = [&](const ApiError& error) {
    if (content != nullptr) {
      DiscardBody(req, res, *content, options_.max_stream_bytes);
    }
    WriteError(res, error, request_id);
  };

  if (entry.route.public_access) {
    static const auth::Principal kAnonymous{0, "", auth::TokenScope::kLocate};
    Exchange ex(req, res, request_id, kAnonymous);
    try {
      entry.route.handler(ex);
    } catch (const std::exception& e) {
      WriteError(res,
                 {500,
                  std::string(code::kInternal),
                  std::string("unexpected exception: ") + e.what(),
                  nlohmann::json::object()},
                 request_id);
    }
    return;
  }
  const std::string header = req.get_header_value("Authorization");
  std::string_view token;
  if (header.size() > 7 && (header.compare(0, 7, "Bearer ") == 0 ||
                            header.compare(0, 7, "bearer ") == 0)) {
    token = std::string_view(header).substr(7);
  }
  if (token.empty()) {
    res.set_header("WWW-Authenticate", "Bearer realm=\"rfsurvey\"");
    refuse({401,
            std::string(code::kUnauthorized),
            header.empty() ? "this route needs an Authorization: Bearer token"
                           : "the Authorization header is not a Bearer token",
            nlohmann::json::object()});
    return;
  }
  StatusOr<std::optional<auth::Principal>> principal = authenticate_(token);
  if (!principal.ok()) {
    refuse(ApiErrorFromStatus(principal.status()));
    return;
  }
  if (!principal->has_value()) {
    res.set_header("WWW-Authenticate",
                   "Bearer realm=\"rfsurvey\", error=\"invalid_token\"");
    refuse({401,
            std::string(code::kUnauthorized),
            "the bearer token is unknown or revoked",
            nlohmann::json::object()});
    return;
  }
  const auth::Principal& who = **principal;
  t_request.token_name = who.name;
  if (!entry.route.scopes.Admits(who.scope)) {
    refuse({403,
            std::string(code::kForbidden),
            "token '" + who.name + "' has scope '" +
                std::string(storage::TokenScopeName(who.scope)) +
                "', which may not " + entry.route.method + " " +
                entry.route.path,
            {{"scope", storage::TokenScopeName(who.scope)},
             {"required", entry.route.scopes.Names()}}});
    return;
  }
  Exchange ex(req, res, request_id, who);
  if (!entry.route.streaming && content != nullptr) {
    // Read into memory up to the limit; a larger body is drained (up to the
    // stream limit, so that the 413 reaches the client) and refused.
    const uint64_t limit = options_.max_body_bytes;
    bool too_large = false;
    if (ContentLength(req).value_or(0) <= options_.max_stream_bytes ||
        req.get_header_value("Transfer-Encoding").find("chunked") !=
            std::string::npos) {
      uint64_t seen = 0;
      const bool whole = (*content)([&](const char* data, size_t n) {
        seen += n;
        if (seen > options_.max_stream_bytes) return false;
        if (seen > limit) {
          too_large = true;
          ex.body.clear();
        } else {
          ex.body.append(data, n);
        }
        return true;
      });
      if (!whole) {
        res.set_header("Connection", "close");
        too_large = too_large || seen > limit;
        if (!too_large) {
          WriteError(res,
                     {400,
                      std::string(code::kInvalidArgument),
                      "the request body ended early",
                      nlohmann::json::object()},
                     request_id);
          return;
        }
      }
    } else {
      res.set_header("Connection", "close");
      too_large = true;
    }
    if (too_large) {
      WriteError(res,
                 {413,
                  std::string(code::kPayloadTooLarge),
                  "the request body is larger than the " +
                      std::to_string(limit) + " bytes accepted",
                  {{"limit_bytes", limit}}},
                 request_id);
      return;
    }
  } else if (content == nullptr) {
    ex.body = req.body;
  }
  try {
    if (entry.route.streaming) {
      entry.route.streaming(ex, *content);
    } else {
      entry.route.handler(ex);
    }
  } catch (const std::exception& e) {
    res.headers.erase("Upload-Offset");
    WriteError(res,
               {500,
                std::string(code::kInternal),
                std::string("unexpected exception: ") + e.what(),
                nlohmann::json::object()},
               request_id);
  }
}

void HttpServer::FillLibraryError(const httplib::Request& req,
                                  httplib::Response& res) {
  if (!res.body.empty() || res.status < 400) return;
  std::string request_id = res.get_header_value("X-Request-Id");
  if (request_id.empty()) {
    request_id = NewRequestId();
    res.set_header("X-Request-Id", request_id);
  }
  if (res.status == 413) {
    WriteError(res,
               {413,
                std::string(code::kPayloadTooLarge),
                "the request body is larger than the server accepts",
                {{"limit_bytes", options_.max_stream_bytes}}},
               request_id);
    return;
  }
  std::set<std::string> allowed;
  for (const auto& e : entries_) {
    if (!req.path.empty() && std::regex_match(req.path, e->regex)) {
      allowed.insert(e->route.method);
      if (e->route.method == "GET") allowed.insert("HEAD");
    }
  }
  if (!allowed.empty() && !allowed.contains(req.method)) {
    std::string allow;
    for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    res.set_header("Allow", allow);
    WriteError(res,
               {405,
                std::string(code::kMethodNotAllowed),
                req.method + " is not allowed on " + req.path,
                {{"allowed", allowed}}},
               request_id);
    return;
  }
  if (allowed.empty() && !req.path.empty() && !req.method.empty()) {
    WriteError(res,
               {404,
                std::string(code::kNotFound),
                "no route " + req.method + " " + req.path,
                nlohmann::json::object()},
               request_id);
    return;
  }
  WriteError(res,
             {400,
              std::string(code::kInvalidArgument),
              "malformed HTTP request",
              nlohmann::json::object()},
             request_id);
}

void HttpServer::Install() {
  httplib::Server& svr = *server_;
  const int workers = std::max(1, options_.workers);
  svr.new_task_queue = [workers] { return new httplib::ThreadPool(workers); };
  svr.set_tcp_nodelay(true);
  SetTimeout(options_.read_timeout_s,
             [&](time_t s, time_t us) { svr.set_read_timeout(s, us); });
  SetTimeout(options_.write_timeout_s,
             [&](time_t s, time_t us) { svr.set_write_timeout(s, us); });
  svr.set_keep_alive_timeout(
      std::max<time_t>(1, static_cast<time_t>(options_.keep_alive_timeout_s)));
  svr.set_keep_alive_max_count(
      static_cast<size_t>(std::max(1, options_.keep_alive_max_requests)));
  svr.set_payload_max_length(static_cast<size_t>(
      std::max(options_.max_body_bytes, options_.max_stream_bytes)));

  svr.set_pre_routing_handler(
      [](const httplib::Request& req, httplib::Response& res) {
        t_request = RequestState{};
        t_request.start = std::chrono::steady_clock::now();
        t_request.active = true;
        const std::string given = req.get_header_value("X-Request-Id");
        t_request.request_id = IsGoodRequestId(given) ? given : NewRequestId();
        res.set_header("X-Request-Id", t_request.request_id);
        return httplib::Server::HandlerResponse::Unhandled;
      });
  svr.set_error_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        FillLibraryError(req, res);
      });
  svr.set_exception_handler(
      [](const httplib::Request&, httplib::Response& res, std::exception_ptr) {
        WriteError(res,
                   {500,
                    std::string(code::kInternal),
                    "unexpected exception",
                    nlohmann::json::object()},
                   t_request.request_id);
      });
  svr.set_logger([this](const httplib::Request& req,
                        const httplib::Response& res) {
    const double seconds =
        t_request.active
            ? std::chrono::duration<double>(std::chrono::steady_clock::now() -
                                            t_request.start)
                  .count()
            : 0.0;
    const std::string& route = t_request.route;
    metrics_.ObserveRequest(route, req.method, res.status, seconds);
    if (access_log_) {
      // One JSON object per line, written without a JSON document.
      const std::optional<uint64_t> length = ContentLength(req);
      std::string line = "{\"ts\":";
      line.reserve(320);
      AppendJsonString(line, Rfc3339(Now()));
      line += ",\"request_id\":";
      AppendJsonString(line, res.get_header_value("X-Request-Id"));
      line += ",\"remote\":";
      AppendJsonString(line, req.remote_addr);
      line += ",\"method\":";
      AppendJsonString(line, req.method);
      line += ",\"path\":";
      AppendJsonString(line, req.path);
      line += ",\"route\":";
      AppendJsonString(line, route);
      line += ",\"status\":" + std::to_string(res.status) + ",\"duration_ms\":";
      AppendJsonNumber(line, std::round(seconds * 1e6) / 1e3);
      line +=
          ",\"bytes_in\":" + std::to_string(length.value_or(req.body.size())) +
          ",\"bytes_out\":" + std::to_string(res.body.size()) + ",\"token\":";
      AppendJsonString(line, t_request.token_name);
      line += '}';
      access_log_->info(line);
    }
    t_request.active = false;
  });

  // One httplib handler per (method table, pattern); HEAD and GET share one
  // and choose by the request's method.
  std::set<std::pair<std::string, std::string>> installed;
  for (const auto& e : entries_) {
    const std::string lib_method = LibraryMethod(e->route.method);
    if (!installed.insert({lib_method, e->pattern}).second) continue;
    std::vector<const Entry*> group;
    for (const auto& other : entries_) {
      if (LibraryMethod(other->route.method) == lib_method &&
          other->pattern == e->pattern) {
        group.push_back(other.get());
      }
    }
    auto pick = [group](const httplib::Request& req) -> const Entry* {
      for (const Entry* g : group) {
        if (g->route.method == req.method) return g;
      }
      // HEAD on a GET route behaves as GET without a body.
      if (req.method == "HEAD") {
        for (const Entry* g : group) {
          if (g->route.method == "GET") return g;
        }
      }
      return nullptr;
    };
    auto not_allowed = [](const httplib::Request& req, httplib::Response& res) {
      res.status = 405;
      WriteError(res,
                 {405,
                  std::string(code::kMethodNotAllowed),
                  req.method + " is not allowed on " + req.path,
                  nlohmann::json::object()},
                 t_request.request_id);
    };
    if (lib_method == "POST" || lib_method == "PATCH" ||
        lib_method == "DELETE") {
      // Bodies are read by Dispatch (bounded) or by a streaming route.
      httplib::Server::HandlerWithContentReader h =
          [this, pick, not_allowed](const httplib::Request& req,
                                    httplib::Response& res,
                                    const httplib::ContentReader& content) {
            const Entry* entry = pick(req);
            if (entry == nullptr) return not_allowed(req, res);
            Dispatch(*entry, req, res, &content);
          };
      if (lib_method == "POST") svr.Post(e->pattern, h);
      if (lib_method == "PATCH") svr.Patch(e->pattern, h);
      if (lib_method == "DELETE") svr.Delete(e->pattern, h);
      continue;
    }
    httplib::Server::Handler h = [this, pick, not_allowed](
                                     const httplib::Request& req,
                                     httplib::Response& res) {
      const Entry* entry = pick(req);
      if (entry == nullptr) return not_allowed(req, res);
      Dispatch(*entry, req, res, nullptr);
    };
    if (lib_method == "GET") svr.Get(e->pattern, h);
    if (lib_method == "OPTIONS") svr.Options(e->pattern, h);
  }
}

StatusOr<int> HttpServer::Bind() {
  const bool with_tls =
      !options_.tls_cert_file.empty() || !options_.tls_key_file.empty();
  int port = -1;
  if (with_tls) {
    if (options_.tls_cert_file.empty() || options_.tls_key_file.empty()) {
      return InvalidArgumentError("TLS needs both a certificate and a key file",
                                  "--tls-cert/--tls-key");
    }
    auto tls = std::make_unique<DeepBacklog<httplib::SSLServer>>(
        options_.tls_cert_file.c_str(), options_.tls_key_file.c_str());
    if (!tls->is_valid()) {
      return InvalidArgumentError("cannot load the TLS certificate '" +
                                      options_.tls_cert_file + "' or key '" +
                                      options_.tls_key_file + "'",
                                  "--tls-cert/--tls-key");
    }
    auto* raw = tls.get();
    server_ = std::move(tls);
    Install();
    port = options_.port == 0 ? raw->bind_to_any_port(options_.host)
                              : (raw->bind_to_port(options_.host, options_.port)
                                     ? options_.port
                                     : -1);
    if (port > 0) raw->RaiseBacklog(1024);
  } else {
    auto plain = std::make_unique<DeepBacklog<httplib::Server>>();
    auto* raw = plain.get();
    server_ = std::move(plain);
    Install();
    port = options_.port == 0 ? raw->bind_to_any_port(options_.host)
                              : (raw->bind_to_port(options_.host, options_.port)
                                     ? options_.port
                                     : -1);
    if (port > 0) raw->RaiseBacklog(1024);
  }
  if (port <= 0) {
    return FailedPreconditionError("cannot listen on " + options_.host + ":" +
                                   std::to_string(options_.port) +
                                   " (address in use or not local)");
  }
  return port;
}

void HttpServer::Start() {
  std::promise<void> finished;
  done_ = finished.get_future();
  thread_ = std::thread([this, finished = std::move(finished)]() mutable {
    server_->listen_after_bind();
    finished.set_value();
  });
  // httplib's stop() does nothing before the accept loop runs: wait for it,
  // so that a Stop right after Start is not lost.
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!server_->is_running() &&
         done_.wait_for(std::chrono::milliseconds(1)) !=
             std::future_status::ready &&
         std::chrono::steady_clock::now() < deadline) {
  }
}

bool HttpServer::Stop(std::chrono::milliseconds grace) {
  if (!thread_.joinable()) return true;
  server_->stop();
  if (done_.wait_for(grace) == std::future_status::ready) {
    thread_.join();
    return true;
  }
  thread_.detach();
  detached_ = true;
  return false;
}

}  // namespace rfs::server::http
