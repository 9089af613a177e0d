#ifndef RFS_SERVER_HTTP_FRONT_H_
#define RFS_SERVER_HTTP_FRONT_H_

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <deque>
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
  int workers = 64;  // Threads that run handlers.
  int max_connections = 4096;
  int max_connections_per_address = 256;
  // Requests waiting for a worker; more are answered 503.
  size_t max_queued_requests = 4096;
};

// A request the front answered itself, for the access log and metrics.
struct Refusal {
  std::string remote_ip;
  std::string method;  // "" when the request line was not read.
  std::string target;
  int status = 0;
  std::string request_id;
};

// The connections of an HTTP server, one epoll thread for all of them
// (accepting, TLS handshakes, reading request heads and small bodies under
// their deadlines) and a pool of worker threads that serve whole requests.
// A connection holds a worker only while one of its requests is served, so
// slow, idle or silent clients cannot starve the others; each client
// address may hold at most max_connections_per_address connections.
class ConnectionFront {
 public:
  // Serves a request whose head (and inline body) arrived, on a worker;
  // returns whether the connection may carry another request.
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
  // Starts the event thread and the workers.
  void Start();
  // Stops accepting, closes idle connections and waits up to `grace` for
  // requests being served. False when some were still running (their threads
  // are left to the exiting process).
  bool Stop(std::chrono::milliseconds grace);

  // Serves `bytes` as the requests of one connection from `remote_ip`,
  // without sockets or threads, and returns what it would have been sent:
  // the same parsing, limits and handlers as a real connection. For the fuzz
  // target and tests.
  std::string ServeBuffered(std::string bytes, const std::string& remote_ip);

  int open_connections() const { return open_.load(); }

 private:
  struct Slot;
  void Loop();
  void Accept();
  void OnEvent(Slot& s, uint32_t events);
  void ReadAndAdvance(Slot& s);
  void Advance(Slot& s);
  void Refuse(Slot& s, const HeadError& error);
  void FlushOut(Slot& s);
  void Drain(Slot& s);
  void Expire(Clock::time_point now);
  void TakeReturned();
  void Resume(Slot& s);
  void Watch(Slot& s, uint32_t events);
  void Close(int fd);
  void WorkerLoop();
  // On a worker, after a keep-alive answer: true when the connection's next
  // request is whole (arrived already, or within a moment while no other
  // request waits for a worker); it is then in `s.serving`.
  bool NextRequestHere(Slot& s);
  void Wake();

  const FrontOptions options_;
  const TlsContext* tls_;
  ServeFn serve_;
  RefusedFn refused_;
  int listen_fd_ = -1;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;
  int connection_budget_ = 0;  // max_connections within the fd limit.
  bool accept_paused_ = false;
  Clock::time_point accept_resume_;
  std::unordered_map<int, std::unique_ptr<Slot>> slots_;
  std::unordered_map<std::string, int> per_address_;
  std::atomic<int> open_{0};
  std::atomic<bool> stopping_{false};
  std::thread loop_;

  std::mutex mu_;  // Guards the queues below.
  std::condition_variable work_cv_;
  std::deque<Slot*> work_;
  std::vector<std::pair<int, bool>> returned_;  // (fd, keep alive)
  int busy_ = 0;
  bool workers_stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_FRONT_H_
