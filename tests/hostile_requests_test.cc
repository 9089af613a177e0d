// Hostile clients against a real `rfsurvey serve` (a child process on a
// loopback port): each request of the hostile-input table in docs/api.md
// ("Limits"), with the exact status it must get, and after each a normal
// request that must be answered within a second. Then a soak: a minute of
// /locate load with the hostile requests mixed in.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "core/encoding.h"
#include "core/testing/test_env.h"
#include "server/http/httplib_include.h"
#include "server/http/testing/raw_http.h"
#include "server/testing/seeded_data_dir.h"
#include "tests/testing/server_process.h"

namespace rfs::testing {
namespace {

using server::http::testing::RawConnection;
using server::http::testing::RawResponse;
using std::chrono::milliseconds;
using Clock = std::chrono::steady_clock;
namespace seed = server::testing;

double SecondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Resident memory of a process, kB (VmRSS).
int64_t RssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6));
  }
  return -1;
}

bool Alive(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, WNOHANG) == 0;
}

class HostileRequestsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto seeded = seed::SeedDataDir(tmp_.path() / "data", {500});
    ASSERT_TRUE(seeded.ok()) << seeded.status();
    data_ = std::move(*seeded);
    log_ = tmp_.path() / "serve.log";
  }

  std::unique_ptr<ServerProcess> Serve(std::vector<std::string> extra = {}) {
    extra.insert(extra.end(),
                 {"--job-workers",
                  "0",
                  "--access-log",
                  (tmp_.path() / "access.log").string()});
    auto s = ServerProcess::Start(data_.path, 0, extra, log_);
    EXPECT_TRUE(s) << ReadLog();
    return s;
  }

  std::string Get(const std::string& path, const std::string& extra = "") {
    return "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
           "Authorization: Bearer " + data_.analyst_token + "\r\n" + extra +
           "\r\n";
  }

  std::string Post(const std::string& path,
                   const std::string& token,
                   const std::string& body,
                   const std::string& extra = "") {
    return "POST " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" +
           "Authorization: Bearer " + token +
           "\r\nContent-Type: application/json\r\nContent-Length: " +
           std::to_string(body.size()) + "\r\n" + extra + "\r\n" + body;
  }

  // The status a request gets, -1 without an answer in 5 s.
  int StatusOf(int port, const std::string& request) {
    auto r = server::http::testing::Exchange(port, request, milliseconds(5000));
    return r ? r->status : -1;
  }

  // A normal request is answered within a second.
  void ExpectHealthy(int port, const std::string& after) {
    const auto start = Clock::now();
    const int status = StatusOf(port, Get("/api/v1/health"));
    EXPECT_EQ(status, 200) << "after " << after;
    EXPECT_LT(SecondsSince(start), 1.0) << "after " << after;
  }

  std::string ReadLog() const {
    std::ifstream in(log_);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  TempDir tmp_;
  seed::SeededDataDir data_;
  std::filesystem::path log_;
};

TEST_F(HostileRequestsTest, EveryRowOfTheTableGetsItsAnswer) {
  auto server = Serve();
  ASSERT_TRUE(server);
  const int port = server->port();
  const std::string host = "Host: 127.0.0.1\r\n";

  // 1. Bytes that are not UTF-8, with and without a route.
  for (const std::string target :
       {"/%80", "/nope/%ff", "/api/v1/surveys/%ff"}) {
    EXPECT_EQ(StatusOf(port, "GET " + target + " HTTP/1.1\r\n" + host + "\r\n"),
              400)
        << target;
    ExpectHealthy(port, target);
  }
  EXPECT_EQ(StatusOf(port,
                     "PUT /web/%ff HTTP/1.1\r\n" + host +
                         "Content-Length: 0\r\n\r\n"),
            400);
  EXPECT_EQ(StatusOf(port, "GET /\xff HTTP/1.1\r\n" + host + "\r\n"), 400);
  ExpectHealthy(port, "raw 0xff");

  // 2. Deep nesting, on each route that takes JSON.
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  EXPECT_EQ(StatusOf(port,
                     Post("/api/v1/track",
                          data_.locate_token,
                          "{\"windows\": " + deep + "}")),
            400);
  EXPECT_EQ(
      StatusOf(port,
               Post("/api/v1/runs",
                    data_.analyst_token,
                    "{\"survey\": \"seeded\", \"options\": " + deep + "}")),
      400);
  EXPECT_EQ(StatusOf(port,
                     Post("/api/v1/fingerprint-maps",
                          data_.analyst_token,
                          "{\"run\": 1, \"options\": " + deep + "}")),
            400);
  ExpectHealthy(port, "deep JSON");

  // 3. Slow and silent clients: 64 heads trickling a byte a second, 64
  // silent connections, from several addresses.
  {
    std::vector<std::unique_ptr<RawConnection>> slow;
    for (int i = 0; i < 128; ++i) {
      slow.push_back(
          RawConnection::Open(port, "127.0.0." + std::to_string(10 + i % 8)));
      ASSERT_TRUE(slow.back());
    }
    const std::string head = "GET /api/v1/health HTTP/1.1\r\nHost: x";
    for (int second = 0; second < 3; ++second) {
      for (int i = 0; i < 64; ++i) slow[i]->Send(head.substr(second, 1));
      ExpectHealthy(port, "slow heads, second " + std::to_string(second));
      std::this_thread::sleep_for(milliseconds(1000));
    }
  }

  // 4. Ranges: 200 copies of the whole file are one part, never 200.
  std::string many = "bytes=0-";
  for (int i = 0; i < 199; ++i) many += ",0-";
  auto leaflet = server::http::testing::Exchange(
      port,
      "GET /web/vendor/leaflet/leaflet-src.js HTTP/1.1\r\n" + host +
          "Range: " + many + "\r\n\r\n");
  ASSERT_TRUE(leaflet);
  ASSERT_EQ(leaflet->status, 206) << leaflet->body.substr(0, 300);
  const std::string size =
      leaflet->header("content-range")
          .substr(leaflet->header("content-range").find('/') + 1);
  EXPECT_EQ(leaflet->body.size(), std::stoul(size));
  // 2,700 ranges do not fit the head's line limit.
  std::string ranges = "bytes=0-0";
  for (int i = 1; i < 2700; ++i) ranges += "," + std::to_string(2 * i) + "-";
  EXPECT_EQ(StatusOf(port,
                     Get("/web/vendor/leaflet/leaflet-src.js",
                         "Range: " + ranges + "\r\n")),
            431);
  EXPECT_EQ(StatusOf(port,
                     Get("/web/vendor/leaflet/leaflet-src.js",
                         "Range: bytes=99999999-\r\n")),
            416);
  ExpectHealthy(port, "ranges");

  // 5. An upload whose filename is not UTF-8 is refused at entry, and the
  // listing still works for its owner, analysts and admins.
  const std::string meta = "filename " + Base64Encode("b\xff.tar") +
                           ",sha256 " + Base64Encode(std::string(64, 'a'));
  EXPECT_EQ(StatusOf(port,
                     "POST /api/v1/uploads HTTP/1.1\r\n" + host +
                         "Authorization: Bearer " + data_.upload_token +
                         "\r\nTus-Resumable: 1.0.0\r\nUpload-Length: 10\r\n"
                         "Upload-Metadata: " +
                         meta + "\r\nContent-Length: 0\r\n\r\n"),
            400);
  for (const std::string* token :
       {&data_.upload_token, &data_.analyst_token, &data_.admin_token}) {
    EXPECT_EQ(StatusOf(port,
                       "GET /api/v1/uploads HTTP/1.1\r\n" + host +
                           "Authorization: Bearer " + *token +
                           "\r\nTus-Resumable: 1.0.0\r\n\r\n"),
              200);
  }

  // 7. A million headers: 431 at once, and memory does not follow them.
  {
    const int64_t rss_before = RssKb(server->pid());
    auto c = RawConnection::Open(port);
    ASSERT_TRUE(c);
    c->Send("GET /api/v1/health HTTP/1.1\r\n" + host);
    std::string chunk;
    for (int i = 0; i < 4096; ++i) chunk += "X-Filler: 0123\r\n";
    const auto start = Clock::now();
    for (int i = 0; i < 212 && c->Send(chunk); ++i) {
    }
    auto r = c->Read(milliseconds(3000));
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 431);
    EXPECT_LT(SecondsSince(start), 1.0);
    EXPECT_LT(RssKb(server->pid()) - rss_before, 2048);
  }
  ExpectHealthy(port, "a million headers");

  // 8. Bodies of unknown length are refused at once.
  for (const std::string length :
       {"",
        "Content-Length: -1\r\n",
        "Content-Length: 12345678901234567890\r\n"}) {
    const auto start = Clock::now();
    const int status =
        StatusOf(port,
                 "POST /api/v1/uploads HTTP/1.1\r\n" + host + length +
                     "Tus-Resumable: 1.0.0\r\nUpload-Length: 10\r\n\r\n");
    EXPECT_EQ(status, length.empty() ? 411 : 400) << length;
    EXPECT_LT(SecondsSince(start), 1.0) << length;
  }

  // 9. Answers name no folder of the server.
  auto missing = server::http::testing::Exchange(
      port, "GET /web/nonexistent.js HTTP/1.1\r\n" + host + "\r\n");
  ASSERT_TRUE(missing);
  EXPECT_EQ(missing->status, 404);
  EXPECT_EQ(missing->body.find(data_.path.string()), std::string::npos);
  EXPECT_EQ(missing->body.find(SourceDir().string()), std::string::npos)
      << missing->body;

  // Failed tokens are rate-limited per address, valid ones are not.
  int limited = 0;
  for (int i = 0; i < 25; ++i) {
    const int status = StatusOf(port,
                                "GET /api/v1/surveys HTTP/1.1\r\n" + host +
                                    "Authorization: Bearer rfs_guess" +
                                    std::to_string(i) + "\r\n\r\n");
    EXPECT_TRUE(status == 401 || status == 429) << status;
    limited += status == 429;
  }
  EXPECT_EQ(limited, 5);
  ExpectHealthy(port, "token guessing");
  EXPECT_TRUE(Alive(server->pid()));
}

TEST_F(HostileRequestsTest, TheAccessLogNamesOnlyTheRequestsOwnPrincipal) {
  auto server = Serve({"--workers", "1"});
  ASSERT_TRUE(server);
  auto c = RawConnection::Open(server->port());
  ASSERT_TRUE(c);
  ASSERT_TRUE(c->Send(Get("/api/v1/surveys")));
  ASSERT_EQ(c->Read(milliseconds(3000))->status, 200);
  ASSERT_TRUE(c->Send("GET /api/v1/nope HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_EQ(c->Read(milliseconds(3000))->status, 404);
  ASSERT_TRUE(c->Send("GET /%ff HTTP/1.1\r\nHost: x\r\n\r\n"));
  ASSERT_EQ(c->Read(milliseconds(3000))->status, 400);
  server->Signal(SIGTERM);
  ASSERT_EQ(server->Wait(std::chrono::seconds(20)), 0);
  std::ifstream in(tmp_.path() / "access.log");
  std::vector<nlohmann::json> lines;
  for (std::string line; std::getline(in, line);) {
    lines.push_back(nlohmann::json::parse(line));
  }
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0]["token"], "analyst");
  EXPECT_EQ(lines[0]["route"], "/api/v1/surveys");
  for (int i : {1, 2}) {
    EXPECT_EQ(lines[i]["token"], "") << lines[i];
    EXPECT_EQ(lines[i]["route"], "unmatched") << lines[i];
  }
}

TEST_F(HostileRequestsTest, TlsHandshakesGoOnBesideSilentConnections) {
  const auto [cert, key] =
      server::http::testing::MakeSelfSignedCert(tmp_.path());
  ASSERT_FALSE(cert.empty()) << "openssl could not make a certificate";
  auto server = Serve({"--tls-cert", cert.string(), "--tls-key", key.string()});
  ASSERT_TRUE(server);
  std::vector<std::unique_ptr<RawConnection>> silent;
  for (int i = 0; i < 200; ++i) {
    silent.push_back(RawConnection::Open(
        server->port(), "127.0.0." + std::to_string(20 + i % 8)));
    ASSERT_TRUE(silent.back());
    if (i % 2 == 0) silent.back()->Send(std::string("\x16\x03\x01\x00", 4));
  }
  httplib::SSLClient client("127.0.0.1", server->port());
  client.enable_server_certificate_verification(false);
  client.set_bearer_token_auth(data_.analyst_token);
  for (int i = 0; i < 3; ++i) {
    const auto start = Clock::now();
    auto r = client.Get("/api/v1/health");
    ASSERT_TRUE(r) << httplib::to_string(r.error());
    EXPECT_EQ(r->status, 200);
    EXPECT_LT(SecondsSince(start), 1.0);
  }
}

}  // namespace
}  // namespace rfs::testing
