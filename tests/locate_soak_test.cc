// A minute of /locate load at 50 keep-alive connections against a real
// `rfsurvey serve`, with hostile requests mixed in (bytes that are not
// UTF-8, deep JSON, overlapping ranges, huge heads, trickling and silent
// clients, unknown tokens, bodies of unknown length): the server must not
// crash, every valid request must get the answer it gets alone, and the
// server's memory must stop growing once it is warm.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <mutex>
#include <thread>

#include "core/testing/test_env.h"
#include "server/http/httplib_include.h"
#include "server/http/testing/raw_http.h"
#include "server/testing/seeded_data_dir.h"
#include "tests/testing/server_process.h"

namespace rfs::testing {
namespace {

using server::http::testing::RawConnection;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr int kConnections = 50;
constexpr auto kSoak = std::chrono::seconds(60);
constexpr auto kWarm = std::chrono::seconds(10);

int64_t RssKb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stoll(line.substr(6));
  }
  return -1;
}

// One round of hostile requests, each on a new connection.
void HostileRound(int port, const std::string& locate_token, int round) {
  const std::string host = "Host: 127.0.0.1\r\n";
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  std::string ranges = "bytes=0-";
  for (int i = 0; i < 199; ++i) ranges += ",0-";
  std::string huge = "GET /api/v1/health HTTP/1.1\r\n" + host;
  for (int i = 0; i < 20000; ++i) huge += "X-Filler: 0123\r\n";
  const std::vector<std::string> requests = {
      "GET /%80 HTTP/1.1\r\n" + host + "\r\n",
      "GET /nope/%ff HTTP/1.1\r\n" + host + "\r\n",
      "POST /api/v1/track HTTP/1.1\r\n" + host + "Authorization: Bearer " +
          locate_token +
          "\r\nContent-Type: application/json\r\nContent-Length: " +
          std::to_string(deep.size() + 13) + "\r\n\r\n{\"windows\": " + deep +
          "}",
      "GET /web/vendor/leaflet/leaflet-src.js HTTP/1.1\r\n" + host +
          "Range: " + ranges + "\r\n\r\n",
      huge,
      "POST /api/v1/uploads HTTP/1.1\r\n" + host + "\r\n",
      "GET /web/nonexistent.js HTTP/1.1\r\n" + host + "\r\n",
      "GET /api/v1/surveys HTTP/1.1\r\n" + host +
          "Authorization: Bearer rfs_guess" + std::to_string(round) +
          "\r\n\r\n",
  };
  for (const std::string& r : requests) {
    (void)server::http::testing::Exchange(port, r, milliseconds(5000));
  }
  // Clients that trickle or say nothing, left for the server to time out.
  for (int i = 0; i < 8; ++i) {
    auto c = RawConnection::Open(port, "127.0.0." + std::to_string(40 + i));
    if (c) c->Send("GET /api/v1/health HTTP/1.1\r\nHo");
  }
}

TEST(LocateSoakTest, AMinuteOfLoadWithHostileRequestsMixedIn) {
  TempDir tmp;
  auto data = server::testing::SeedDataDir(tmp.path() / "data", {500});
  ASSERT_TRUE(data.ok()) << data.status();
  auto server =
      ServerProcess::Start(data->path,
                           0,
                           {"--job-workers", "0", "--access-log", "off"},
                           tmp.path() / "serve.log");
  ASSERT_TRUE(server);
  const int port = server->port();

  // What each query window gets alone: the answer every later one must equal.
  const auto windows = server::testing::QueryWindows(data->radio, 64, 23);
  std::vector<std::string> bodies, expected;
  {
    httplib::Client c("127.0.0.1", port);
    c.set_bearer_token_auth(data->locate_token);
    for (const auto& w : windows) {
      bodies.push_back(server::testing::LocateBody(data->map_ids[0], w));
      auto r = c.Post("/api/v1/locate", bodies.back(), "application/json");
      ASSERT_TRUE(r && r->status == 200);
      expected.push_back(r->body);
    }
  }

  std::atomic<bool> stop{false};
  std::atomic<int64_t> ok{0}, wrong{0}, failed{0};
  std::vector<std::thread> clients;
  for (int k = 0; k < kConnections; ++k) {
    clients.emplace_back([&, k] {
      httplib::Client c("127.0.0.1", port);
      c.set_bearer_token_auth(data->locate_token);
      c.set_keep_alive(true);
      c.set_tcp_nodelay(true);
      for (size_t i = k; !stop; i += kConnections) {
        const size_t q = i % bodies.size();
        auto r = c.Post("/api/v1/locate", bodies[q], "application/json");
        if (!r || r->status != 200) {
          ++failed;
        } else if (r->body != expected[q]) {
          ++wrong;
        } else {
          ++ok;
        }
      }
    });
  }
  std::thread hostile([&] {
    for (int round = 0; !stop; ++round)
      HostileRound(port, data->locate_token, round);
  });

  const auto start = Clock::now();
  int64_t warm_rss = -1, peak_rss = -1;
  while (Clock::now() - start < kSoak) {
    std::this_thread::sleep_for(milliseconds(500));
    const int64_t rss = RssKb(server->pid());
    ASSERT_GT(rss, 0) << "the server is gone";
    if (Clock::now() - start >= kWarm) {
      if (warm_rss < 0) warm_rss = rss;
      peak_rss = std::max(peak_rss, rss);
    }
  }
  stop = true;
  for (auto& t : clients) t.join();
  hostile.join();

  int status = 0;
  EXPECT_EQ(::waitpid(server->pid(), &status, WNOHANG), 0)
      << "the server exited";
  std::printf(
      "soak: %lld answers right, %lld wrong, %lld failed in %lld s; "
      "RSS %lld kB at %lld s, peak %lld kB after\n",
      static_cast<long long>(ok.load()),
      static_cast<long long>(wrong.load()),
      static_cast<long long>(failed.load()),
      static_cast<long long>(kSoak.count()),
      static_cast<long long>(warm_rss),
      static_cast<long long>(kWarm.count()),
      static_cast<long long>(peak_rss));
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(failed, 0);
  EXPECT_GT(ok, 10'000);
  EXPECT_LT(peak_rss, warm_rss * 11 / 10);
}

}  // namespace
}  // namespace rfs::testing
