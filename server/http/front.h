#ifndef RFS_SERVER_HTTP_FRONT_H_
#define RFS_SERVER_HTTP_FRONT_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include "core/status.h"
#include "server/http/connection.h"
#include "server/http/transport.h"

namespace rfs::server::http {

struct FrontOptions {
  ConnectionOptions connection;
  int workers = 64;  // Threads that wait for connections and serve them.
  int max_connections = 4096;
  int max_connections_per_address = 256;
};

// A request the front answered itself, for the access log and metrics.
struct Refusal {
  std::string remote_ip;
  std::string method;  // "" when the request line was not read.
  std::string target;
  int status = 0;
  std::string request_id;
};

// The connections of an HTTP server, leader/follower style: every worker
// thread waits on one epoll set in which each connection is armed one-shot,
// so an event goes to one thread, which reads what the connection sent
// (without blocking), and serves the request itself once its head (and a
// small body) is whole, with no hand-off to another thread. A connection
// holds a thread only while one of its requests is served; idle, slow or
// silent clients, TLS handshakes and heads still arriving hold none, under
// their deadlines. Each client address may hold at most
// max_connections_per_address connections.
class ConnectionFront {
 public:
  // Serves a request whose head (and inline body) arrived; returns whether
  // the connection may carry another request.
  using ServeFn = std::function<bool(Connection&, RequestHead&, size_t)>;
  using RefusedFn = std::function<void(const Refusal&)>;

  // `tls` may be null (plain HTTP); it must outlive the front.
  ConnectionFront(FrontOptions options,
                  const TlsContext* tls,
                  ServeFn serve,
                  RefusedFn refused);
  ~ConnectionFront();
  ConnectionFront(const ConnectionFront&) = delete;
  ConnectionFront& operator=(const ConnectionFront&) = delete;

  // Creates the listening socket; returns its port (`port` 0 picks one).
  // kFailedPrecondition when the address is taken or not local.
  StatusOr<int> Bind(const std::string& host, int port);
  // Starts the threads.
  void Start();
  // Stops accepting and waits up to `grace` for the requests being served,
  // then closes every connection. False when some were still running (their
  // threads are left to the exiting process).
  bool Stop(std::chrono::milliseconds grace);

  // Serves `bytes` as the requests of one connection from `remote_ip`,
  // without sockets or threads, and returns what it would have been sent:
  // the same parsing, limits and handlers as a real connection. For the fuzz
  // target and tests.
  std::string ServeBuffered(std::string bytes, const std::string& remote_ip);

  int open_connections() const { return open_.load(); }

 private:
  struct Slot;
  void ThreadLoop();
  void Accept();
  // Each takes a slot this thread owns and ends by arming it again or
  // closing it.
  void Handle(Slot& s);
  void Process(Slot& s);
  void Refuse(Slot& s, const HeadError& error);
  void FlushOut(Slot& s);
  void Drain(Slot& s);
  void EndConnection(Slot& s);
  void Expire(Clock::time_point now);
  // The slot of `fd` when no thread owns it; this thread then does.
  Slot* Take(int fd);
  // Gives the slot up and arms it for `events`, one-shot.
  void Arm(Slot& s, uint32_t events);
  void Close(Slot& s);

  const FrontOptions options_;
  const TlsContext* tls_;
  ServeFn serve_;
  RefusedFn refused_;
  int listen_fd_ = -1;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;
  int connection_budget_ = 0;  // max_connections within the fd limit.
  std::atomic<bool> stopping_{false};
  std::atomic<int> open_{0};
  std::atomic<int64_t> next_expire_ns_{0};
  std::mutex expire_mu_;  // One thread looks for late connections at a time.

  std::mutex mu_;  // Guards the slots, their ownership and the counts below.
  std::unordered_map<int, std::unique_ptr<Slot>> slots_;
  std::unordered_map<std::string, int> per_address_;
  bool accept_paused_ = false;
  Clock::time_point accept_resume_;

  std::mutex threads_mu_;
  std::condition_variable threads_cv_;
  int running_threads_ = 0;
  std::vector<std::thread> threads_;
};

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_FRONT_H_
