#ifndef RFS_STORAGE_TESTING_POSTGRES_SERVER_H_
#define RFS_STORAGE_TESTING_POSTGRES_SERVER_H_

#include <sys/types.h>

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"
#include "storage/database.h"

namespace rfs::storage::testing {

// A throwaway PostgreSQL 15 server for tests: a cluster made by initdb in a
// fresh temporary folder, served by `postgres` on a free loopback port (and a
// socket in that folder), with fsync off. Runs as `nobody` when the test runs
// as root, since PostgreSQL refuses root. The server is this process's child
// and gets SIGQUIT if this process dies (PR_SET_PDEATHSIG), so a crashed
// test leaves no server behind; the destructor stops it (fast shutdown) by
// pid and removes the folder. The binaries come from `pg_config --bindir`
// ($RFS_PG_BINDIR overrides it).
class PostgresServer {
 public:
  // Starts a server and waits until it accepts connections. The error says
  // why it could not (no binaries, initdb failed, the server's log).
  static StatusOr<std::unique_ptr<PostgresServer>> Start();

  // One server for the whole test binary run, started at the first call and
  // stopped at exit; each test takes a database of its own from it. The
  // error of the first start is returned to every caller.
  static StatusOr<PostgresServer*> Shared();

  PostgresServer(const PostgresServer&) = delete;
  PostgresServer& operator=(const PostgresServer&) = delete;
  ~PostgresServer();

  // Creates a new, empty database whose name starts with `name` (made
  // unique and valid) and returns its URL,
  // postgresql://rfs@127.0.0.1:PORT/DB.
  StatusOr<std::string> CreateDatabase(std::string_view name);

  // The URL of an existing database.
  std::string Url(std::string_view database) const;
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  PostgresServer() = default;
  Status Launch();
  Status Stop();

  std::filesystem::path dir_;
  std::filesystem::path bindir_;
  int port_ = 0;
  pid_t pid_ = -1;
  int databases_made_ = 0;
};

// The URL of a fresh scratch database for a test on `backend`: a file
// `dir`/`name`.db on SQLite, a new database of the shared server on
// PostgreSQL.
StatusOr<std::string> ScratchDatabaseUrl(SqlBackend backend,
                                         const std::filesystem::path& dir,
                                         std::string_view name);

// "sqlite" or "postgresql", for the names of parameterised tests.
std::string BackendName(SqlBackend backend);

}  // namespace rfs::storage::testing

#endif  // RFS_STORAGE_TESTING_POSTGRES_SERVER_H_
