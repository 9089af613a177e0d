#include "tests/testing/server_process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <thread>

#include "tests/testing/run_command.h"

namespace rfs::testing {

std::unique_ptr<ServerProcess> ServerProcess::Start(
    const std::filesystem::path& data_dir,
    int port,
    const std::vector<std::string>& extra_args,
    const std::filesystem::path& log) {
  std::vector<std::string> argv = {RfsurveyBinary().string(),
                                   "serve",
                                   "--data",
                                   data_dir.string(),
                                   "--listen",
                                   "127.0.0.1:" + std::to_string(port)};
  argv.insert(argv.end(), extra_args.begin(), extra_args.end());
  return Launch(argv, log);
}

std::unique_ptr<ServerProcess> ServerProcess::Launch(
    const std::vector<std::string>& argv,
    const std::filesystem::path& log,
    const std::vector<std::string>& env) {
  int out[2];
  if (pipe(out) != 0) return nullptr;
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (err >= 0) dup2(err, STDERR_FILENO);
    const int devnull = open("/dev/null", O_RDONLY);
    if (devnull >= 0) dup2(devnull, STDIN_FILENO);
    close(out[0]);
    for (const std::string& e : env) putenv(const_cast<char*>(e.c_str()));
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  close(out[1]);
  auto p = std::unique_ptr<ServerProcess>(new ServerProcess());
  p->pid_ = pid;
  p->stdout_fd_ = out[0];
  std::string text;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(20);
  const std::string marker = "listening on ";
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd fd{out[0], POLLIN, 0};
    if (poll(&fd, 1, 100) <= 0) continue;
    char buf[512];
    const ssize_t n = read(out[0], buf, sizeof(buf));
    if (n <= 0) break;  // The server exited.
    text.append(buf, static_cast<size_t>(n));
    const size_t at = text.find(marker);
    const size_t end = at == std::string::npos ? at : text.find('\n', at);
    if (end != std::string::npos) {
      p->url_ = text.substr(at + marker.size(), end - at - marker.size());
      p->port_ = std::stoi(p->url_.substr(p->url_.rfind(':') + 1));
      return p;
    }
  }
  return nullptr;
}

ServerProcess::~ServerProcess() {
  if (!reaped_ && pid_ > 0) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  if (stdout_fd_ >= 0) close(stdout_fd_);
}

void ServerProcess::Signal(int signal_number) {
  if (!reaped_) kill(pid_, signal_number);
}

std::optional<int> ServerProcess::Wait(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (true) {
    int status = 0;
    const pid_t r = waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      reaped_ = true;
      if (WIFEXITED(status)) return WEXITSTATUS(status);
      if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
      return -1;
    }
    if (std::chrono::steady_clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace rfs::testing
