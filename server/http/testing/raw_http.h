#ifndef RFS_SERVER_HTTP_TESTING_RAW_HTTP_H_
#define RFS_SERVER_HTTP_TESTING_RAW_HTTP_H_

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

namespace rfs::server::http::testing {

// One HTTP response as read off the wire. Header names are lower case.
struct RawResponse {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  std::string header(const std::string& lower_name) const {
    auto it = headers.find(lower_name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// A plain TCP connection to a loopback server, for tests that send what no
// HTTP client would: bytes one at a time, nothing at all, broken heads.
class RawConnection {
 public:
  // Connects to 127.0.0.1:`port` from `source_ip` (any 127.x.y.z address,
  // so that a test can act as several clients); null when it cannot.
  static std::unique_ptr<RawConnection> Open(
      int port, const std::string& source_ip = "127.0.0.1");
  ~RawConnection();
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  // False when the connection is broken.
  bool Send(std::string_view bytes);
  // Reads one response (its head and a Content-Length body) within
  // `timeout`; nullopt on timeout or when the connection ends first.
  std::optional<RawResponse> Read(std::chrono::milliseconds timeout);
  // True when the server ends the connection within `timeout` (after any
  // bytes it still sends, which are dropped).
  bool WaitClosed(std::chrono::milliseconds timeout);
  int fd() const { return fd_; }

 private:
  explicit RawConnection(int fd) : fd_(fd) {}
  bool Fill(std::chrono::steady_clock::time_point deadline);
  int fd_;
  std::string buffer_;
};

// Sends `request` on a new connection and reads the answer.
std::optional<RawResponse> Exchange(
    int port,
    std::string_view request,
    std::chrono::milliseconds timeout = std::chrono::seconds(10));

// Writes a self-signed certificate and key for "localhost" (openssl's
// command line) into `dir`; returns {cert, key}, or empty paths on failure.
std::pair<std::filesystem::path, std::filesystem::path> MakeSelfSignedCert(
    const std::filesystem::path& dir);

}  // namespace rfs::server::http::testing

#endif  // RFS_SERVER_HTTP_TESTING_RAW_HTTP_H_
