#ifndef RFS_SERVER_HTTP_CONNECTION_H_
#define RFS_SERVER_HTTP_CONNECTION_H_

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "server/http/httplib_include.h"
#include "server/http/request_head.h"
#include "server/http/transport.h"

namespace rfs::server::http {

using Clock = std::chrono::steady_clock;

// How long a client may take over each part of an exchange, and how much of
// a request the front holds for it.
struct ConnectionOptions {
  HeadLimits head;
  // Bodies up to this size are received by the front before a worker thread
  // is involved; larger ones (and chunked ones, and those behind
  // "Expect: 100-continue") are read by the worker under the body deadline.
  size_t inline_body_bytes = 64 << 10;
  double tls_handshake_timeout_s = 10;
  // The whole request head, from its first byte (a fresh connection's first
  // byte must also come within this).
  double head_timeout_s = 10;
  // A body may take body_timeout_s plus one second for every
  // min_body_rate_bytes_per_s bytes received (Apache's RequestReadTimeout
  // rule): a client at or above the rate never times out, a slower one
  // soon does, however often it sends a byte.
  double body_timeout_s = 20;
  double min_body_rate_bytes_per_s = 1000;
  // The same rule for answers a client reads slowly.
  double write_timeout_s = 20;
  double min_write_rate_bytes_per_s = 1000;
  double keep_alive_timeout_s = 5;  // Between requests.
  // Requests whose handler reads the body as it arrives (an upload chunk
  // whose bytes count as soon as they are written): never held back as an
  // inline body.
  std::function<bool(const RequestHead&)> streams_body;
};

// One client connection and the bytes it sent that are not consumed yet.
// Owned by the connection front; a worker thread has it while it serves a
// request.
struct Connection {
  std::unique_ptr<Transport> transport;
  std::string remote_ip;
  int remote_port = 0;
  std::string local_ip;
  int local_port = 0;
  std::string in;      // Received and not consumed.
  size_t scanned = 0;  // How far the search for the head's end got in `in`.
  int served = 0;      // Requests answered on this connection.
  // A head whose body the front is still receiving, and its length in `in`.
  std::optional<RequestHead> head;
  size_t head_bytes = 0;
};

// What a connection's buffered bytes call for next.
struct NextStep {
  enum class Kind {
    kNeedMore,  // The head (or an inline body) has not all arrived.
    kRefuse,    // Answer `error` and close.
    kServe,     // Hand `head` to a worker.
  };
  Kind kind = Kind::kNeedMore;
  HeadError error;
  RequestHead head;
  size_t head_bytes = 0;
};

// Looks at `c.in`: finds and checks the next request's head (keeping it in
// `c.head` while an inline body arrives) and decides what comes next.
NextStep Examine(Connection& c, const ConnectionOptions& options);

// How many more bytes the front may read into `c.in` for the request being
// received: up to the head limit, or up to the end of an inline body.
size_t ReadAllowance(const Connection& c, const ConnectionOptions& options);

// The request on a connection as the HTTP library reads it: the forwarded
// head, then the body (bytes already received first, then the transport,
// under the body deadline), never past the body's end; and the answer,
// written under the write deadline. Used by one worker thread.
class RequestStream : public httplib::Stream {
 public:
  RequestStream(Connection& c,
                const RequestHead& head,
                size_t head_bytes,
                const ConnectionOptions& options);

  bool is_readable() const override { return true; }
  bool is_writable() const override { return !write_failed_; }
  ssize_t read(char* ptr, size_t size) override;
  ssize_t write(const char* ptr, size_t size) override;
  void get_remote_ip_and_port(std::string& ip, int& port) const override;
  void get_local_ip_and_port(std::string& ip, int& port) const override;
  // -1: the library's FD_SETSIZE check has no socket to apply to.
  socket_t socket() const override { return -1; }

  bool timed_out() const { return timed_out_; }
  bool wrote_anything() const { return bytes_written_ > 0; }

  // After the exchange: drops the request's bytes from the connection's
  // buffer. False when the connection cannot carry another request: a body
  // left unread on the wire, a chunked body, a broken or timed-out stream.
  bool Finish();

 private:
  // Waits until the transport can move bytes in the direction `want` says,
  // or `deadline`; false on timeout (or no socket to wait on).
  bool Wait(Transport::Io want, Clock::time_point deadline);
  ssize_t ReadBody(char* ptr, size_t size);

  Connection& c_;
  const RequestHead& head_;
  const size_t head_bytes_;
  const ConnectionOptions& options_;
  size_t head_pos_ = 0;
  uint64_t body_from_buffer_ = 0;
  uint64_t body_from_wire_ = 0;
  Clock::time_point body_start_;
  std::optional<Clock::time_point> write_start_;
  uint64_t bytes_written_ = 0;
  bool read_failed_ = false;   // No more of the body can be read.
  bool write_failed_ = false;  // The answer cannot be written.
  bool timed_out_ = false;
};

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_CONNECTION_H_
