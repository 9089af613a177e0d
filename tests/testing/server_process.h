#ifndef RFS_TESTS_TESTING_SERVER_PROCESS_H_
#define RFS_TESTS_TESTING_SERVER_PROCESS_H_

#include <sys/types.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace rfs::testing {

// build/rfsurvey serve as a child process, for tests that kill it. Its
// stderr (server and access logs) is appended to `log`.
class ServerProcess {
 public:
  // Starts `rfsurvey serve --data DATA --listen 127.0.0.1:PORT EXTRA...` and
  // waits (up to 20 s) for its "listening on URL" line; null when it does not
  // come (the log says why). Port 0 lets the server pick one.
  static std::unique_ptr<ServerProcess> Start(
      const std::filesystem::path& data_dir,
      int port,
      const std::vector<std::string>& extra_args,
      const std::filesystem::path& log);
  // Runs `argv` (argv[0] a path: another rfsurvey binary, `serve --config
  // FILE`), with the "NAME=VALUE" entries of `env` added to its environment,
  // and waits for its "listening on URL" line as Start does.
  static std::unique_ptr<ServerProcess> Launch(
      const std::vector<std::string>& argv,
      const std::filesystem::path& log,
      const std::vector<std::string>& env = {});
  ~ServerProcess();  // SIGKILL when still running.

  int port() const { return port_; }
  const std::string& url() const { return url_; }
  pid_t pid() const { return pid_; }

  void Signal(int signal_number);
  // Waits for the process to end; its exit code (128 + signal when killed),
  // or nullopt on timeout.
  std::optional<int> Wait(std::chrono::milliseconds timeout);

 private:
  ServerProcess() = default;
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  int port_ = 0;
  std::string url_;
  bool reaped_ = false;
};

}  // namespace rfs::testing

#endif  // RFS_TESTS_TESTING_SERVER_PROCESS_H_
