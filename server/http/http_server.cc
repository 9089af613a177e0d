#include "server/http/http_server.h"

#include <arpa/inet.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <exception>
#include <mutex>
#include <regex>
#include <set>
#include <unordered_map>

#include "core/text.h"
#include "core/time.h"
#include "server/http/json_text.h"
#include "server/http/ranges.h"

namespace rfs::server::http {
namespace {

// Per-request bookkeeping between the serve function, httplib's hooks, the
// route and the logger, which all run on the worker's thread, one request at
// a time. Reset before every request, so that nothing of one request is
// attributed to the next.
struct RequestState {
  Clock::time_point start;
  std::string route = "unmatched";
  std::string token_name;
  std::string request_id;
  std::string remote;
  std::optional<std::string> range;
  std::optional<std::string> if_range;
  const RequestStream* stream = nullptr;
  bool active = false;
};
thread_local RequestState t_request;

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

bool IsJsonMediaType(std::string_view content_type) {
  std::string type(content_type.substr(0, content_type.find(';')));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) {
    type.pop_back();
  }
  std::transform(type.begin(), type.end(), type.begin(), [](unsigned char c) {
    return static_cast<char>(std::tolower(c));
  });
  return type == "application/json" || type.ends_with("+json");
}

bool Chunked(const httplib::Request& req) {
  return req.get_header_value("Transfer-Encoding").find("chunked") !=
         std::string::npos;
}

ApiError Error(int status,
               std::string_view error_code,
               std::string message,
               nlohmann::json details = nlohmann::json::object()) {
  return {status, std::string(error_code), std::move(message), details};
}

}  // namespace

// httplib's request parsing, routing and response writing, driven over a
// RequestStream instead of its own sockets.
class HttpServer::Router : public httplib::Server {
 public:
  // The library writes content-provider bodies only while its listening
  // socket is valid; the front owns the real one.
  Router() { svr_sock_ = 0; }
  bool Process(httplib::Stream& stream, bool last, bool& closed) {
    return process_request(stream, last, closed, nullptr);
  }
};

// Failed bearer tokens per client address, as token buckets: an address may
// fail `burst` times at once and `refill_per_s` times a second after that.
// While its bucket is empty, a token it presents that has not authenticated
// in the last hour is refused without a lookup. Thread-safe.
class HttpServer::AuthThrottle {
 public:
  AuthThrottle(int burst, double refill_per_s)
      : burst_(std::max(1, burst)), refill_per_s_(refill_per_s) {}

  // Seconds the address must wait before `token` is looked up, or nullopt.
  std::optional<int> Blocked(const std::string& ip, std::string_view token) {
    std::lock_guard lock(mu_);
    auto it = buckets_.find(ip);
    if (it == buckets_.end()) return std::nullopt;
    const double left = Refill(it->second);
    if (left >= 1) return std::nullopt;
    auto good = recent_.find(std::string(token));
    if (good != recent_.end() && good->second > Clock::now()) {
      return std::nullopt;
    }
    return static_cast<int>(
        std::ceil((1 - left) / std::max(refill_per_s_, 1e-3)));
  }

  void Failed(const std::string& ip) {
    std::lock_guard lock(mu_);
    if (buckets_.size() > kMaxEntries) Prune();
    auto [it, added] = buckets_.try_emplace(ip, Bucket{double(burst_), {}});
    if (added) it->second.at = Clock::now();
    Refill(it->second);
    it->second.tokens = std::max(0.0, it->second.tokens - 1);
  }

  void Succeeded(std::string_view token) {
    std::lock_guard lock(mu_);
    if (recent_.size() > kMaxEntries) recent_.clear();
    recent_[std::string(token)] = Clock::now() + std::chrono::hours(1);
  }

 private:
  static constexpr size_t kMaxEntries = 10'000;
  struct Bucket {
    double tokens;
    Clock::time_point at;
  };
  double Refill(Bucket& b) {
    const Clock::time_point now = Clock::now();
    b.tokens = std::min<double>(
        burst_,
        b.tokens +
            refill_per_s_ * std::chrono::duration<double>(now - b.at).count());
    b.at = now;
    return b.tokens;
  }
  // Drops the addresses whose buckets are full again.
  void Prune() {
    for (auto it = buckets_.begin(); it != buckets_.end();) {
      it = Refill(it->second) >= burst_ ? buckets_.erase(it) : std::next(it);
    }
  }

  const int burst_;
  const double refill_per_s_;
  std::mutex mu_;
  std::unordered_map<std::string, Bucket> buckets_;
  std::unordered_map<std::string, Clock::time_point> recent_;
};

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
  const std::optional<int64_t> n =
      ParseNonNegative(req.get_header_value("Content-Length"));
  if (!n) return std::nullopt;
  return static_cast<uint64_t>(*n);
}

void DiscardBody(const httplib::Request& req,
                 httplib::Response& res,
                 const httplib::ContentReader& content,
                 uint64_t max_bytes) {
  const std::optional<uint64_t> length = ContentLength(req);
  const bool chunked = Chunked(req);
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
      access_log_(std::move(access_log)),
      router_(std::make_unique<Router>()),
      throttle_(std::make_unique<AuthThrottle>(
          options_.auth_failure_burst, options_.auth_failure_refill_per_s)) {}

HttpServer::~HttpServer() {
  if (started_) Stop(std::chrono::seconds(30));
  if (detached_) {
    // Threads may still use these: leak them rather than destroy them under
    // the threads (the process is exiting).
    (void)front_.release();
    (void)router_.release();
    (void)tls_context_.release();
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

int HttpServer::open_connections() const {
  return front_ ? front_->open_connections() : 0;
}

std::optional<auth::Principal> HttpServer::Authorize(
    const Entry& entry, const httplib::Request& req, httplib::Response& res) {
  const std::string& request_id = t_request.request_id;
  const std::string header = req.get_header_value("Authorization");
  std::string_view token;
  if (header.size() > 7 && (header.compare(0, 7, "Bearer ") == 0 ||
                            header.compare(0, 7, "bearer ") == 0)) {
    token = std::string_view(header).substr(7);
  }
  if (token.empty()) {
    res.set_header("WWW-Authenticate", "Bearer realm=\"rfsurvey\"");
    WriteError(res,
               Error(401,
                     code::kUnauthorized,
                     header.empty()
                         ? "this route needs an Authorization: Bearer token"
                         : "the Authorization header is not a Bearer token"),
               request_id);
    return std::nullopt;
  }
  const std::string& client = t_request.remote;
  if (const std::optional<int> wait = throttle_->Blocked(client, token)) {
    WriteError(res,
               Error(429,
                     code::kTooManyRequests,
                     "too many unknown tokens from " + client +
                         "; try again in " + std::to_string(*wait) + " s",
                     {{"retry_after_s", *wait}}),
               request_id);
    return std::nullopt;
  }
  StatusOr<std::optional<auth::Principal>> principal = authenticate_(token);
  if (!principal.ok()) {
    WriteError(res, ApiErrorFromStatus(principal.status()), request_id);
    return std::nullopt;
  }
  if (!principal->has_value()) {
    throttle_->Failed(client);
    res.set_header("WWW-Authenticate",
                   "Bearer realm=\"rfsurvey\", error=\"invalid_token\"");
    WriteError(
        res,
        Error(
            401, code::kUnauthorized, "the bearer token is unknown or revoked"),
        request_id);
    return std::nullopt;
  }
  throttle_->Succeeded(token);
  const auth::Principal& who = **principal;
  t_request.token_name = who.name;
  if (!entry.route.scopes.Admits(who.scope)) {
    WriteError(res,
               Error(403,
                     code::kForbidden,
                     "token '" + who.name + "' has scope '" +
                         std::string(storage::TokenScopeName(who.scope)) +
                         "', which may not " + entry.route.method + " " +
                         entry.route.path,
                     {{"scope", storage::TokenScopeName(who.scope)},
                      {"required", entry.route.scopes.Names()}}),
               request_id);
    return std::nullopt;
  }
  return who;
}

bool HttpServer::ReadBody(const Entry& entry,
                          Exchange& ex,
                          const httplib::ContentReader* content) {
  if (content == nullptr) {
    ex.body = ex.req.body;
  } else {
    // Read into memory up to the limit; a larger body is drained (up to the
    // stream limit, so that the 413 reaches the client) and refused.
    const uint64_t limit = options_.max_body_bytes;
    bool too_large = false;
    const bool timed_out = [&] {
      if (ContentLength(ex.req).value_or(0) > options_.max_stream_bytes &&
          !Chunked(ex.req)) {
        ex.res.set_header("Connection", "close");
        too_large = true;
        return false;
      }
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
      if (whole) return false;
      ex.res.set_header("Connection", "close");
      too_large = too_large || seen > limit;
      return t_request.stream != nullptr && t_request.stream->timed_out();
    }();
    if (timed_out) {
      ex.Error(408,
               code::kRequestTimeout,
               "the request body arrived slower than " +
                   std::to_string(static_cast<int64_t>(
                       options_.connection.min_body_rate_bytes_per_s)) +
                   " bytes/s");
      return false;
    }
    if (too_large) {
      ex.Error(413,
               code::kPayloadTooLarge,
               "the request body is larger than the " + std::to_string(limit) +
                   " bytes accepted",
               {{"limit_bytes", limit}});
      return false;
    }
    if (ContentLength(ex.req).value_or(ex.body.size()) != ex.body.size()) {
      ex.Error(400, code::kInvalidArgument, "the request body ended early");
      return false;
    }
  }
  if (!entry.route.json_body || ex.body.empty()) return true;
  const std::string type = ex.req.get_header_value("Content-Type");
  if (!IsJsonMediaType(type)) {
    ex.Error(415,
             code::kUnsupportedMediaType,
             "the body must be application/json, not '" +
                 EscapeBytes(type.empty() ? "(no Content-Type)" : type) + "'",
             {{"header", "Content-Type"}});
    return false;
  }
  if (const size_t bad = FindInvalidUtf8(ex.body); bad != std::string::npos) {
    ex.Error(400,
             code::kInvalidArgument,
             "the JSON body is not UTF-8 at byte " + std::to_string(bad) +
                 ": '" +
                 EscapeBytes(std::string_view(ex.body).substr(
                     bad >= 16 ? bad - 16 : 0, 32)) +
                 "'",
             {{"offset", bad}});
    return false;
  }
  if (JsonNestingDepth(ex.body, options_.max_json_depth) >
      options_.max_json_depth) {
    ex.Error(400,
             code::kInvalidArgument,
             "the JSON body nests arrays and objects deeper than " +
                 std::to_string(options_.max_json_depth) + " levels",
             {{"max_depth", options_.max_json_depth}});
    return false;
  }
  return true;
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
  static const auth::Principal kAnonymous{0, "", auth::TokenScope::kLocate};
  std::optional<auth::Principal> who;
  if (entry.route.public_access) {
    who = kAnonymous;
  } else {
    who = Authorize(entry, req, res);
    if (!who) {
      if (content != nullptr) DiscardBody(req, res, *content, 64 << 10);
      return;
    }
  }
  Exchange ex(req, res, request_id, *who);
  if (!entry.route.streaming && !ReadBody(entry, ex, content)) return;
  try {
    if (entry.route.streaming) {
      entry.route.streaming(ex, *content);
    } else {
      entry.route.handler(ex);
    }
  } catch (const std::exception& e) {
    res.headers.erase("Upload-Offset");
    WriteError(res,
               Error(500,
                     code::kInternal,
                     std::string("unexpected exception: ") + e.what()),
               request_id);
  }
  if (res.status == -1) res.status = 200;  // What the library would send.
  if (req.method == "GET" &&
      ApplyRanges(t_request.range, t_request.if_range, res)) {
    WriteError(res,
               Error(416,
                     code::kRangeNotSatisfiable,
                     "no range of '" + EscapeBytes(*t_request.range) +
                         "' lies within the " +
                         res.get_header_value("Content-Range").substr(8) +
                         " bytes of " + req.path),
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
               Error(413,
                     code::kPayloadTooLarge,
                     "the request body is larger than the server accepts",
                     {{"limit_bytes", options_.max_stream_bytes}}),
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
  const std::string path = EscapeBytes(req.path);
  if (!allowed.empty() && !allowed.contains(req.method)) {
    std::string allow;
    for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    res.set_header("Allow", allow);
    WriteError(res,
               Error(405,
                     code::kMethodNotAllowed,
                     EscapeBytes(req.method) + " is not allowed on " + path,
                     {{"allowed", allowed}}),
               request_id);
    return;
  }
  if (allowed.empty() && !req.path.empty() && !req.method.empty()) {
    WriteError(res,
               Error(404,
                     code::kNotFound,
                     "no route " + EscapeBytes(req.method) + " " + path),
               request_id);
    return;
  }
  WriteError(res,
             Error(400, code::kInvalidArgument, "malformed HTTP request"),
             request_id);
}

std::string HttpServer::ClientAddress(const httplib::Request& req) const {
  const auto& trusted = options_.trusted_proxies;
  if (std::find(trusted.begin(), trusted.end(), req.remote_addr) ==
          trusted.end() ||
      !req.has_header("X-Forwarded-For")) {
    return req.remote_addr;
  }
  // The proxy appends the address it saw; what comes before is the client's
  // word and is not believed.
  const std::string forwarded = req.get_header_value("X-Forwarded-For");
  std::string last = forwarded.substr(forwarded.rfind(',') + 1);
  last.erase(0, last.find_first_not_of(' '));
  last.erase(last.find_last_not_of(' ') + 1);
  unsigned char scratch[sizeof(in6_addr)];
  if (inet_pton(AF_INET, last.c_str(), scratch) == 1 ||
      inet_pton(AF_INET6, last.c_str(), scratch) == 1) {
    return last;
  }
  return req.remote_addr;
}

void HttpServer::LogRequest(const LogLine& l) {
  metrics_.ObserveRequest(l.route, l.method, l.status, l.seconds);
  if (!access_log_) return;
  // One JSON object per line, written without a JSON document.
  std::string line = "{\"ts\":";
  line.reserve(320);
  AppendJsonString(line, Rfc3339(Now()));
  line += ",\"request_id\":";
  AppendJsonString(line, l.request_id);
  line += ",\"remote\":";
  AppendJsonString(line, l.remote);
  line += ",\"method\":";
  AppendJsonString(line, l.method);
  line += ",\"path\":";
  AppendJsonString(line, l.path);
  line += ",\"route\":";
  AppendJsonString(line, l.route);
  line += ",\"status\":" + std::to_string(l.status) + ",\"duration_ms\":";
  AppendJsonNumber(line, std::round(l.seconds * 1e6) / 1e3);
  line += ",\"bytes_in\":" + std::to_string(l.bytes_in) +
          ",\"bytes_out\":" + std::to_string(l.bytes_out) + ",\"token\":";
  AppendJsonString(line, l.token_name);
  line += '}';
  access_log_->info(line);
}

void HttpServer::Install() {
  httplib::Server& svr = *router_;
  svr.set_keep_alive_timeout(std::max<time_t>(
      1, static_cast<time_t>(options_.connection.keep_alive_timeout_s)));
  svr.set_keep_alive_max_count(
      static_cast<size_t>(std::max(1, options_.keep_alive_max_requests)));
  svr.set_payload_max_length(static_cast<size_t>(
      std::max(options_.max_body_bytes, options_.max_stream_bytes)));

  svr.set_pre_routing_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        t_request.remote = ClientAddress(req);
        const std::string given = req.get_header_value("X-Request-Id");
        t_request.request_id = IsGoodRequestId(given) ? given : NewRequestId();
        res.set_header("X-Request-Id", t_request.request_id);
        return httplib::Server::HandlerResponse::Unhandled;
      });
  svr.set_error_handler(
      [this](const httplib::Request& req, httplib::Response& res) {
        FillLibraryError(req, res);
      });
  svr.set_exception_handler([](const httplib::Request&,
                               httplib::Response& res,
                               std::exception_ptr ep) {
    std::string what = "unknown exception";
    try {
      if (ep) std::rethrow_exception(ep);
    } catch (const std::exception& e) {
      what = e.what();
    } catch (...) {
    }
    WriteError(res,
               Error(500, code::kInternal, "unexpected exception: " + what),
               t_request.request_id);
  });
  svr.set_logger([this](const httplib::Request& req,
                        const httplib::Response& res) {
    const double seconds =
        std::chrono::duration<double>(Clock::now() - t_request.start).count();
    LogRequest({t_request.remote,
                req.method,
                EscapeBytes(req.path),
                t_request.route,
                res.status,
                seconds,
                ContentLength(req).value_or(req.body.size()),
                res.body.size(),
                res.get_header_value("X-Request-Id"),
                t_request.token_name});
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
      WriteError(res,
                 Error(405,
                       code::kMethodNotAllowed,
                       req.method + " is not allowed on " + req.path),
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

bool HttpServer::Serve(Connection& c, RequestHead& head, size_t head_bytes) {
  ++c.served;
  RequestStream stream(c, head, head_bytes, options_.connection);
  t_request = RequestState{};
  t_request.start = Clock::now();
  t_request.remote = c.remote_ip;
  t_request.range = head.range;
  t_request.if_range = head.if_range;
  t_request.stream = &stream;
  t_request.active = true;
  bool closed = head.close;
  const bool last =
      stopping_ || c.served >= std::max(1, options_.keep_alive_max_requests);
  bool written = false;
  try {
    written = router_->Process(stream, last, closed);
  } catch (const std::exception& e) {
    // The library's own error path threw (a handler's exceptions are caught
    // in Dispatch): answer 500 if nothing went out yet, and log the detail.
    spdlog::error("request {}: the HTTP library threw: {}",
                  t_request.request_id,
                  EscapeBytes(e.what()));
  } catch (...) {
    spdlog::error("request {}: the HTTP library threw", t_request.request_id);
  }
  if (!written && !stream.wrote_anything()) {
    const std::string id =
        t_request.request_id.empty() ? NewRequestId() : t_request.request_id;
    const std::string bytes = FormatErrorResponse(
        Error(500, code::kInternal, "the request could not be served"), id);
    stream.write(bytes.data(), bytes.size());
    closed = true;
  }
  t_request.stream = nullptr;
  t_request.active = false;
  const bool reusable = stream.Finish();
  return written && reusable && !closed && !last;
}

StatusOr<int> HttpServer::Bind() {
  const bool with_tls =
      !options_.tls_cert_file.empty() || !options_.tls_key_file.empty();
  if (with_tls) {
    if (options_.tls_cert_file.empty() || options_.tls_key_file.empty()) {
      return InvalidArgumentError("TLS needs both a certificate and a key file",
                                  "--tls-cert/--tls-key");
    }
    RFS_ASSIGN_OR_RETURN(
        tls_context_,
        TlsContext::Load(options_.tls_cert_file, options_.tls_key_file));
  }
  Install();
  FrontOptions front;
  front.connection = options_.connection;
  front.connection.inline_body_bytes = std::min<size_t>(
      front.connection.inline_body_bytes, options_.max_body_bytes);
  front.connection.streams_body = [this](const RequestHead& head) {
    const std::string path = PercentDecode(
        std::string_view(head.target).substr(0, head.target.find('?')));
    for (const auto& e : entries_) {
      if (e->route.streaming && e->route.method == head.method &&
          std::regex_match(path, e->regex)) {
        return true;
      }
    }
    return false;
  };
  front.workers = options_.workers;
  front.max_connections = options_.max_connections;
  front.max_connections_per_address = options_.max_connections_per_address;
  front_ = std::make_unique<ConnectionFront>(
      front,
      tls_context_.get(),
      [this](Connection& c, RequestHead& head, size_t head_bytes) {
        return Serve(c, head, head_bytes);
      },
      [this](const Refusal& r) {
        LogRequest({r.remote_ip,
                    r.method,
                    r.target,
                    "unmatched",
                    r.status,
                    0,
                    0,
                    0,
                    r.request_id,
                    ""});
      });
  return front_->Bind(options_.host, options_.port);
}

void HttpServer::Start() {
  front_->Start();
  started_ = true;
}

bool HttpServer::Stop(std::chrono::milliseconds grace) {
  if (!started_) return true;
  started_ = false;
  stopping_ = true;
  if (front_->Stop(grace)) return true;
  detached_ = true;
  return false;
}

std::string HttpServer::ServeBuffered(std::string bytes,
                                      const std::string& remote_ip) {
  return front_->ServeBuffered(std::move(bytes), remote_ip);
}

}  // namespace rfs::server::http
