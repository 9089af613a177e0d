#ifndef RFS_TESTS_TESTING_CUTTING_PROXY_H_
#define RFS_TESTS_TESTING_CUTTING_PROXY_H_

#include <atomic>
#include <cstdint>
#include <mutex>
#include <random>
#include <thread>
#include <vector>

namespace rfs::testing {

// A TCP forwarder on 127.0.0.1 that stands for a bad link: every connection
// gets a random byte budget (seeded, uniform in [min_cut_bytes,
// max_cut_bytes], counted in both directions), and when it is spent both
// sides are closed mid-stream. Optionally it also limits the bandwidth.
// Connections to a target that is down are closed at once, like a refused
// connection. Thread-safe.
class CuttingProxy {
 public:
  struct Options {
    uint64_t min_cut_bytes = 256 << 10;
    uint64_t max_cut_bytes = 2 << 20;
    bool cut = true;         // false: a plain forwarder.
    double bytes_per_s = 0;  // 0: unlimited.
    uint32_t seed = 1;
  };

  CuttingProxy(int target_port, Options options);
  ~CuttingProxy();
  CuttingProxy(const CuttingProxy&) = delete;
  CuttingProxy& operator=(const CuttingProxy&) = delete;

  int port() const { return port_; }
  // New connections go to this port (the server restarted elsewhere).
  void SetTarget(int port) { target_port_ = port; }
  // Connections closed because their budget ran out.
  int cuts() const { return cuts_; }
  uint64_t forwarded_bytes() const { return forwarded_; }

 private:
  void AcceptLoop();
  void Forward(int client, uint64_t budget);

  const Options options_;
  std::atomic<int> target_port_;
  int listen_fd_ = -1;
  int port_ = 0;
  std::atomic<bool> stopping_{false};
  std::atomic<int> cuts_{0};
  std::atomic<uint64_t> forwarded_{0};
  std::mt19937_64 rng_;
  std::mutex mu_;
  std::vector<std::thread> connections_;
  std::thread acceptor_;
};

}  // namespace rfs::testing

#endif  // RFS_TESTS_TESTING_CUTTING_PROXY_H_
