#include "server/http/http_server.h"

#include <gtest/gtest.h>
#include <spdlog/sinks/ostream_sink.h>
#include <sys/socket.h>

#include <chrono>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/testing/test_env.h"
#include "server/http/testing/raw_http.h"

namespace rfs::server::http {
namespace {

using std::chrono::milliseconds;
using testing::RawConnection;
using testing::RawResponse;
using Clock = std::chrono::steady_clock;

const std::string kGood = "good-token";
const std::string kHost = "Host: 127.0.0.1\r\n";

std::string Get(const std::string& path, const std::string& extra = "") {
  return "GET " + path + " HTTP/1.1\r\n" + kHost + "Authorization: Bearer " +
         kGood + "\r\n" + extra + "\r\n";
}

// A server with a few routes of each kind, on a loopback port.
class Fixture {
 public:
  explicit Fixture(const std::function<void(HttpOptions&)>& tweak = nullptr) {
    HttpOptions o;
    o.port = 0;
    o.workers = 4;
    if (tweak) tweak(o);
    auto log = std::make_shared<spdlog::logger>(
        "access", std::make_shared<spdlog::sinks::ostream_sink_mt>(log_));
    log->set_pattern("%v");
    server_ = std::make_unique<HttpServer>(
        o,
        [](std::string_view token) -> StatusOr<std::optional<auth::Principal>> {
          if (token == kGood || token == "other-good") {
            return std::optional<auth::Principal>(
                auth::Principal{1, "alice", auth::TokenScope::kAnalyst});
          }
          return std::optional<auth::Principal>();
        },
        metrics_,
        log);
    server_->Add({"GET", "/ping", {}, [](Exchange& ex) {
                    ex.Json(200, {{"ok", true}});
                  }});
    server_->Add({"GET", "/blob", {}, [](Exchange& ex) {
                    ex.res.set_content(std::string(450'000, 'b'), "text/plain");
                    ex.res.set_header("ETag", "\"blob1\"");
                  }});
    server_->Add({"POST", "/echo", {}, [](Exchange& ex) {
                    ex.Json(200, {{"bytes", ex.body.size()}});
                  }});
    server_->Add({"GET", "/throws", {}, [](Exchange&) {
                    throw std::runtime_error("secret detail /var/lib/thing");
                  }});
    Route pub{"GET", "/pub", {}, [](Exchange& ex) {
                ex.res.set_content("hello", "text/plain");
              }};
    pub.public_access = true;
    server_->Add(std::move(pub));
    auto bound = server_->Bind();
    EXPECT_TRUE(bound.ok()) << bound.status();
    port_ = bound.ok() ? *bound : 0;
    server_->Start();
  }
  ~Fixture() { EXPECT_TRUE(server_->Stop(std::chrono::seconds(10))); }

  int port() const { return port_; }
  HttpServer& server() { return *server_; }
  std::string log() const { return log_.str(); }

 private:
  std::ostringstream log_;
  Metrics metrics_;
  std::unique_ptr<HttpServer> server_;
  int port_ = 0;
};

// The time a normal request takes to be answered.
double PingSeconds(int port) {
  const auto start = Clock::now();
  auto r = testing::Exchange(port, Get("/ping"), std::chrono::seconds(5));
  if (!r || r->status != 200) return 1e9;
  return std::chrono::duration<double>(Clock::now() - start).count();
}

TEST(HttpServerTest, SlowAndSilentClientsDoNotStarveOthers) {
  Fixture f([](HttpOptions& o) { o.workers = 2; });
  std::vector<std::unique_ptr<RawConnection>> slow;
  for (int i = 0; i < 200; ++i) {
    auto c =
        RawConnection::Open(f.port(), "127.0.0." + std::to_string(2 + i % 4));
    ASSERT_TRUE(c);
    // Half of them trickle a head, half say nothing.
    if (i % 2 == 0) {
      ASSERT_TRUE(c->Send("GET /ping HTTP/1.1\r\nHo"));
    }
    slow.push_back(std::move(c));
  }
  for (int round = 0; round < 3; ++round) {
    for (size_t i = 0; i < slow.size(); i += 2) slow[i]->Send("s");
    EXPECT_LT(PingSeconds(f.port()), 1.0);
  }
  EXPECT_GE(f.server().open_connections(), 200);
}

TEST(HttpServerTest, TheWholeHeadHasADeadlineThatBytesDoNotExtend) {
  Fixture f([](HttpOptions& o) { o.connection.head_timeout_s = 1; });
  auto c = RawConnection::Open(f.port());
  ASSERT_TRUE(c);
  const auto start = Clock::now();
  std::optional<RawResponse> r;
  const std::string head =
      "GET /ping HTTP/1.1\r\nX-Long: aaaaaaaaaaaaaaaaaaaaaaa";
  for (size_t i = 0; i < head.size() && !r; ++i) {
    c->Send(head.substr(i, 1));
    r = c->Read(milliseconds(100));
  }
  const double seconds =
      std::chrono::duration<double>(Clock::now() - start).count();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 408);
  EXPECT_NE(r->body.find("\"request_timeout\""), std::string::npos);
  EXPECT_GT(seconds, 0.9);
  EXPECT_LT(seconds, 1.6);
}

TEST(HttpServerTest, ABodyBelowTheMinimumRateTimesOut) {
  Fixture f([](HttpOptions& o) {
    o.connection.body_timeout_s = 1;
    o.connection.min_body_rate_bytes_per_s = 1000;
  });
  for (const int length : {2000, 200'000}) {  // Inline, then streamed.
    auto c = RawConnection::Open(f.port());
    ASSERT_TRUE(c);
    c->Send("POST /echo HTTP/1.1\r\n" + kHost + "Authorization: Bearer " +
            kGood + "\r\nContent-Type: application/json\r\nContent-Length: " +
            std::to_string(length) + "\r\n\r\n");
    const auto start = Clock::now();
    std::optional<RawResponse> r;
    while (!r && Clock::now() - start < std::chrono::seconds(5)) {
      c->Send(std::string(20, ' '));  // 200 bytes/s.
      r = c->Read(milliseconds(100));
    }
    const double seconds =
        std::chrono::duration<double>(Clock::now() - start).count();
    ASSERT_TRUE(r) << length;
    EXPECT_EQ(r->status, 408) << length;
    EXPECT_GT(seconds, 1.0) << length;
    EXPECT_LT(seconds, 2.0) << length;
  }
}

TEST(HttpServerTest, EachClientAddressHasAConnectionCap) {
  Fixture f([](HttpOptions& o) { o.max_connections_per_address = 8; });
  std::vector<std::unique_ptr<RawConnection>> held;
  for (int i = 0; i < 8; ++i) {
    held.push_back(RawConnection::Open(f.port(), "127.0.0.9"));
    ASSERT_TRUE(held.back());
  }
  // Let the front accept them before the ninth arrives.
  for (int i = 0; i < 100 && f.server().open_connections() < 8; ++i) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  auto ninth = RawConnection::Open(f.port(), "127.0.0.9");
  ASSERT_TRUE(ninth);
  auto r = ninth->Read(std::chrono::seconds(2));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 429);
  EXPECT_EQ(r->header("retry-after"), "1");
  EXPECT_NE(r->body.find("too many connections from 127.0.0.9"),
            std::string::npos);
  EXPECT_LT(PingSeconds(f.port()), 1.0);  // Other addresses are served.
  held.pop_back();
  std::this_thread::sleep_for(milliseconds(200));
  auto again = RawConnection::Open(f.port(), "127.0.0.9");
  ASSERT_TRUE(again && again->Send(Get("/ping")));
  auto ok = again->Read(std::chrono::seconds(2));
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 200);
}

TEST(HttpServerTest, TlsHandshakesAreNotHeldUpBySilentConnections) {
  rfs::testing::TempDir tmp;
  const auto [cert, key] = testing::MakeSelfSignedCert(tmp.path());
  ASSERT_FALSE(cert.empty()) << "openssl could not make a certificate";
  Fixture f([&](HttpOptions& o) {
    o.tls_cert_file = cert.string();
    o.tls_key_file = key.string();
    o.workers = 2;
  });
  std::vector<std::unique_ptr<RawConnection>> silent;
  for (int i = 0; i < 200; ++i) {
    silent.push_back(RawConnection::Open(f.port()));
    ASSERT_TRUE(silent.back());
    // A handshake that starts and never goes on, for half of them.
    if (i % 2 == 0) silent.back()->Send(std::string("\x16\x03\x01\x00", 4));
  }
  httplib::SSLClient client("127.0.0.1", f.port());
  client.enable_server_certificate_verification(false);
  client.set_bearer_token_auth(kGood);
  const auto start = Clock::now();
  auto r = client.Get("/ping");
  const double seconds =
      std::chrono::duration<double>(Clock::now() - start).count();
  ASSERT_TRUE(r) << httplib::to_string(r.error());
  EXPECT_EQ(r->status, 200);
  EXPECT_LT(seconds, 1.0);
}

TEST(HttpServerTest, RangesAreCoalescedAndNeverLargerThanTheFile) {
  Fixture f;
  std::string many = "bytes=0-";
  for (int i = 0; i < 199; ++i) many += ",0-";
  auto r = testing::Exchange(f.port(), Get("/blob", "Range: " + many + "\r\n"));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 206);
  EXPECT_EQ(r->body.size(), 450'000u);
  EXPECT_EQ(r->header("content-range"), "bytes 0-449999/450000");
  r = testing::Exchange(f.port(),
                        Get("/blob",
                            "Range: bytes=10-19\r\n"
                            "Accept-Encoding: gzip\r\n"));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 206);
  EXPECT_TRUE(r->body == std::string(10, 'b')) << r->body.size();
  EXPECT_EQ(r->header("content-encoding"), "");
  r = testing::Exchange(f.port(), Get("/blob", "Range: bytes=450000-\r\n"));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 416);
  EXPECT_EQ(r->header("content-range"), "bytes */450000");
  EXPECT_NE(r->body.find("range_not_satisfiable"), std::string::npos);
}

TEST(HttpServerTest, BadRequestsAreAnsweredAtOnceWithJsonErrors) {
  Fixture f;
  struct Case {
    std::string request;
    int status;
    std::string in_body;
  };
  const std::vector<Case> cases = {
      {"GET /%80 HTTP/1.1\r\n" + kHost + "\r\n", 400, "\\\\x80"},
      {"PUT /web/%ff HTTP/1.1\r\n" + kHost + "Content-Length: 0\r\n\r\n",
       400,
       "\\\\xff"},
      {"GET /a\xff HTTP/1.1\r\n" + kHost + "\r\n", 400, "\\\\xff"},
      {"POST /echo HTTP/1.1\r\n" + kHost + "\r\n", 411, "Content-Length"},
      {"POST /echo HTTP/1.1\r\n" + kHost + "Content-Length: -1\r\n\r\n",
       400,
       "Content-Length"},
      {"GET /nope HTTP/1.1\r\n" + kHost + "\r\n", 404, "no route GET /nope"},
      {"DELETE /ping HTTP/1.1\r\n" + kHost + "\r\n", 405, "not allowed"},
  };
  for (const Case& c : cases) {
    const auto start = Clock::now();
    auto r = testing::Exchange(f.port(), c.request, std::chrono::seconds(3));
    ASSERT_TRUE(r) << c.request;
    EXPECT_EQ(r->status, c.status) << c.request;
    EXPECT_EQ(r->header("content-type"), "application/json") << c.request;
    EXPECT_NE(r->body.find(c.in_body), std::string::npos) << r->body;
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - start).count(), 1.0)
        << c.request;
  }
}

TEST(HttpServerTest, AHugeHeadIsRefusedWithoutReadingItAll) {
  Fixture f;
  auto c = RawConnection::Open(f.port());
  ASSERT_TRUE(c);
  c->Send("GET /ping HTTP/1.1\r\n" + kHost);
  // 13.9 MB of headers; the server answers 431 after the first 16 KiB and
  // the rest meets a closed door.
  const std::string header = "X-Filler: 0123\r\n";
  std::string chunk;
  for (int i = 0; i < 4096; ++i) chunk += header;
  for (int i = 0; i < 212 && c->Send(chunk); ++i) {
  }
  auto r = c->Read(std::chrono::seconds(3));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 431);
  EXPECT_NE(r->body.find("16384 bytes"), std::string::npos) << r->body;
}

TEST(HttpServerTest, JsonBodiesAreCheckedBeforeHandlers) {
  Fixture f;
  auto post = [&](const std::string& type, const std::string& body) {
    return testing::Exchange(
        f.port(),
        "POST /echo HTTP/1.1\r\n" + kHost + "Authorization: Bearer " + kGood +
            "\r\n" + (type.empty() ? "" : "Content-Type: " + type + "\r\n") +
            "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" +
            body);
  };
  auto r = post("application/json",
                "{\"windows\": " + std::string(100000, '[') +
                    std::string(100000, ']') + "}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("deeper than 64 levels"), std::string::npos);
  r = post("text/plain", "{}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  r = post("", "{}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 415);
  r = post("application/json", "{\"name\": \"\xff\xfe\"}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 400);
  EXPECT_NE(r->body.find("\\\\xff\\\\xfe"), std::string::npos) << r->body;
  r = post("application/json; charset=utf-8", "{\"deep\": [[[[1]]]]}");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->body, "{\"bytes\":19}");
}

TEST(HttpServerTest, FailuresNameNothingOfTheServer) {
  Fixture f;
  auto r = testing::Exchange(f.port(), Get("/throws"));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 500);
  EXPECT_EQ(r->body.find("secret"), std::string::npos) << r->body;
  EXPECT_EQ(r->body.find("/var/lib"), std::string::npos) << r->body;
  EXPECT_NE(r->body.find(r->header("x-request-id")), std::string::npos);
}

TEST(HttpServerTest, UnknownTokensAreRateLimitedPerAddressNotValidOnes) {
  Fixture f([](HttpOptions& o) {
    o.auth_failure_burst = 3;
    o.auth_failure_refill_per_s = 0.5;
  });
  auto with = [&](const std::string& token) {
    return testing::Exchange(f.port(),
                             "GET /ping HTTP/1.1\r\n" + kHost +
                                 "Authorization: Bearer " + token + "\r\n\r\n");
  };
  ASSERT_EQ(with(kGood)->status, 200);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(with("guess" + std::to_string(i))->status, 401);
  }
  auto limited = with("guess-again");
  ASSERT_TRUE(limited);
  EXPECT_EQ(limited->status, 429);
  EXPECT_EQ(limited->header("retry-after"), "2");
  // A token that authenticated before keeps working at full speed.
  for (int i = 0; i < 20; ++i) EXPECT_EQ(with(kGood)->status, 200);
  std::this_thread::sleep_for(milliseconds(2100));
  EXPECT_EQ(with("guess-later")->status, 401);
}

TEST(HttpServerTest, BehindATrustedProxyTheLimitIsPerForwardedClient) {
  Fixture f([](HttpOptions& o) {
    o.auth_failure_burst = 2;
    o.auth_failure_refill_per_s = 0.01;
    o.trusted_proxies = {"127.0.0.1"};
  });
  auto guess = [&](const std::string& forwarded) {
    return testing::Exchange(f.port(),
                             "GET /ping HTTP/1.1\r\n" + kHost +
                                 "X-Forwarded-For: " + forwarded +
                                 "\r\nAuthorization: Bearer guess\r\n\r\n")
        ->status;
  };
  EXPECT_EQ(guess("10.1.1.1"), 401);
  EXPECT_EQ(guess("10.1.1.1"), 401);
  EXPECT_EQ(guess("10.1.1.1"), 429);
  // Another client behind the same proxy is not held up; what a client
  // writes before the proxy's own entry is not believed.
  EXPECT_EQ(guess("10.1.1.1, 10.2.2.2"), 401);
  EXPECT_EQ(guess("10.3.3.3,10.1.1.1"), 429);
}

TEST(HttpServerTest, TheLogOfAMalformedRequestNamesNoEarlierPrincipal) {
  Fixture f([](HttpOptions& o) { o.workers = 1; });
  auto c = RawConnection::Open(f.port());
  ASSERT_TRUE(c);
  ASSERT_TRUE(c->Send(Get("/ping")));
  ASSERT_EQ(c->Read(std::chrono::seconds(2))->status, 200);
  // The same connection and the only worker: a request httplib routes to
  // nothing, then one the front refuses.
  ASSERT_TRUE(c->Send("GET /nope HTTP/1.1\r\n" + kHost + "\r\n"));
  ASSERT_EQ(c->Read(std::chrono::seconds(2))->status, 404);
  ASSERT_TRUE(c->Send("GET /%ff HTTP/1.1\r\n" + kHost + "\r\n"));
  ASSERT_EQ(c->Read(std::chrono::seconds(2))->status, 400);
  std::this_thread::sleep_for(milliseconds(100));
  std::istringstream lines(f.log());
  std::vector<nlohmann::json> log;
  for (std::string line; std::getline(lines, line);) {
    log.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(log.size(), 3u) << f.log();
  EXPECT_EQ(log[0]["token"], "alice");
  EXPECT_EQ(log[0]["route"], "/ping");
  for (int i : {1, 2}) {
    EXPECT_EQ(log[i]["token"], "") << log[i];
    EXPECT_EQ(log[i]["route"], "unmatched") << log[i];
  }
  EXPECT_EQ(log[2]["path"], "/%ff");
}

TEST(HttpServerTest, AClientThatHalfClosesAfterItsRequestIsAnswered) {
  Fixture f;
  auto c = RawConnection::Open(f.port());
  ASSERT_TRUE(c);
  ASSERT_TRUE(c->Send(Get("/ping") + Get("/pub")));
  ::shutdown(c->fd(), SHUT_WR);
  auto first = c->Read(std::chrono::seconds(2));
  auto second = c->Read(std::chrono::seconds(2));
  ASSERT_TRUE(first && second);
  EXPECT_EQ(first->status, 200);
  EXPECT_EQ(second->body, "hello");
  EXPECT_TRUE(c->WaitClosed(std::chrono::seconds(2)));
}

TEST(HttpServerTest, ServeBufferedAnswersPipelinedRequestsInOrder) {
  Fixture f;
  const std::string out = f.server().ServeBuffered(
      Get("/ping") + Get("/pub") + "GET /x%ff HTTP/1.1\r\n" + kHost + "\r\n");
  const size_t first = out.find("HTTP/1.1 200 OK");
  const size_t second = out.find("hello");
  const size_t third = out.find("HTTP/1.1 400 Bad Request");
  EXPECT_NE(first, std::string::npos) << out;
  EXPECT_GT(second, first);
  EXPECT_GT(third, second);
}

}  // namespace
}  // namespace rfs::server::http
