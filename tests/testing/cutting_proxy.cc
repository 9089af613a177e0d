#include "tests/testing/cutting_proxy.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>

namespace rfs::testing {

CuttingProxy::CuttingProxy(int target_port, Options options)
    : options_(options), target_port_(target_port), rng_(options.seed) {
  listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
  int one = 1;
  ::setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr));
  ::listen(listen_fd_, 128);
  socklen_t len = sizeof(addr);
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
  port_ = ntohs(addr.sin_port);
  acceptor_ = std::thread([this] { AcceptLoop(); });
}

CuttingProxy::~CuttingProxy() {
  stopping_ = true;
  ::shutdown(listen_fd_, SHUT_RDWR);
  ::close(listen_fd_);
  acceptor_.join();
  std::lock_guard lock(mu_);
  for (auto& t : connections_) t.join();
}

void CuttingProxy::AcceptLoop() {
  while (!stopping_) {
    pollfd p{listen_fd_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const int client = ::accept(listen_fd_, nullptr, nullptr);
    if (client < 0) continue;
    uint64_t budget = 0;
    {
      std::lock_guard lock(mu_);
      std::uniform_int_distribution<uint64_t> d(options_.min_cut_bytes,
                                                options_.max_cut_bytes);
      budget = options_.cut ? d(rng_) : UINT64_MAX;
      connections_.emplace_back(
          [this, client, budget] { Forward(client, budget); });
    }
  }
}

void CuttingProxy::Forward(int client, uint64_t budget) {
  const int server = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(target_port_.load()));
  if (::connect(server, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) !=
      0) {
    ::close(server);
    ::close(client);
    return;
  }
  int one = 1;
  ::setsockopt(server, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  ::setsockopt(client, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  const auto start = std::chrono::steady_clock::now();
  uint64_t moved = 0;
  char buf[64 << 10];
  pollfd fds[2] = {{client, POLLIN, 0}, {server, POLLIN, 0}};
  bool cut = false;
  while (!stopping_) {
    if (::poll(fds, 2, 50) < 0) break;
    bool closed = false;
    for (int i = 0; i < 2 && !closed; ++i) {
      if (!(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const uint64_t room = budget - moved;
      const size_t want = static_cast<size_t>(
          std::min<uint64_t>(sizeof(buf), std::max<uint64_t>(room, 1)));
      const ssize_t n = ::read(fds[i].fd, buf, want);
      if (n <= 0) {
        closed = true;
        break;
      }
      const int to = i == 0 ? server : client;
      ssize_t done = 0;
      while (done < n) {
        const ssize_t w = ::send(to, buf + done, n - done, MSG_NOSIGNAL);
        if (w <= 0) break;
        done += w;
      }
      if (done < n) {
        closed = true;
        break;
      }
      moved += static_cast<uint64_t>(n);
      forwarded_ += static_cast<uint64_t>(n);
      if (moved >= budget) {
        cut = true;
        closed = true;
        break;
      }
      if (options_.bytes_per_s > 0) {
        const auto due =
            start +
            std::chrono::microseconds(static_cast<int64_t>(
                static_cast<double>(moved) / options_.bytes_per_s * 1e6));
        std::this_thread::sleep_until(due);
      }
    }
    if (closed) break;
  }
  if (cut) ++cuts_;
  ::shutdown(client, SHUT_RDWR);
  ::shutdown(server, SHUT_RDWR);
  ::close(client);
  ::close(server);
}

}  // namespace rfs::testing
