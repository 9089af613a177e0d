#include "storage/testing/postgres_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <grp.h>
#include <libpq-fe.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

namespace rfs::storage::testing {
namespace {

using std::chrono::steady_clock;

std::filesystem::path FindBindir() {
  if (const char* env = std::getenv("RFS_PG_BINDIR"); env != nullptr && *env)
    return env;
  std::string out;
  if (FILE* p = ::popen("pg_config --bindir 2>/dev/null", "r"); p != nullptr) {
    char buf[512];
    while (std::fgets(buf, sizeof(buf), p) != nullptr) out += buf;
    ::pclose(p);
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' '))
    out.pop_back();
  return out.empty() ? std::filesystem::path("/usr/lib/postgresql/15/bin")
                     : std::filesystem::path(out);
}

// A loopback port nothing listens on now: bind port 0 and read it back.
StatusOr<int> FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return IoError("socket() failed");
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  const bool ok =
      ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0;
  ::close(fd);
  if (!ok) return IoError("could not bind a loopback port");
  return static_cast<int>(ntohs(addr.sin_port));
}

// PostgreSQL refuses to run as root: then its processes run as nobody.
struct RunAs {
  bool drop = false;
  uid_t uid = 0;
  gid_t gid = 0;
};

StatusOr<RunAs> Unprivileged() {
  if (::geteuid() != 0) return RunAs{};
  const passwd* pw = ::getpwnam("nobody");
  if (pw == nullptr) return FailedPreconditionError("no user 'nobody'");
  const group* gr = ::getgrnam("nogroup");
  return RunAs{true, pw->pw_uid, gr != nullptr ? gr->gr_gid : pw->pw_gid};
}

// Forks and execs `argv` with stdout and stderr appended to `log`; the child
// drops to `as` and, with `die_with_parent`, gets SIGQUIT when this process
// dies (set after the credentials change, which would clear it).
StatusOr<pid_t> Spawn(const std::vector<std::string>& argv,
                      const std::filesystem::path& log,
                      const RunAs& as,
                      bool die_with_parent) {
  std::vector<char*> args;
  for (const std::string& a : argv)
    args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) return IoError("fork() failed");
  if (pid > 0) return pid;
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  if (fd >= 0) {
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::close(fd);
  }
  if (as.drop && (::setgroups(0, nullptr) != 0 || ::setgid(as.gid) != 0 ||
                  ::setuid(as.uid) != 0)) {
    std::perror("dropping to nobody");
    ::_exit(126);
  }
  if (die_with_parent) {
    ::prctl(PR_SET_PDEATHSIG, SIGQUIT);
    if (::getppid() != parent) ::_exit(1);  // The parent died already.
  }
  ::execv(args[0], args.data());
  std::perror(args[0]);
  ::_exit(127);
}

std::string Tail(const std::filesystem::path& log) {
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  return text.size() > 1500 ? "..." + text.substr(text.size() - 1500) : text;
}

}  // namespace

StatusOr<std::unique_ptr<PostgresServer>> PostgresServer::Start() {
  std::unique_ptr<PostgresServer> server(new PostgresServer());
  server->bindir_ = FindBindir();
  if (!std::filesystem::exists(server->bindir_ / "postgres")) {
    return FailedPreconditionError(
        "no PostgreSQL server binaries in " + server->bindir_.string() +
        " (scripts/install-deps installs postgresql-15)");
  }
  char tmpl[] = "/tmp/rfs-pg-XXXXXX";
  if (::mkdtemp(tmpl) == nullptr)
    return IoError("mkdtemp failed for the PostgreSQL test server");
  server->dir_ = tmpl;
  RFS_ASSIGN_OR_RETURN(const RunAs as, Unprivileged());
  if (as.drop && ::chown(tmpl, as.uid, as.gid) != 0)
    return IoError("cannot chown the PostgreSQL test folder", tmpl);
  const std::filesystem::path log = server->dir_ / "initdb.log";
  RFS_ASSIGN_OR_RETURN(const pid_t initdb,
                       Spawn({(server->bindir_ / "initdb").string(),
                              "-D",
                              (server->dir_ / "data").string(),
                              "-U",
                              "rfs",
                              "--auth=trust",
                              "-E",
                              "UTF8",
                              "--no-sync",
                              "--no-instructions"},
                             log,
                             as,
                             /*die_with_parent=*/false));
  int wstatus = 0;
  ::waitpid(initdb, &wstatus, 0);
  if (!WIFEXITED(wstatus) || WEXITSTATUS(wstatus) != 0)
    return FailedPreconditionError("initdb failed:\n" + Tail(log));
  // A port found free may be taken before the server binds it: try again.
  Status launched;
  for (int attempt = 0; attempt < 3; ++attempt) {
    launched = server->Launch();
    if (launched.ok()) return server;
  }
  return launched;
}

Status PostgresServer::Launch() {
  RFS_ASSIGN_OR_RETURN(port_, FreePort());
  RFS_ASSIGN_OR_RETURN(const RunAs as, Unprivileged());
  const std::filesystem::path log = dir_ / "server.log";
  RFS_ASSIGN_OR_RETURN(pid_,
                       Spawn({(bindir_ / "postgres").string(),
                              "-D",
                              (dir_ / "data").string(),
                              "-k",
                              dir_.string(),
                              "-p",
                              std::to_string(port_),
                              "-c",
                              "listen_addresses=127.0.0.1",
                              "-c",
                              "fsync=off",
                              "-c",
                              "full_page_writes=off"},
                             log,
                             as,
                             /*die_with_parent=*/true));
  const std::string ping = "host=127.0.0.1 port=" + std::to_string(port_) +
                           " user=rfs dbname=postgres connect_timeout=2";
  const auto deadline = steady_clock::now() + std::chrono::seconds(60);
  while (steady_clock::now() < deadline) {
    if (PQping(ping.c_str()) == PQPING_OK) return Status::Ok();
    int wstatus = 0;
    if (::waitpid(pid_, &wstatus, WNOHANG) == pid_) {
      pid_ = -1;
      return FailedPreconditionError("the PostgreSQL test server exited:\n" +
                                     Tail(log));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  (void)Stop();
  return FailedPreconditionError(
      "the PostgreSQL test server did not accept connections in 60 s:\n" +
      Tail(log));
}

// Fast shutdown (SIGINT): sessions are ended, no checkpoint wait for
// clients. SIGKILL if it is still there after 30 s.
Status PostgresServer::Stop() {
  if (pid_ <= 0) return Status::Ok();
  ::kill(pid_, SIGINT);
  const auto deadline = steady_clock::now() + std::chrono::seconds(30);
  int wstatus = 0;
  while (::waitpid(pid_, &wstatus, WNOHANG) == 0) {
    if (steady_clock::now() > deadline) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &wstatus, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  pid_ = -1;
  return Status::Ok();
}

PostgresServer::~PostgresServer() {
  (void)Stop();
  std::error_code ec;
  if (!dir_.empty()) std::filesystem::remove_all(dir_, ec);
}

std::string PostgresServer::Url(std::string_view database) const {
  return "postgresql://rfs@127.0.0.1:" + std::to_string(port_) + "/" +
         std::string(database);
}

StatusOr<std::string> PostgresServer::CreateDatabase(std::string_view name) {
  std::string db;
  for (char c : name.substr(0, 40)) {
    db += std::isalnum(static_cast<unsigned char>(c))
              ? static_cast<char>(std::tolower(static_cast<unsigned char>(c)))
              : '_';
  }
  db = "t_" + db + "_" + std::to_string(++databases_made_);
  PGconn* conn = PQconnectdb(Url("postgres").c_str());
  std::unique_ptr<PGconn, void (*)(PGconn*)> closer(conn, PQfinish);
  if (PQstatus(conn) != CONNECTION_OK)
    return IoError(std::string("connecting: ") + PQerrorMessage(conn));
  PGresult* r = PQexec(conn, ("CREATE DATABASE " + db).c_str());
  const bool ok = PQresultStatus(r) == PGRES_COMMAND_OK;
  PQclear(r);
  if (!ok)
    return InternalError("CREATE DATABASE: " +
                         std::string(PQerrorMessage(conn)));
  return Url(db);
}

StatusOr<PostgresServer*> PostgresServer::Shared() {
  static StatusOr<std::unique_ptr<PostgresServer>>* server =
      new StatusOr<std::unique_ptr<PostgresServer>>(Start());
  // Stopped at exit; a crash is covered by PR_SET_PDEATHSIG.
  static const bool registered = [] {
    std::atexit([] { delete server; });
    return true;
  }();
  (void)registered;
  if (!server->ok()) return server->status();
  return server->value().get();
}

StatusOr<std::string> ScratchDatabaseUrl(SqlBackend backend,
                                         const std::filesystem::path& dir,
                                         std::string_view name) {
  if (backend == SqlBackend::kSqlite) {
    std::string file(name);
    std::replace(file.begin(), file.end(), '/', '_');  // Test/param names.
    return "sqlite:" + (dir / (file + ".db")).string();
  }
  RFS_ASSIGN_OR_RETURN(PostgresServer * server, PostgresServer::Shared());
  return server->CreateDatabase(name);
}

std::string BackendName(SqlBackend backend) {
  return backend == SqlBackend::kSqlite ? "sqlite" : "postgresql";
}

}  // namespace rfs::storage::testing
