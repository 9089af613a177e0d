#include "server/http/front.h"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "core/text.h"
#include "server/http/errors.h"

namespace rfs::server::http {
namespace {

constexpr size_t kReadChunk = 16 << 10;
constexpr size_t kMaxDrainBytes = 1 << 20;
constexpr auto kLingerTime = std::chrono::seconds(2);
constexpr auto kRefusalWriteTime = std::chrono::seconds(5);
constexpr auto kExpireEvery = std::chrono::milliseconds(50);
constexpr auto kAcceptPause = std::chrono::milliseconds(100);

Clock::time_point After(Clock::time_point t, double seconds) {
  return t + std::chrono::duration_cast<Clock::duration>(
                 std::chrono::duration<double>(seconds));
}

// "1.2.3.4" or "::1" (IPv4-mapped IPv6 addresses as IPv4) and the port.
std::pair<std::string, int> Describe(const sockaddr_storage& a) {
  char text[INET6_ADDRSTRLEN] = "?";
  int port = 0;
  if (a.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(a);
    inet_ntop(AF_INET, &v4.sin_addr, text, sizeof(text));
    port = ntohs(v4.sin_port);
  } else if (a.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(a);
    if (IN6_IS_ADDR_V4MAPPED(&v6.sin6_addr)) {
      inet_ntop(AF_INET, &v6.sin6_addr.s6_addr[12], text, sizeof(text));
    } else {
      inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof(text));
    }
    port = ntohs(v6.sin6_port);
  }
  return {text, port};
}

// The method and target of a refused request, as far as its request line
// can be read (escaped for the log).
std::pair<std::string, std::string> RequestLineOf(std::string_view in) {
  const std::string_view line =
      in.substr(0, std::min(in.find('\r'), size_t{512}));
  const size_t sp1 = line.find(' ');
  if (sp1 == std::string_view::npos) return {"", ""};
  const size_t sp2 = line.find(' ', sp1 + 1);
  return {EscapeBytes(line.substr(0, std::min<size_t>(sp1, 16))),
          EscapeBytes(line.substr(sp1 + 1,
                                  sp2 == std::string_view::npos
                                      ? std::string_view::npos
                                      : sp2 - sp1 - 1))};
}

// The most connections the process's descriptor limit allows, after raising
// its soft limit to the hard one.
int DescriptorBudget(int wanted) {
  rlimit r{};
  if (::getrlimit(RLIMIT_NOFILE, &r) != 0) return wanted;
  if (r.rlim_cur < r.rlim_max) {
    r.rlim_cur = r.rlim_max;
    ::setrlimit(RLIMIT_NOFILE, &r);
    ::getrlimit(RLIMIT_NOFILE, &r);
  }
  // Room for the database, the frame store, logs and jobs' files.
  const rlim_t spare = 256;
  if (r.rlim_cur == RLIM_INFINITY || r.rlim_cur > spare + wanted) {
    return wanted;
  }
  return std::max<int>(16,
                       static_cast<int>(r.rlim_cur) - static_cast<int>(spare));
}

}  // namespace

struct ConnectionFront::Slot {
  enum class Phase {
    kHandshake,  // TLS handshake.
    kIdle,       // Waiting for the first byte of a request.
    kHead,       // Receiving a request head.
    kBody,       // Receiving an inline body.
    kWriting,    // Writing the front's own refusal.
    kDraining,   // Half-closed: reading what the client still sends.
  };
  Connection c;
  Phase phase = Phase::kIdle;
  Clock::time_point deadline;
  Clock::time_point body_start;
  bool owned = false;       // A thread handles it (guarded by mu_).
  bool registered = false;  // In the epoll set (guarded by mu_).
  bool peer_done = false;   // The client half-closed (or vanished).
  uint32_t want = EPOLLIN;
  std::string out;
  size_t out_pos = 0;
  size_t drained = 0;
  int fd() const { return c.transport->fd(); }
};

ConnectionFront::ConnectionFront(FrontOptions options,
                                 const TlsContext* tls,
                                 ServeFn serve,
                                 RefusedFn refused)
    : options_(std::move(options)),
      tls_(tls),
      serve_(std::move(serve)),
      refused_(std::move(refused)) {}

ConnectionFront::~ConnectionFront() {
  if (!threads_.empty()) Stop(std::chrono::seconds(30));
  slots_.clear();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

StatusOr<int> ConnectionFront::Bind(const std::string& host, int port) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* found = nullptr;
  const std::string service = std::to_string(port);
  const auto taken = [&] {
    return FailedPreconditionError("cannot listen on " + host + ":" + service +
                                   " (address in use or not local)");
  };
  if (::getaddrinfo(host.c_str(), service.c_str(), &hints, &found) != 0) {
    return taken();
  }
  for (addrinfo* a = found; a != nullptr && listen_fd_ < 0; a = a->ai_next) {
    const int fd = ::socket(a->ai_family,
                            a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC,
                            a->ai_protocol);
    if (fd < 0) continue;
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, 1024) == 0) {
      listen_fd_ = fd;
    } else {
      ::close(fd);
    }
  }
  ::freeaddrinfo(found);
  if (listen_fd_ < 0) return taken();
  connection_budget_ = DescriptorBudget(options_.max_connections);
  sockaddr_storage bound{};
  socklen_t len = sizeof(bound);
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&bound), &len);
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  if (epoll_fd_ < 0 || wake_fd_ < 0) {
    return InternalError(std::string("epoll: ") + std::strerror(errno));
  }
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLONESHOT;
  ev.data.fd = listen_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, listen_fd_, &ev);
  // Level-triggered and never read: once written, every thread wakes.
  ev.events = EPOLLIN;
  ev.data.fd = wake_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &ev);
  return Describe(bound).second;
}

void ConnectionFront::Start() {
  const int n = std::max(1, options_.workers);
  {
    std::lock_guard lock(threads_mu_);
    running_threads_ = n;
  }
  for (int i = 0; i < n; ++i) threads_.emplace_back([this] { ThreadLoop(); });
}

bool ConnectionFront::Stop(std::chrono::milliseconds grace) {
  if (threads_.empty()) return true;
  stopping_ = true;
  {
    // No new connections from now on.
    std::lock_guard lock(mu_);
    if (listen_fd_ >= 0) {
      ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, listen_fd_, nullptr);
      ::close(listen_fd_);
      listen_fd_ = -1;
    }
  }
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t w = ::write(wake_fd_, &one, sizeof(one));
  std::unique_lock lock(threads_mu_);
  if (!threads_cv_.wait_for(
          lock, grace, [this] { return running_threads_ == 0; })) {
    // Requests are still being served: their threads are left running.
    for (auto& t : threads_) t.detach();
    threads_.clear();
    return false;
  }
  lock.unlock();
  for (auto& t : threads_) t.join();
  threads_.clear();
  std::lock_guard slots_lock(mu_);
  for (auto& [fd, s] : slots_) {
    if (s->registered) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  }
  slots_.clear();
  per_address_.clear();
  open_ = 0;
  return true;
}

void ConnectionFront::ThreadLoop() {
  while (!stopping_) {
    epoll_event ev{};
    // One event a call, so that the ready connections spread over the
    // threads instead of queueing behind one.
    const int n = ::epoll_wait(epoll_fd_, &ev, 1, 50);
    if (stopping_) break;
    if (n == 1) {
      if (ev.data.fd == listen_fd_) {
        Accept();
      } else if (Slot* s = Take(ev.data.fd)) {
        Handle(*s);
      }
    }
    const Clock::time_point now = Clock::now();
    const int64_t now_ns = now.time_since_epoch().count();
    if (now_ns >= next_expire_ns_.load() && expire_mu_.try_lock()) {
      next_expire_ns_ = now_ns + std::chrono::nanoseconds(kExpireEvery).count();
      Expire(now);
      expire_mu_.unlock();
    }
  }
  std::lock_guard lock(threads_mu_);
  if (--running_threads_ == 0) threads_cv_.notify_all();
}

ConnectionFront::Slot* ConnectionFront::Take(int fd) {
  std::lock_guard lock(mu_);
  auto it = slots_.find(fd);
  // Owned: the owner arms it again when it is done, and the readiness that
  // woke this thread will be seen then.
  if (it == slots_.end() || it->second->owned) return nullptr;
  it->second->owned = true;
  return it->second.get();
}

void ConnectionFront::Arm(Slot& s, uint32_t events) {
  std::lock_guard lock(mu_);
  s.owned = false;
  epoll_event ev{};
  ev.events = events | EPOLLONESHOT;
  ev.data.fd = s.fd();
  // Under the lock, so that the descriptor cannot be closed and reused by
  // another connection in between.
  ::epoll_ctl(
      epoll_fd_, s.registered ? EPOLL_CTL_MOD : EPOLL_CTL_ADD, s.fd(), &ev);
  s.registered = true;
}

void ConnectionFront::Close(Slot& s) {
  std::lock_guard lock(mu_);
  const int fd = s.fd();
  if (s.registered) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  auto count = per_address_.find(s.c.remote_ip);
  if (count != per_address_.end() && --count->second <= 0) {
    per_address_.erase(count);
  }
  --open_;
  slots_.erase(fd);  // Closes the descriptor.
}

void ConnectionFront::Accept() {
  while (!stopping_) {
    sockaddr_storage peer{};
    socklen_t len = sizeof(peer);
    const int fd = ::accept4(listen_fd_,
                             reinterpret_cast<sockaddr*>(&peer),
                             &len,
                             SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR || errno == ECONNABORTED) continue;
      if (errno == EMFILE || errno == ENFILE || errno == ENOBUFS ||
          errno == ENOMEM) {
        // Out of descriptors: stop accepting for a moment rather than spin.
        std::lock_guard lock(mu_);
        accept_paused_ = true;
        accept_resume_ = Clock::now() + kAcceptPause;
        return;
      }
      break;
    }
    auto [ip, port] = Describe(peer);
    std::unique_ptr<Slot> slot;
    ApiError refusal;
    {
      std::lock_guard lock(mu_);
      const int here = per_address_.contains(ip) ? per_address_[ip] : 0;
      if (here >= options_.max_connections_per_address) {
        refusal = {429,
                   std::string(code::kTooManyRequests),
                   "too many connections from " + ip + " (at most " +
                       std::to_string(options_.max_connections_per_address) +
                       ")",
                   nlohmann::json::object()};
      } else if (open_ >= connection_budget_) {
        refusal = {503,
                   std::string(code::kUnavailable),
                   "the server holds as many connections as it can",
                   nlohmann::json::object()};
      } else {
        slot = std::make_unique<Slot>();
        ++per_address_[ip];
        ++open_;
      }
    }
    if (!slot) {
      const std::string id = NewRequestId();
      if (tls_ == nullptr) {
        const std::string bytes = FormatErrorResponse(refusal, id);
        [[maybe_unused]] const ssize_t w =
            ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      }
      ::close(fd);
      refused_({ip, "", "", refusal.status, id});
      continue;
    }
    const int yes = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof(yes));
    slot->c.transport = tls_ ? tls_->Wrap(fd) : MakeSocketTransport(fd);
    sockaddr_storage local{};
    socklen_t local_len = sizeof(local);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &local_len);
    std::tie(slot->c.local_ip, slot->c.local_port) = Describe(local);
    slot->c.remote_ip = ip;
    slot->c.remote_port = port;
    slot->owned = true;
    const Clock::time_point now = Clock::now();
    if (tls_) {
      slot->phase = Slot::Phase::kHandshake;
      slot->deadline = After(now, options_.connection.tls_handshake_timeout_s);
    } else {
      slot->phase = Slot::Phase::kIdle;
      slot->deadline = After(now, options_.connection.head_timeout_s);
    }
    Slot& s = *slot;
    {
      std::lock_guard lock(mu_);
      slots_[fd] = std::move(slot);
    }
    if (tls_) {
      Handle(s);
    } else {
      Arm(s, EPOLLIN);
    }
  }
  std::lock_guard lock(mu_);
  if (listen_fd_ >= 0 && !accept_paused_) {
    epoll_event ev{};
    ev.events = EPOLLIN | EPOLLONESHOT;
    ev.data.fd = listen_fd_;
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, listen_fd_, &ev);
  }
}

void ConnectionFront::Handle(Slot& s) {
  switch (s.phase) {
    case Slot::Phase::kHandshake: {
      const Transport::Io io = s.c.transport->Handshake();
      if (io == Transport::Io::kOk) {
        s.phase = Slot::Phase::kIdle;
        s.deadline = After(Clock::now(), options_.connection.head_timeout_s);
        Process(s);
      } else if (io == Transport::Io::kWantRead) {
        Arm(s, EPOLLIN);
      } else if (io == Transport::Io::kWantWrite) {
        Arm(s, EPOLLOUT);
      } else {
        Close(s);
      }
      return;
    }
    case Slot::Phase::kIdle:
    case Slot::Phase::kHead:
    case Slot::Phase::kBody:
      Process(s);
      return;
    case Slot::Phase::kWriting:
      FlushOut(s);
      return;
    case Slot::Phase::kDraining:
      Drain(s);
      return;
  }
}

void ConnectionFront::Process(Slot& s) {
  const ConnectionOptions& o = options_.connection;
  while (true) {
    // Read what is there, within what the request being received may have.
    s.want = EPOLLIN;
    while (!s.peer_done && ReadAllowance(s.c, o) > 0) {
      const size_t chunk = std::min(ReadAllowance(s.c, o), kReadChunk);
      const size_t old = s.c.in.size();
      s.c.in.resize(old + chunk);
      size_t got = 0;
      const Transport::Io io =
          s.c.transport->Read(s.c.in.data() + old, chunk, got);
      s.c.in.resize(old + (io == Transport::Io::kOk ? got : 0));
      if (io == Transport::Io::kOk) continue;
      if (io == Transport::Io::kWantWrite) s.want = EPOLLOUT;
      // The client is done sending: a whole request it sent before (a
      // half-close after the last request is allowed) is still answered.
      if (io == Transport::Io::kClosed || io == Transport::Io::kError) {
        s.peer_done = true;
      }
      break;
    }
    const Clock::time_point now = Clock::now();
    if (s.phase == Slot::Phase::kIdle &&
        s.c.in.find_first_not_of("\r\n") != std::string::npos) {
      s.phase = Slot::Phase::kHead;
      s.deadline = After(now, o.head_timeout_s);
    }
    NextStep step = Examine(s.c, o);
    if (step.kind == NextStep::Kind::kRefuse) return Refuse(s, step.error);
    if (step.kind == NextStep::Kind::kNeedMore) {
      if (s.peer_done) return Close(s);  // Not a whole request.
      if (s.c.head) {
        if (s.phase != Slot::Phase::kBody) {
          s.phase = Slot::Phase::kBody;
          s.body_start = now;
        }
        const double received =
            static_cast<double>(s.c.in.size() - s.c.head_bytes);
        s.deadline =
            After(s.body_start,
                  o.body_timeout_s + received / o.min_body_rate_bytes_per_s);
      }
      return Arm(s, s.want);
    }
    bool keep = false;
    try {
      keep = serve_(s.c, step.head, step.head_bytes);
    } catch (...) {
      keep = false;  // The serve function reports its own failures.
    }
    if (!keep || stopping_ || (s.peer_done && s.c.in.empty())) {
      return EndConnection(s);
    }
    s.phase = Slot::Phase::kIdle;
    s.deadline = After(Clock::now(), o.keep_alive_timeout_s);
  }
}

void ConnectionFront::EndConnection(Slot& s) {
  if (stopping_ || s.peer_done) return Close(s);
  // Half-close, then read what the client still sends for a moment, so that
  // the answer is not lost to a reset.
  s.c.transport->ShutdownWrite();
  s.phase = Slot::Phase::kDraining;
  s.deadline = Clock::now() + kLingerTime;
  Drain(s);
}

void ConnectionFront::Refuse(Slot& s, const HeadError& error) {
  const std::string id = NewRequestId();
  auto [method, target] = RequestLineOf(s.c.in);
  refused_({s.c.remote_ip, method, target, error.status, id});
  s.out = FormatErrorResponse(
      {error.status, error.code, error.message, nlohmann::json::object()}, id);
  s.out_pos = 0;
  s.c.head.reset();
  s.phase = Slot::Phase::kWriting;
  s.deadline = Clock::now() + kRefusalWriteTime;
  FlushOut(s);
}

void ConnectionFront::FlushOut(Slot& s) {
  while (s.out_pos < s.out.size()) {
    size_t put = 0;
    const Transport::Io io = s.c.transport->Write(
        s.out.data() + s.out_pos, s.out.size() - s.out_pos, put);
    if (io == Transport::Io::kOk) {
      s.out_pos += put;
    } else if (io == Transport::Io::kWantWrite) {
      return Arm(s, EPOLLOUT);
    } else if (io == Transport::Io::kWantRead) {
      return Arm(s, EPOLLIN);
    } else {
      return Close(s);
    }
  }
  s.out.clear();
  EndConnection(s);
}

void ConnectionFront::Drain(Slot& s) {
  char scratch[kReadChunk];
  while (true) {
    size_t got = 0;
    const Transport::Io io = s.c.transport->Read(scratch, sizeof(scratch), got);
    if (io == Transport::Io::kOk) {
      s.drained += got;
      if (s.drained > kMaxDrainBytes) break;
      continue;
    }
    if (io == Transport::Io::kWantRead) return Arm(s, EPOLLIN);
    break;
  }
  Close(s);
}

void ConnectionFront::Expire(Clock::time_point now) {
  std::vector<Slot*> late;
  {
    std::lock_guard lock(mu_);
    if (accept_paused_ && now >= accept_resume_ && listen_fd_ >= 0) {
      accept_paused_ = false;
      epoll_event ev{};
      ev.events = EPOLLIN | EPOLLONESHOT;
      ev.data.fd = listen_fd_;
      ::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, listen_fd_, &ev);
    }
    for (const auto& [fd, s] : slots_) {
      if (!s->owned && s->deadline <= now) {
        s->owned = true;
        late.push_back(s.get());
      }
    }
  }
  const ConnectionOptions& o = options_.connection;
  for (Slot* s : late) {
    if (s->phase == Slot::Phase::kHead) {
      Refuse(*s,
             {408,
              std::string(code::kRequestTimeout),
              "the request head did not arrive within " +
                  FormatSeconds(o.head_timeout_s)});
    } else if (s->phase == Slot::Phase::kBody) {
      Refuse(*s,
             {408,
              std::string(code::kRequestTimeout),
              "the request body arrived slower than " +
                  std::to_string(
                      static_cast<int64_t>(o.min_body_rate_bytes_per_s)) +
                  " bytes/s"});
    } else {
      Close(*s);
    }
  }
}

std::string ConnectionFront::ServeBuffered(std::string bytes,
                                           const std::string& remote_ip) {
  std::string output;
  Connection c;
  c.transport = MakeMemoryTransport("", &output);
  c.in = std::move(bytes);
  c.remote_ip = remote_ip;
  c.remote_port = 40000;
  c.local_ip = "127.0.0.1";
  c.local_port = 8080;
  while (true) {
    NextStep step = Examine(c, options_.connection);
    if (step.kind == NextStep::Kind::kNeedMore) break;
    if (step.kind == NextStep::Kind::kRefuse) {
      const std::string id = NewRequestId();
      auto [method, target] = RequestLineOf(c.in);
      refused_({remote_ip, method, target, step.error.status, id});
      output += FormatErrorResponse({step.error.status,
                                     step.error.code,
                                     step.error.message,
                                     nlohmann::json::object()},
                                    id);
      break;
    }
    if (!serve_(c, step.head, step.head_bytes)) break;
  }
  return output;
}

}  // namespace rfs::server::http
