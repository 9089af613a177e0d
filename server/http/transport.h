#ifndef RFS_SERVER_HTTP_TRANSPORT_H_
#define RFS_SERVER_HTTP_TRANSPORT_H_

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs::server::http {

// The bytes under one connection: a non-blocking socket, TLS over one, or
// memory (the fuzz target). One thread at a time.
class Transport {
 public:
  enum class Io {
    kOk,         // Some bytes moved.
    kWantRead,   // Nothing now: wait until the socket is readable.
    kWantWrite,  // Nothing now: wait until the socket is writable.
    kClosed,     // The peer ended the stream.
    kError,      // The connection is broken.
  };

  virtual ~Transport() = default;
  // Reads up to `n` bytes into `data`; `got` is set on kOk.
  virtual Io Read(char* data, size_t n, size_t& got) = 0;
  // Writes up to `n` bytes; `put` is set on kOk.
  virtual Io Write(const char* data, size_t n, size_t& put) = 0;
  // Completes the TLS handshake (kOk when done); nothing to do otherwise.
  virtual Io Handshake() { return Io::kOk; }
  // Bytes already decrypted and held by the transport, which the socket's
  // readiness does not announce.
  virtual bool HasBuffered() const { return false; }
  // Ends the sending side (TLS close_notify, then a TCP half-close).
  virtual void ShutdownWrite() = 0;
  // The socket, or -1.
  virtual int fd() const = 0;
};

// A connected socket in non-blocking mode; closes it when destroyed.
std::unique_ptr<Transport> MakeSocketTransport(int fd);

// Bytes in and out of memory: `input` is read until it ends (then kClosed);
// what is written is appended to `*output`.
std::unique_ptr<Transport> MakeMemoryTransport(std::string input,
                                               std::string* output);

// A server-side TLS configuration (OpenSSL): TLS 1.2 or later, no
// renegotiation. Thread-safe once made.
class TlsContext {
 public:
  // Loads a PEM certificate chain and private key. kInvalidArgument names the
  // file that does not load.
  static StatusOr<std::unique_ptr<TlsContext>> Load(
      const std::string& cert_file, const std::string& key_file);
  ~TlsContext();
  TlsContext(const TlsContext&) = delete;
  TlsContext& operator=(const TlsContext&) = delete;

  // TLS over an accepted non-blocking socket, before its handshake; owns the
  // socket.
  std::unique_ptr<Transport> Wrap(int fd) const;

 private:
  explicit TlsContext(void* ctx) : ctx_(ctx) {}
  void* ctx_;  // SSL_CTX, kept out of this header.
};

}  // namespace rfs::server::http

#endif  // RFS_SERVER_HTTP_TRANSPORT_H_
