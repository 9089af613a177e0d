// `rfsurvey serve` as systemd runs it: from a config file, telling a notify
// socket when it is ready, reloading on SIGHUP and stopping on SIGTERM; the
// config file refused at start with the key and its line; the example file
// documenting every flag.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <csignal>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>

#include "server/http/httplib_include.h"
#include "tests/testing/run_command.h"
#include "tests/testing/server_fixture.h"
#include "tests/testing/server_process.h"

namespace rfs {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCommand;

// The receiving end of $NOTIFY_SOCKET, as systemd holds it.
class NotifySocket {
 public:
  explicit NotifySocket(const fs::path& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  }
  ~NotifySocket() { ::close(fd_); }

  // The next datagram, or "" after `timeout`.
  std::string Next(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return "";
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    return n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
  }
  std::string env() const { return "NOTIFY_SOCKET=" + path_.string(); }

 private:
  fs::path path_;
  int fd_ = -1;
};

std::string CreateToken(const fs::path& data, const std::string& name) {
  auto r = RunCommand({testing::RfsurveyBinary().string(),
                       "token",
                       "create",
                       "--scope",
                       "analyst",
                       "--name",
                       name,
                       "--data",
                       data.string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  while (!r.out.empty() && r.out.back() == '\n') r.out.pop_back();
  return r.out;
}

TEST(ServiceTest, NotifiesReadyReloadsOnSighupAndStops) {
  testing::TempDir tmp;
  const fs::path data = tmp.path() / "data";
  const std::string token = CreateToken(data, "alice");
  const fs::path config = tmp.path() / "serve.toml";
  const auto write_config = [&](const std::string& level, int workers) {
    std::ofstream(config) << "# as /etc/rfsurvey/serve.toml would be\n"
                          << "data = \"" << data.string() << "\"\n"
                          << "listen = \"127.0.0.1:0\"\n"
                          << "log-level = \"" << level << "\"\n"
                          << "log-format = \"json\"\n"
                          << "access-log = \"off\"\n"
                          << "workers = " << workers << "\n";
  };
  write_config("info", 4);
  NotifySocket notify(tmp.path() / "notify.sock");
  const fs::path log = tmp.path() / "serve.log";
  auto server =
      testing::ServerProcess::Launch({testing::RfsurveyBinary().string(),
                                      "serve",
                                      "--config",
                                      config.string()},
                                     log,
                                     {notify.env()});
  ASSERT_NE(server, nullptr) << testing::ReadFile(log);
  const std::string ready = notify.Next(std::chrono::seconds(10));
  EXPECT_THAT(ready, HasSubstr("READY=1"));
  EXPECT_THAT(ready, HasSubstr("STATUS=serving " + server->url()));

  auto client = httplib::Client(server->url());
  client.set_bearer_token_auth(token);
  ASSERT_EQ(client.Get("/api/v1/surveys")->status, 200);  // Now cached.
  auto r = RunCommand({testing::RfsurveyBinary().string(),
                       "token",
                       "revoke",
                       "alice",
                       "--data",
                       data.string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  write_config("debug", 8);
  server->Signal(SIGHUP);
  EXPECT_THAT(notify.Next(std::chrono::seconds(10)), HasSubstr("RELOADING=1"));
  EXPECT_THAT(notify.Next(std::chrono::seconds(10)), HasSubstr("READY=1"));
  // The cache is gone: the revoked token fails at once, not after its
  // second in the cache.
  EXPECT_EQ(client.Get("/api/v1/surveys")->status, 401);

  server->Signal(SIGTERM);
  EXPECT_THAT(notify.Next(std::chrono::seconds(10)), HasSubstr("STOPPING=1"));
  EXPECT_EQ(server->Wait(std::chrono::seconds(20)), 0);

  // Every line of the server log is one JSON object (log-format json).
  std::istringstream lines(testing::ReadFile(log));
  std::vector<nlohmann::json> entries;
  for (std::string line; std::getline(lines, line);) {
    auto j = nlohmann::json::parse(line, nullptr, false);
    ASSERT_TRUE(j.is_object()) << line;
    ASSERT_TRUE(j.contains("ts") && j.contains("level") && j.contains("msg"))
        << line;
    entries.push_back(j);
  }
  const auto logged = [&](const std::string& level, const std::string& text) {
    for (const auto& e : entries) {
      if (e["level"] == level &&
          e["msg"].get<std::string>().find(text) != std::string::npos) {
        return true;
      }
    }
    return false;
  };
  EXPECT_TRUE(logged("info", "SIGHUP: token cache cleared; log level debug"));
  EXPECT_TRUE(logged("warning", "SIGHUP: workers changed"));
  EXPECT_TRUE(logged("info", "stopped"));
}

// Starts serve with `args` and expects it to refuse them: exit 3 and `what`
// on stderr.
void ExpectRefused(const std::vector<std::string>& args,
                   const std::string& what) {
  std::vector<std::string> argv = {testing::RfsurveyBinary().string()};
  argv.insert(argv.end(), args.begin(), args.end());
  auto r = RunCommand(argv, std::chrono::seconds(20));
  EXPECT_EQ(r.exit_code, 3) << r.out << r.err;
  EXPECT_THAT(r.err, HasSubstr(what));
}

TEST(ServiceTest, ConfigFileIsRefusedAtStartWithTheKeyAndItsLine) {
  testing::TempDir tmp;
  const fs::path config = tmp.path() / "serve.toml";
  const std::string data = (tmp.path() / "data").string();
  const auto write = [&](const std::string& body) {
    std::ofstream(config) << "data = \"" << data << "\"\n"
                          << "listen = \"127.0.0.1:0\"\n"
                          << body;
  };
  const std::string file = config.string();
  for (const std::string verb : {"serve", "check"}) {
    std::vector<std::string> args = {"serve", "--config", file};
    if (verb == "check") args = {"config", "check", file};
    write("head-timeout = 0.01\n");
    ExpectRefused(args, file + ":3: head-timeout: --head-timeout: Value 0.01");
    write("\nhead_timeout = 3\n");
    ExpectRefused(args,
                  file +
                      ":4: head_timeout: unknown key; did you mean "
                      "head-timeout?");
    write("workers = \"many\"\n");
    ExpectRefused(args, file + ":3: workers");
    write("access-log = 5\n");
    ExpectRefused(args, file + ":3: access-log: expects a string");
    write("listen = \"127.0.0.1:9\"\n");  // A key given twice.
    ExpectRefused(
        args, file + ":3: Error while parsing key-value pair: cannot redefine");
    write("trusted-proxy = \"10.0.0.1\"\nmax-upload-bytes = [1, 2]\n");
    ExpectRefused(args, file + ":4: max-upload-bytes: takes one value");
    write("[tls]\ncert = \"x.pem\"\n");
    ExpectRefused(args, file + ":3: tls: a table");
    write("log-level = \"loud\"\n");
    ExpectRefused(args, file + ":3: log-level");
    write("tls-cert = \"" + (tmp.path() / "none.pem").string() + "\"\n");
    ExpectRefused(args, file + ":3: tls-cert: --tls-cert: File does not exist");
    write("workers = = 3\n");
    ExpectRefused(args, file + ":3: Error while parsing");
  }
  std::ofstream(config) << "listen = \"127.0.0.1:0\"\n";
  ExpectRefused({"serve", "--config", file}, "give the data directory");

  // A flag wins over its key: the file's bad value is never used.
  write("head-timeout = 0.01\nworkers = 2\n");
  const fs::path log = tmp.path() / "serve.log";
  auto server =
      testing::ServerProcess::Launch({testing::RfsurveyBinary().string(),
                                      "serve",
                                      "--config",
                                      file,
                                      "--head-timeout",
                                      "5"},
                                     log);
  ASSERT_NE(server, nullptr) << testing::ReadFile(log);
  EXPECT_THAT(testing::ReadFile(log), HasSubstr("(2 HTTP workers"));
  server->Signal(SIGTERM);
  EXPECT_EQ(server->Wait(std::chrono::seconds(20)), 0);
}

TEST(ServiceTest, ExampleConfigDocumentsEveryFlagOfServe) {
  auto help =
      RunCommand({testing::RfsurveyBinary().string(), "serve", "--help"});
  ASSERT_EQ(help.exit_code, 0);
  std::set<std::string> flags;
  const std::regex flag(R"(\s--([a-z][a-z-]+))");
  for (auto it = std::sregex_iterator(help.out.begin(), help.out.end(), flag);
       it != std::sregex_iterator();
       ++it) {
    flags.insert((*it)[1]);
  }
  flags.erase("help");
  flags.erase("config");
  EXPECT_GT(flags.size(), 25u);
  for (const char* f : {"max-connections-per-address",
                        "trusted-proxy",
                        "head-timeout",
                        "min-body-rate",
                        "write-timeout",
                        "tls-cert",
                        "tile-cache-mb",
                        "log-format"}) {
    EXPECT_TRUE(flags.contains(f)) << f;
  }
  auto example =
      RunCommand({testing::RfsurveyBinary().string(), "config", "example"});
  ASSERT_EQ(example.exit_code, 0) << example.err;
  for (const std::string& f : flags) {
    EXPECT_THAT(example.out, HasSubstr("\n# " + f + " =")) << f;
  }
  EXPECT_THAT(example.out, HasSubstr("\n# head-timeout = 10\n"));
  EXPECT_THAT(example.out, HasSubstr("\n# listen = \"127.0.0.1:8080\"\n"));
  // The file the package installs: the example with the service's data
  // directory set, and it checks out.
  const fs::path shipped = testing::BinaryDir() / "packaging" / "serve.toml";
  auto service = RunCommand({testing::RfsurveyBinary().string(),
                             "config",
                             "example",
                             "--data",
                             "/var/lib/rfsurvey"});
  EXPECT_EQ(testing::ReadFile(shipped), service.out);
  EXPECT_THAT(service.out, HasSubstr("\ndata = \"/var/lib/rfsurvey\"\n"));
  auto check = RunCommand({testing::RfsurveyBinary().string(),
                           "config",
                           "check",
                           shipped.string()});
  EXPECT_EQ(check.exit_code, 0) << check.err;
  EXPECT_THAT(check.out,
              HasSubstr("ok (1 keys; database sqlite:/var/lib/rfsurvey/"
                        "rfsurvey.db, objects file:/var/lib/rfsurvey/frames"));
}

}  // namespace
}  // namespace rfs
