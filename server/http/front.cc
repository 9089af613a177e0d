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
#include <future>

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
// How long a worker that answered a keep-alive request waits on the same
// connection for the next one before handing it back to the event thread:
// a client that asks again at once saves two thread hand-offs.
constexpr auto kLinger = std::chrono::milliseconds(2);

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
    kBusy,       // A worker serves a request.
    kWriting,    // Writing the front's own refusal.
    kDraining,   // Half-closed: reading what the client still sends.
  };
  Connection c;
  Phase phase = Phase::kIdle;
  Clock::time_point deadline;
  Clock::time_point body_start;
  uint32_t watched = 0;  // epoll events, 0 when not registered.
  uint32_t want = EPOLLIN;
  std::string out;
  size_t out_pos = 0;
  size_t drained = 0;
  bool peer_done = false;  // The client half-closed (or vanished).
  RequestHead serving;
  size_t serving_head_bytes = 0;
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
  if (loop_.joinable()) Stop(std::chrono::seconds(30));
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
  ev.events = EPOLLIN;
  ev.data.fd = listen_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, listen_fd_, &ev);
  ev.data.fd = wake_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &ev);
  return Describe(bound).second;
}

void ConnectionFront::Start() {
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.emplace_back([this] { WorkerLoop(); });
  }
  loop_ = std::thread([this] { Loop(); });
}

void ConnectionFront::Wake() {
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
}

bool ConnectionFront::Stop(std::chrono::milliseconds grace) {
  if (!loop_.joinable()) return true;
  std::promise<void> exited;
  std::future<void> done = exited.get_future();
  std::thread joiner([this, exited = std::move(exited)]() mutable {
    loop_.join();
    exited.set_value();
  });
  stopping_ = true;
  Wake();
  if (done.wait_for(grace) != std::future_status::ready) {
    // Requests are still being served: their threads are left running.
    joiner.detach();
    for (auto& w : workers_) w.detach();
    return false;
  }
  joiner.join();
  {
    std::lock_guard lock(mu_);
    workers_stop_ = true;
  }
  work_cv_.notify_all();
  for (auto& w : workers_) w.join();
  workers_.clear();
  return true;
}

void ConnectionFront::Loop() {
  epoll_event events[128];
  Clock::time_point last_expire = Clock::now();
  while (true) {
    const int n = ::epoll_wait(epoll_fd_, events, 128, 50);
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == listen_fd_) {
        Accept();
      } else if (fd == wake_fd_) {
        uint64_t v = 0;
        [[maybe_unused]] const ssize_t r = ::read(wake_fd_, &v, sizeof(v));
        TakeReturned();
      } else if (auto it = slots_.find(fd); it != slots_.end()) {
        OnEvent(*it->second, events[i].events);
      }
    }
    const Clock::time_point now = Clock::now();
    if (accept_paused_ && now >= accept_resume_ && !stopping_) {
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.fd = listen_fd_;
      ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, listen_fd_, &ev);
      accept_paused_ = false;
    }
    if (now - last_expire >= kExpireEvery) {
      last_expire = now;
      Expire(now);
    }
    if (stopping_) {
      if (listen_fd_ >= 0) {
        ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, listen_fd_, nullptr);
        ::close(listen_fd_);
        listen_fd_ = -1;
      }
      std::vector<int> idle;
      for (const auto& [fd, s] : slots_) {
        if (s->phase != Slot::Phase::kBusy) idle.push_back(fd);
      }
      for (int fd : idle) Close(fd);
      if (slots_.empty()) return;
    }
  }
}

void ConnectionFront::Accept() {
  while (true) {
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
        ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, listen_fd_, nullptr);
        accept_paused_ = true;
        accept_resume_ = Clock::now() + kAcceptPause;
      }
      return;
    }
    auto [ip, port] = Describe(peer);
    const bool too_many_here =
        per_address_[ip] >= options_.max_connections_per_address;
    if (too_many_here || open_ >= connection_budget_) {
      if (per_address_[ip] == 0) per_address_.erase(ip);
      const std::string id = NewRequestId();
      const ApiError e =
          too_many_here
              ? ApiError{429,
                         std::string(code::kTooManyRequests),
                         "too many connections from " + ip + " (at most " +
                             std::to_string(
                                 options_.max_connections_per_address) +
                             ")",
                         nlohmann::json::object()}
              : ApiError{503,
                         std::string(code::kUnavailable),
                         "the server holds as many connections as it can",
                         nlohmann::json::object()};
      if (tls_ == nullptr) {
        const std::string bytes = FormatErrorResponse(e, id);
        [[maybe_unused]] const ssize_t w =
            ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
      }
      ::close(fd);
      refused_({ip, "", "", e.status, id});
      continue;
    }
    const int yes = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &yes, sizeof(yes));
    auto slot = std::make_unique<Slot>();
    slot->c.transport = tls_ ? tls_->Wrap(fd) : MakeSocketTransport(fd);
    if (!slot->c.transport) continue;
    sockaddr_storage local{};
    socklen_t local_len = sizeof(local);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&local), &local_len);
    std::tie(slot->c.local_ip, slot->c.local_port) = Describe(local);
    slot->c.remote_ip = ip;
    slot->c.remote_port = port;
    ++per_address_[ip];
    ++open_;
    const Clock::time_point now = Clock::now();
    Slot& s = *slot;
    slots_[fd] = std::move(slot);
    if (tls_) {
      s.phase = Slot::Phase::kHandshake;
      s.deadline = After(now, options_.connection.tls_handshake_timeout_s);
      OnEvent(s, EPOLLIN);
    } else {
      s.phase = Slot::Phase::kIdle;
      s.deadline = After(now, options_.connection.head_timeout_s);
      Watch(s, EPOLLIN);
    }
  }
}

void ConnectionFront::OnEvent(Slot& s, uint32_t) {
  switch (s.phase) {
    case Slot::Phase::kHandshake: {
      const Transport::Io io = s.c.transport->Handshake();
      if (io == Transport::Io::kOk) {
        s.phase = Slot::Phase::kIdle;
        s.deadline = After(Clock::now(), options_.connection.head_timeout_s);
        ReadAndAdvance(s);
      } else if (io == Transport::Io::kWantRead) {
        Watch(s, EPOLLIN);
      } else if (io == Transport::Io::kWantWrite) {
        Watch(s, EPOLLOUT);
      } else {
        Close(s.fd());
      }
      return;
    }
    case Slot::Phase::kIdle:
    case Slot::Phase::kHead:
    case Slot::Phase::kBody:
      ReadAndAdvance(s);
      return;
    case Slot::Phase::kWriting:
      FlushOut(s);
      return;
    case Slot::Phase::kDraining:
      Drain(s);
      return;
    case Slot::Phase::kBusy:
      return;
  }
}

void ConnectionFront::ReadAndAdvance(Slot& s) {
  uint32_t want = EPOLLIN;
  while (true) {
    const size_t allowance = ReadAllowance(s.c, options_.connection);
    if (allowance == 0) break;
    const size_t chunk = std::min(allowance, kReadChunk);
    const size_t old = s.c.in.size();
    s.c.in.resize(old + chunk);
    size_t got = 0;
    const Transport::Io io =
        s.c.transport->Read(s.c.in.data() + old, chunk, got);
    s.c.in.resize(old + (io == Transport::Io::kOk ? got : 0));
    if (io == Transport::Io::kOk) continue;
    if (io == Transport::Io::kWantRead) break;
    if (io == Transport::Io::kWantWrite) {
      want = EPOLLOUT;
      break;
    }
    // The client is done sending: a whole request it sent before (a
    // half-close after the last request is allowed) is still answered.
    s.peer_done = true;
    break;
  }
  s.want = want;
  Advance(s);
}

void ConnectionFront::Advance(Slot& s) {
  const Clock::time_point now = Clock::now();
  if (s.phase == Slot::Phase::kIdle && !s.c.in.empty() &&
      s.c.in.find_first_not_of("\r\n") != std::string::npos) {
    s.phase = Slot::Phase::kHead;
    s.deadline = After(now, options_.connection.head_timeout_s);
  }
  NextStep step = Examine(s.c, options_.connection);
  switch (step.kind) {
    case NextStep::Kind::kNeedMore:
      if (s.peer_done) {  // What it sent is not a whole request.
        Close(s.fd());
        return;
      }
      if (s.c.head) {
        if (s.phase != Slot::Phase::kBody) {
          s.phase = Slot::Phase::kBody;
          s.body_start = now;
        }
        const double received =
            static_cast<double>(s.c.in.size() - s.c.head_bytes);
        s.deadline =
            After(s.body_start,
                  options_.connection.body_timeout_s +
                      received / options_.connection.min_body_rate_bytes_per_s);
      }
      Watch(s, s.want);
      return;
    case NextStep::Kind::kRefuse:
      Refuse(s, step.error);
      return;
    case NextStep::Kind::kServe:
      break;
  }
  s.serving = std::move(step.head);
  s.serving_head_bytes = step.head_bytes;
  {
    std::lock_guard lock(mu_);
    if (work_.size() >= options_.max_queued_requests) {
      step.kind = NextStep::Kind::kRefuse;
    } else {
      s.phase = Slot::Phase::kBusy;
      work_.push_back(&s);
    }
  }
  if (step.kind == NextStep::Kind::kRefuse) {
    Refuse(s,
           {503,
            std::string(code::kUnavailable),
            "the server is busy; try again"});
    return;
  }
  Watch(s, 0);
  work_cv_.notify_one();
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
      Watch(s, EPOLLOUT);
      return;
    } else if (io == Transport::Io::kWantRead) {
      Watch(s, EPOLLIN);
      return;
    } else {
      Close(s.fd());
      return;
    }
  }
  s.out.clear();
  // Half-close, then read what the client still sends for a moment, so that
  // the answer is not lost to a reset.
  s.c.transport->ShutdownWrite();
  s.phase = Slot::Phase::kDraining;
  s.deadline = Clock::now() + kLingerTime;
  Watch(s, EPOLLIN);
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
    if (io == Transport::Io::kWantRead) return;
    break;
  }
  Close(s.fd());
}

void ConnectionFront::Expire(Clock::time_point now) {
  std::vector<std::pair<int, Slot::Phase>> late;
  for (const auto& [fd, s] : slots_) {
    if (s->phase != Slot::Phase::kBusy && s->deadline <= now) {
      late.emplace_back(fd, s->phase);
    }
  }
  const ConnectionOptions& o = options_.connection;
  for (const auto& [fd, phase] : late) {
    auto it = slots_.find(fd);
    if (it == slots_.end()) continue;
    if (phase == Slot::Phase::kHead) {
      Refuse(*it->second,
             {408,
              std::string(code::kRequestTimeout),
              "the request head did not arrive within " +
                  FormatSeconds(o.head_timeout_s)});
    } else if (phase == Slot::Phase::kBody) {
      Refuse(*it->second,
             {408,
              std::string(code::kRequestTimeout),
              "the request body arrived slower than " +
                  std::to_string(
                      static_cast<int64_t>(o.min_body_rate_bytes_per_s)) +
                  " bytes/s"});
    } else {
      Close(fd);
    }
  }
}

void ConnectionFront::TakeReturned() {
  std::vector<std::pair<int, bool>> back;
  {
    std::lock_guard lock(mu_);
    back.swap(returned_);
  }
  for (const auto& [fd, keep] : back) {
    auto it = slots_.find(fd);
    if (it == slots_.end()) continue;
    Slot& s = *it->second;
    if (stopping_ || (s.peer_done && s.c.in.empty())) {
      Close(fd);
    } else if (!keep) {
      s.c.transport->ShutdownWrite();
      s.phase = Slot::Phase::kDraining;
      s.deadline = Clock::now() + kLingerTime;
      Watch(s, EPOLLIN);
    } else {
      Resume(s);
    }
  }
}

void ConnectionFront::Resume(Slot& s) {
  s.phase = Slot::Phase::kIdle;
  s.deadline = After(Clock::now(), options_.connection.keep_alive_timeout_s);
  ReadAndAdvance(s);
}

void ConnectionFront::Watch(Slot& s, uint32_t events) {
  if (events == s.watched) return;
  const int fd = s.fd();
  epoll_event ev{};
  ev.events = events;
  ev.data.fd = fd;
  if (events == 0) {
    ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  } else {
    ::epoll_ctl(
        epoll_fd_, s.watched == 0 ? EPOLL_CTL_ADD : EPOLL_CTL_MOD, fd, &ev);
  }
  s.watched = events;
}

void ConnectionFront::Close(int fd) {
  auto it = slots_.find(fd);
  if (it == slots_.end()) return;
  Slot& s = *it->second;
  if (s.watched != 0) ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  auto count = per_address_.find(s.c.remote_ip);
  if (count != per_address_.end() && --count->second <= 0) {
    per_address_.erase(count);
  }
  --open_;
  slots_.erase(it);
}

void ConnectionFront::WorkerLoop() {
  while (true) {
    Slot* s = nullptr;
    {
      std::unique_lock lock(mu_);
      work_cv_.wait(lock, [this] { return workers_stop_ || !work_.empty(); });
      if (work_.empty()) return;
      s = work_.front();
      work_.pop_front();
      ++busy_;
    }
    bool keep = false;
    try {
      keep = serve_(s->c, s->serving, s->serving_head_bytes);
      while (keep && !stopping_ && NextRequestHere(*s)) {
        keep = serve_(s->c, s->serving, s->serving_head_bytes);
      }
    } catch (...) {
      keep = false;  // The serve function reports its own failures.
    }
    const int fd = s->fd();
    {
      std::lock_guard lock(mu_);
      --busy_;
      returned_.emplace_back(fd, keep);
    }
    Wake();
  }
}

bool ConnectionFront::NextRequestHere(Slot& s) {
  const Clock::time_point until = Clock::now() + kLinger;
  while (true) {
    while (ReadAllowance(s.c, options_.connection) > 0) {
      const size_t old = s.c.in.size();
      const size_t chunk =
          std::min(ReadAllowance(s.c, options_.connection), kReadChunk);
      s.c.in.resize(old + chunk);
      size_t got = 0;
      const Transport::Io io =
          s.c.transport->Read(s.c.in.data() + old, chunk, got);
      s.c.in.resize(old + (io == Transport::Io::kOk ? got : 0));
      if (io != Transport::Io::kOk) break;
    }
    if (s.c.in.find_first_not_of("\r\n") != std::string::npos) {
      // Anything but a whole request (a refusal, a head still arriving)
      // goes back to the front, which keeps the deadlines.
      NextStep step = Examine(s.c, options_.connection);
      if (step.kind != NextStep::Kind::kServe) return false;
      s.serving = std::move(step.head);
      s.serving_head_bytes = step.head_bytes;
      return true;
    }
    {
      std::lock_guard lock(mu_);
      if (!work_.empty()) return false;  // Others wait for a worker.
    }
    const auto left = std::chrono::duration_cast<std::chrono::microseconds>(
        until - Clock::now());
    if (left.count() <= 0 || s.fd() < 0) return false;
    pollfd p{s.fd(), POLLIN, 0};
    const timespec wait{0, static_cast<long>(left.count()) * 1000};
    if (::ppoll(&p, 1, &wait, nullptr) <= 0) return false;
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
