#include "server/http/connection.h"

#include <poll.h>

#include <algorithm>
#include <limits>

#include "server/http/errors.h"

namespace rfs::server::http {
namespace {

NextStep Refusal(int status, std::string_view error_code, std::string message) {
  NextStep s;
  s.kind = NextStep::Kind::kRefuse;
  s.error = HeadError{status, std::string(error_code), std::move(message)};
  return s;
}

NextStep HeadTooLarge(const ConnectionOptions& options) {
  return Refusal(431,
                 code::kHeadersTooLarge,
                 "the request head is longer than the " +
                     std::to_string(options.head.max_head_bytes) +
                     " bytes accepted");
}

Clock::time_point After(Clock::time_point t, double seconds) {
  return t + std::chrono::duration_cast<Clock::duration>(
                 std::chrono::duration<double>(seconds));
}

bool InlineBody(const RequestHead& h, const ConnectionOptions& options) {
  return h.framing == BodyFraming::kLength &&
         h.content_length <= options.inline_body_bytes && !h.expect_continue &&
         !(options.streams_body && options.streams_body(h));
}

}  // namespace

NextStep Examine(Connection& c, const ConnectionOptions& options) {
  if (!c.head) {
    // Empty lines before a request line are ignored (RFC 9112 section 2.2).
    const size_t skip = c.in.find_first_not_of("\r\n");
    if (skip != 0) {
      c.in.erase(0, skip == std::string::npos ? c.in.size() : skip);
      c.scanned = 0;
    }
    const size_t end = FindHeadEnd(c.in, c.scanned);
    if (end == 0) {
      c.scanned = c.in.size();
      if (c.in.size() > options.head.max_head_bytes) {
        return HeadTooLarge(options);
      }
      return {};
    }
    if (end > options.head.max_head_bytes) return HeadTooLarge(options);
    ParsedHead parsed =
        ParseRequestHead(std::string_view(c.in).substr(0, end), options.head);
    if (parsed.error) {
      NextStep s;
      s.kind = NextStep::Kind::kRefuse;
      s.error = std::move(*parsed.error);
      return s;
    }
    c.head = std::move(parsed.head);
    c.head_bytes = end;
  }
  if (InlineBody(*c.head, options) &&
      c.in.size() - c.head_bytes < c.head->content_length) {
    return {};
  }
  NextStep s;
  s.kind = NextStep::Kind::kServe;
  s.head = std::move(*c.head);
  s.head_bytes = c.head_bytes;
  c.head.reset();
  return s;
}

size_t ReadAllowance(const Connection& c, const ConnectionOptions& options) {
  size_t limit = options.head.max_head_bytes + 1;
  if (c.head && InlineBody(*c.head, options)) {
    limit = c.head_bytes + c.head->content_length;
  }
  return limit > c.in.size() ? limit - c.in.size() : 0;
}

RequestStream::RequestStream(Connection& c,
                             const RequestHead& head,
                             size_t head_bytes,
                             const ConnectionOptions& options)
    : c_(c),
      head_(head),
      head_bytes_(head_bytes),
      options_(options),
      body_start_(Clock::now()) {}

ssize_t RequestStream::read(char* ptr, size_t size) {
  if (head_pos_ < head_.forwarded.size()) {
    const size_t n = std::min(size, head_.forwarded.size() - head_pos_);
    head_.forwarded.copy(ptr, n, head_pos_);
    head_pos_ += n;
    return static_cast<ssize_t>(n);
  }
  return ReadBody(ptr, size);
}

ssize_t RequestStream::ReadBody(char* ptr, size_t size) {
  if (read_failed_) return -1;
  if (head_.framing == BodyFraming::kNone) return 0;
  const uint64_t taken = body_from_buffer_ + body_from_wire_;
  const uint64_t remaining = head_.framing == BodyFraming::kLength
                                 ? head_.content_length - taken
                                 : std::numeric_limits<uint64_t>::max();
  if (remaining == 0 || size == 0) return 0;
  size = static_cast<size_t>(std::min<uint64_t>(size, remaining));
  const size_t at = head_bytes_ + body_from_buffer_;
  if (at < c_.in.size()) {
    const size_t n = std::min(size, c_.in.size() - at);
    c_.in.copy(ptr, n, at);
    body_from_buffer_ += n;
    return static_cast<ssize_t>(n);
  }
  while (true) {
    size_t got = 0;
    const Transport::Io io = c_.transport->Read(ptr, size, got);
    if (io == Transport::Io::kOk) {
      body_from_wire_ += got;
      return static_cast<ssize_t>(got);
    }
    if (io == Transport::Io::kClosed || io == Transport::Io::kError) {
      read_failed_ = true;
      return -1;
    }
    const double received =
        static_cast<double>(body_from_buffer_ + body_from_wire_);
    const Clock::time_point deadline =
        After(body_start_,
              options_.body_timeout_s +
                  received / options_.min_body_rate_bytes_per_s);
    if (!Wait(io, deadline)) {
      read_failed_ = timed_out_ = true;
      return -1;
    }
  }
}

ssize_t RequestStream::write(const char* ptr, size_t size) {
  if (write_failed_) return -1;
  if (!write_start_) write_start_ = Clock::now();
  size_t done = 0;
  while (done < size) {
    size_t put = 0;
    const Transport::Io io = c_.transport->Write(ptr + done, size - done, put);
    if (io == Transport::Io::kOk) {
      done += put;
      bytes_written_ += put;
      continue;
    }
    if (io == Transport::Io::kClosed || io == Transport::Io::kError) {
      write_failed_ = true;
      return -1;
    }
    const Clock::time_point deadline = After(
        *write_start_,
        options_.write_timeout_s + static_cast<double>(bytes_written_) /
                                       options_.min_write_rate_bytes_per_s);
    if (!Wait(io, deadline)) {
      write_failed_ = timed_out_ = true;
      return -1;
    }
  }
  return static_cast<ssize_t>(size);
}

bool RequestStream::Wait(Transport::Io want, Clock::time_point deadline) {
  if (want == Transport::Io::kWantRead && c_.transport->HasBuffered()) {
    return true;
  }
  const int fd = c_.transport->fd();
  if (fd < 0) return false;
  pollfd p{
      fd,
      static_cast<short>(want == Transport::Io::kWantWrite ? POLLOUT : POLLIN),
      0};
  while (true) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - Clock::now());
    if (left.count() <= 0) return false;
    const int r = ::poll(
        &p, 1, static_cast<int>(std::min<int64_t>(left.count() + 1, 60'000)));
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
}

void RequestStream::get_remote_ip_and_port(std::string& ip, int& port) const {
  ip = c_.remote_ip;
  port = c_.remote_port;
}

void RequestStream::get_local_ip_and_port(std::string& ip, int& port) const {
  ip = c_.local_ip;
  port = c_.local_port;
}

bool RequestStream::Finish() {
  c_.in.erase(0, std::min(c_.in.size(), head_bytes_ + body_from_buffer_));
  c_.scanned = 0;
  if (read_failed_ || write_failed_ || head_.framing == BodyFraming::kChunked) {
    return false;
  }
  if (head_.framing == BodyFraming::kLength) {
    const uint64_t left =
        head_.content_length - body_from_buffer_ - body_from_wire_;
    if (left > c_.in.size()) return false;
    // A body the handler did not read is dropped, so that the next request
    // starts where it should.
    c_.in.erase(0, static_cast<size_t>(left));
  }
  return true;
}

}  // namespace rfs::server::http
