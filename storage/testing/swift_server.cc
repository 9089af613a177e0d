#include "storage/testing/swift_server.h"

#include <arpa/inet.h>
#include <curl/curl.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>

namespace rfs::storage::testing {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr auto kStopGrace = std::chrono::seconds(5);

// The binaries the server needs and the Debian packages that hold them.
constexpr std::pair<const char*, const char*> kBinaries[] = {
    {"memcached", "memcached"},
    {"swift-ring-builder", "swift"},
    {"swift-account-server", "swift-account"},
    {"swift-container-server", "swift-container"},
    {"swift-object-server", "swift-object"},
    {"swift-proxy-server", "swift-proxy"},
};

// The rings of the account, container and object servers (argv: folder and
// their three ports): swift-ring-builder's create (2^6 partitions, one
// replica), add (the one device) and rebalance, run by its own main() in one
// interpreter, since each of its nine runs as a process costs 0.4 s of CPU.
// Its exit code 1 means "done, with warnings".
constexpr char kRingScript[] = R"(
import sys
from swift.cli.ringbuilder import main
folder, ports = sys.argv[1], sys.argv[2:]
for kind, port in zip(("account", "container", "object"), ports):
    builder = "%s/%s.builder" % (folder, kind)
    for step in (["create", "6", "1", "1"],
                 ["add", "r1z1-127.0.0.1:%s/d1" % port, "1"],
                 ["rebalance"]):
        try:
            main(["swift-ring-builder", builder] + step)
        except SystemExit as e:
            if e.code not in (None, 0, 1):
                sys.exit("swift-ring-builder %s %s: exit %s" % (kind, step[0], e.code))
)";

// The full path of `name` on PATH, or "".
std::string FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return "";
}

// `count` distinct free loopback ports: each is bound to port 0 and read
// back, all sockets held until every port is chosen, then closed for the
// servers to bind. Another process could take one in between; Start then
// fails naming the server that could not bind.
StatusOr<std::vector<int>> PickFreePorts(int count) {
  std::vector<int> fds, ports;
  Status status;
  for (int i = 0; i < count && status.ok(); ++i) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof(addr);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), len) != 0 ||
        ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
      status = FailedPreconditionError("cannot bind a loopback port");
    } else {
      ports.push_back(ntohs(addr.sin_port));
    }
    if (fd >= 0) fds.push_back(fd);
  }
  for (const int fd : fds) ::close(fd);
  if (!status.ok()) return status;
  return ports;
}

bool PortAcceptsConnections(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(port));
  const bool ok =
      ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  ::close(fd);
  return ok;
}

std::string LogTail(const fs::path& log) {
  std::ifstream in(log, std::ios::binary);
  const std::string text((std::istreambuf_iterator<char>(in)),
                         std::istreambuf_iterator<char>());
  return text.size() > 2000 ? text.substr(text.size() - 2000) : text;
}

// Whether the child has exited (and is then reaped).
bool Exited(pid_t pid) {
  int status = 0;
  return ::waitpid(pid, &status, WNOHANG) == pid;
}

// SIGTERM, SIGKILL after the grace time, and reap.
void Stop(pid_t& pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGTERM);
  const auto deadline = Clock::now() + kStopGrace;
  while (!Exited(pid)) {
    if (Clock::now() >= deadline) {
      ::kill(pid, SIGKILL);
      int status = 0;
      ::waitpid(pid, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pid = -1;
}

// Runs argv to completion; its output goes to `log`.
int RunToCompletion(const std::vector<std::string>& argv, const fs::path& log) {
  const std::string exec_failed = "cannot execute " + argv[0] + "\n";
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (out >= 0) {
      ::dup2(out, STDOUT_FILENO);
      ::dup2(out, STDERR_FILENO);
    }
    ::execv(args[0], args.data());
    (void)!::write(STDERR_FILENO, exec_failed.data(), exec_failed.size());
    ::_exit(127);
  }
  if (pid < 0) return -1;
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

void WriteFile(const fs::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

// The [DEFAULT] section every server shares: loopback, one process (no
// workers), no syslog.
std::string DefaultSection(int port,
                           const std::string& user,
                           const fs::path& dir) {
  return "[DEFAULT]\nbind_ip = 127.0.0.1\nbind_port = " + std::to_string(port) +
         "\nworkers = 0\nuser = " + user + "\nswift_dir = " + dir.string() +
         "\nlog_address = /dev/null\n";
}

std::string ServerConf(const std::string& kind,
                       int port,
                       const std::string& user,
                       const fs::path& dir) {
  std::ostringstream c;
  c << DefaultSection(port, user, dir) << "devices = " << (dir / "srv").string()
    << "\nmount_check = false\n\n"
    << "[pipeline:main]\npipeline = " << kind << "-server\n\n"
    << "[app:" << kind << "-server]\nuse = egg:swift#" << kind << "\n";
  return c.str();
}

std::string ProxyConf(int port,
                      int memcached_port,
                      const std::string& user,
                      const fs::path& dir) {
  std::ostringstream c;
  c << DefaultSection(port, user, dir) << "\n"
    << "[pipeline:main]\npipeline = catch_errors gatekeeper healthcheck "
       "proxy-logging cache listing_formats s3api tempauth copy slo dlo "
       "proxy-logging proxy-server\n\n"
    // A node that failed 10 times is otherwise skipped for 60 s: the
    // restarted object server would stay unused after an outage test.
    << "[app:proxy-server]\nuse = egg:swift#proxy\naccount_autocreate = "
       "true\nerror_suppression_limit = 1000000\n\n"
    << "[filter:cache]\nuse = egg:swift#memcache\nmemcache_servers = "
       "127.0.0.1:"
    << memcached_port << "\n\n"
    << "[filter:s3api]\nuse = egg:swift#s3api\nlocation = "
    << SwiftServer::kRegion << "\n\n"
    << "[filter:tempauth]\nuse = egg:swift#tempauth\nuser_test_tester = "
       "testing .admin\n\n"
    << "[filter:proxy-logging]\nuse = egg:swift#proxy_logging\n\n";
  for (const char* filter : {"catch_errors",
                             "gatekeeper",
                             "healthcheck",
                             "listing_formats",
                             "copy",
                             "slo",
                             "dlo"}) {
    c << "[filter:" << filter << "]\nuse = egg:swift#" << filter << "\n\n";
  }
  return c.str();
}

size_t AppendToString(char* data, size_t size, size_t count, void* user) {
  static_cast<std::string*>(user)->append(data, size * count);
  return size * count;
}

// The body of an unsigned GET, or "" when it fails.
std::string HttpGet(const std::string& url) {
  CURL* curl = curl_easy_init();
  if (curl == nullptr) return "";
  std::string body;
  curl_easy_setopt(curl, CURLOPT_URL, url.c_str());
  curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
  curl_easy_setopt(curl, CURLOPT_TIMEOUT_MS, 2000L);
  curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, AppendToString);
  curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
  const CURLcode code = curl_easy_perform(curl);
  curl_easy_cleanup(curl);
  return code == CURLE_OK ? body : "";
}

}  // namespace

StatusOr<std::unique_ptr<SwiftServer>> SwiftServer::Start(double timeout_s) {
  for (const auto& [binary, package] : kBinaries) {
    if (FindOnPath(binary).empty())
      return FailedPreconditionError(
          std::string(binary) + " is not on PATH: install the Debian package " +
          package + " (scripts/install-deps)");
  }
  auto server = std::unique_ptr<SwiftServer>(new SwiftServer());
  const passwd* pw = ::getpwuid(::geteuid());
  if (pw == nullptr) return FailedPreconditionError("no name for this user");
  server->user_ = pw->pw_name;
  RFS_ASSIGN_OR_RETURN(const std::vector<int> ports, PickFreePorts(5));
  server->memcached_port_ = ports[0];
  server->account_port_ = ports[1];
  server->container_port_ = ports[2];
  server->object_port_ = ports[3];
  server->proxy_port_ = ports[4];
  RFS_RETURN_IF_ERROR(server->WriteConfiguration());
  const std::string mport = std::to_string(server->memcached_port_);
  RFS_RETURN_IF_ERROR(server->Launch("memcached",
                                     {FindOnPath("memcached"),
                                      "-u",
                                      server->user_,
                                      "-l",
                                      "127.0.0.1",
                                      "-p",
                                      mport,
                                      "-U",
                                      "0"},
                                     server->memcached_));
  RFS_RETURN_IF_ERROR(server->Launch(
      "account", server->ServerArgv("account"), server->account_));
  RFS_RETURN_IF_ERROR(server->Launch(
      "container", server->ServerArgv("container"), server->container_));
  RFS_RETURN_IF_ERROR(
      server->Launch("object", server->ServerArgv("object"), server->object_));
  RFS_RETURN_IF_ERROR(
      server->Launch("proxy", server->ServerArgv("proxy"), server->proxy_));
  const auto start = Clock::now();
  for (auto [child, port] : {std::pair{&server->memcached_, ports[0]},
                             std::pair{&server->account_, ports[1]},
                             std::pair{&server->container_, ports[2]},
                             std::pair{&server->object_, ports[3]}}) {
    RFS_RETURN_IF_ERROR(server->WaitForPort(*child, port, timeout_s));
  }
  const double spent_s =
      std::chrono::duration<double>(Clock::now() - start).count();
  RFS_RETURN_IF_ERROR(server->WaitForProxy(timeout_s - spent_s));
  return server;
}

SwiftServer::~SwiftServer() {
  // The proxy first, so that nothing is still talking to the others.
  for (Child* child : {&proxy_, &object_, &container_, &account_, &memcached_})
    Stop(child->pid);
}

Status SwiftServer::WriteConfiguration() {
  const fs::path dir = dir_.path();
  std::error_code ec;
  fs::create_directories(dir / "srv" / "d1", ec);
  if (ec)
    return FailedPreconditionError("mkdir: " + ec.message(), dir.string());
  WriteFile(dir / "swift.conf",
            "[swift-hash]\nswift_hash_path_suffix = rfs-test\n"
            "swift_hash_path_prefix = rfs-test\n\n"
            "[storage-policy:0]\nname = Policy-0\ndefault = yes\n");
  for (auto [kind, port] : {std::pair{"account", account_port_},
                            std::pair{"container", container_port_},
                            std::pair{"object", object_port_}}) {
    WriteFile(dir / (std::string(kind) + "-server.conf"),
              ServerConf(kind, port, user_, dir));
  }
  RFS_RETURN_IF_ERROR(BuildRings());
  WriteFile(dir / "proxy-server.conf",
            ProxyConf(proxy_port_, memcached_port_, user_, dir));
  return Status::Ok();
}

Status SwiftServer::BuildRings() {
  // swift-ring-builder's own interpreter, from its first line.
  std::ifstream tool(FindOnPath("swift-ring-builder"));
  std::string shebang;
  std::getline(tool, shebang);
  if (!shebang.starts_with("#!"))
    return FailedPreconditionError("swift-ring-builder is not a script");
  const size_t start = shebang.find_first_not_of(' ', 2);
  const std::string python =
      shebang.substr(start, shebang.find(' ', start) - start);
  const fs::path log = dir_.path() / "rings.log";
  const int code = RunToCompletion({python,
                                    "-c",
                                    kRingScript,
                                    dir_.path().string(),
                                    std::to_string(account_port_),
                                    std::to_string(container_port_),
                                    std::to_string(object_port_)},
                                   log);
  if (code != 0)
    return FailedPreconditionError("building the rings failed (exit " +
                                   std::to_string(code) + "): " + LogTail(log));
  for (const char* kind : {"account", "container", "object"}) {
    if (!fs::exists(dir_.path() / (std::string(kind) + ".ring.gz")))
      return FailedPreconditionError(std::string("no ") + kind +
                                     ".ring.gz was written: " + LogTail(log));
  }
  return Status::Ok();
}

std::vector<std::string> SwiftServer::ServerArgv(
    const std::string& kind) const {
  return {FindOnPath("swift-" + kind + "-server"),
          (dir_.path() / (kind + "-server.conf")).string()};
}

Status SwiftServer::Launch(const std::string& name,
                           const std::vector<std::string>& argv,
                           Child& child) {
  child.name = name;
  child.log = dir_.path() / (name + ".log");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const std::string exec_failed = "cannot execute " + argv[0] + "\n";
  const pid_t pid = ::fork();
  if (pid == 0) {
    // Dies with the thread that started it, even if the test crashes.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(1);
    const int out =
        ::open(child.log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (out >= 0) {
      ::dup2(out, STDOUT_FILENO);
      ::dup2(out, STDERR_FILENO);
    }
    const int in = ::open("/dev/null", O_RDONLY);
    if (in >= 0) ::dup2(in, STDIN_FILENO);
    ::execv(args[0], args.data());
    (void)!::write(STDERR_FILENO, exec_failed.data(), exec_failed.size());
    ::_exit(127);
  }
  if (pid < 0) return FailedPreconditionError("fork failed for " + name);
  child.pid = pid;
  return Status::Ok();
}

Status SwiftServer::WaitForPort(const Child& child,
                                int port,
                                double timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(timeout_s));
  while (!PortAcceptsConnections(port)) {
    if (Exited(child.pid))
      return FailedPreconditionError("Swift's " + child.name +
                                     " exited at start: " + LogTail(child.log));
    if (Clock::now() >= deadline)
      return FailedPreconditionError(
          "Swift's " + child.name + " did not listen on port " +
          std::to_string(port) + " within " + std::to_string(timeout_s) +
          " s: " + LogTail(child.log));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return Status::Ok();
}

Status SwiftServer::WaitForProxy(double timeout_s) {
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(timeout_s));
  while (HttpGet(endpoint_url() + "/healthcheck") != "OK") {
    if (Exited(proxy_.pid))
      return FailedPreconditionError("Swift's proxy exited at start: " +
                                     LogTail(proxy_.log));
    if (Clock::now() >= deadline)
      return FailedPreconditionError(
          "Swift's proxy did not answer /healthcheck: " + LogTail(proxy_.log));
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // The account is created on the first signed request; the client's retries
  // ride out the first answers of servers still warming up.
  const Status bucket = CreateBucket("rfs-swift-ready");
  if (!bucket.ok() && bucket.code() != StatusCode::kAlreadyExists)
    return FailedPreconditionError(
        "Swift answers /healthcheck but a signed bucket PUT failed: " +
        bucket.ToString() + "; proxy log: " + LogTail(proxy_.log));
  return Status::Ok();
}

std::string SwiftServer::endpoint_url() const {
  return "http://127.0.0.1:" + std::to_string(proxy_port_);
}

S3ClientOptions SwiftServer::ClientOptions(const std::string& bucket) const {
  S3ClientOptions options;
  options.endpoint_url = endpoint_url();
  options.region = kRegion;
  options.bucket = bucket;
  options.credentials = {kAccessKey, kSecret};
  return options;
}

Status SwiftServer::CreateBucket(const std::string& bucket) const {
  RFS_ASSIGN_OR_RETURN(std::unique_ptr<S3Client> client,
                       S3Client::Create(ClientOptions(bucket)));
  return client->CreateBucket();
}

Status SwiftServer::StopObjectServer() {
  Stop(object_.pid);
  return Status::Ok();
}

Status SwiftServer::StartObjectServer() {
  if (object_.pid > 0) return FailedPreconditionError("object server runs");
  RFS_RETURN_IF_ERROR(Launch("object", ServerArgv("object"), object_));
  return WaitForPort(object_, object_port_, 60);
}

}  // namespace rfs::storage::testing
