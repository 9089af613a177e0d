#include "server/http/transport.h"

#include <openssl/err.h>
#include <openssl/ssl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>

namespace rfs::server::http {
namespace {

class SocketTransport : public Transport {
 public:
  explicit SocketTransport(int fd) : fd_(fd) {}
  ~SocketTransport() override { ::close(fd_); }

  Io Read(char* data, size_t n, size_t& got) override {
    while (true) {
      const ssize_t r = ::recv(fd_, data, n, 0);
      if (r > 0) {
        got = static_cast<size_t>(r);
        return Io::kOk;
      }
      if (r == 0) return Io::kClosed;
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK ? Io::kWantRead
                                                     : Io::kError;
    }
  }

  Io Write(const char* data, size_t n, size_t& put) override {
    while (true) {
      const ssize_t r = ::send(fd_, data, n, MSG_NOSIGNAL);
      if (r >= 0) {
        put = static_cast<size_t>(r);
        return Io::kOk;
      }
      if (errno == EINTR) continue;
      return errno == EAGAIN || errno == EWOULDBLOCK ? Io::kWantWrite
                                                     : Io::kError;
    }
  }

  void ShutdownWrite() override { ::shutdown(fd_, SHUT_WR); }
  int fd() const override { return fd_; }

 private:
  int fd_;
};

class MemoryTransport : public Transport {
 public:
  MemoryTransport(std::string input, std::string* output)
      : input_(std::move(input)), output_(output) {}

  Io Read(char* data, size_t n, size_t& got) override {
    if (pos_ >= input_.size()) return Io::kClosed;
    got = std::min(n, input_.size() - pos_);
    input_.copy(data, got, pos_);
    pos_ += got;
    return Io::kOk;
  }
  Io Write(const char* data, size_t n, size_t& put) override {
    output_->append(data, n);
    put = n;
    return Io::kOk;
  }
  void ShutdownWrite() override {}
  int fd() const override { return -1; }

 private:
  std::string input_;
  size_t pos_ = 0;
  std::string* output_;
};

class TlsTransport : public Transport {
 public:
  TlsTransport(SSL* ssl, int fd) : ssl_(ssl), fd_(fd) {}
  ~TlsTransport() override {
    SSL_free(ssl_);
    ::close(fd_);
  }

  Io Handshake() override {
    ERR_clear_error();
    const int r = SSL_accept(ssl_);
    return r == 1 ? Io::kOk : Classify(r);
  }

  Io Read(char* data, size_t n, size_t& got) override {
    ERR_clear_error();
    const int r = SSL_read_ex(ssl_, data, n, &got);
    return r == 1 ? Io::kOk : Classify(r);
  }

  Io Write(const char* data, size_t n, size_t& put) override {
    ERR_clear_error();
    const int r = SSL_write_ex(ssl_, data, n, &put);
    return r == 1 ? Io::kOk : Classify(r);
  }

  bool HasBuffered() const override { return SSL_pending(ssl_) > 0; }

  void ShutdownWrite() override {
    if (!broken_) {
      ERR_clear_error();
      SSL_shutdown(ssl_);
    }
    ::shutdown(fd_, SHUT_WR);
  }

  int fd() const override { return fd_; }

 private:
  Io Classify(int r) {
    switch (SSL_get_error(ssl_, r)) {
      case SSL_ERROR_WANT_READ:
        return Io::kWantRead;
      case SSL_ERROR_WANT_WRITE:
        return Io::kWantWrite;
      case SSL_ERROR_ZERO_RETURN:
        return Io::kClosed;
      case SSL_ERROR_SYSCALL:
        if (ERR_peek_error() == 0 && (r == 0 || errno == 0)) {
          broken_ = true;  // EOF without close_notify.
          return Io::kClosed;
        }
        [[fallthrough]];
      default:
        broken_ = true;
        ERR_clear_error();
        return Io::kError;
    }
  }

  SSL* ssl_;
  int fd_;
  bool broken_ = false;
};

}  // namespace

std::unique_ptr<Transport> MakeSocketTransport(int fd) {
  return std::make_unique<SocketTransport>(fd);
}

std::unique_ptr<Transport> MakeMemoryTransport(std::string input,
                                               std::string* output) {
  return std::make_unique<MemoryTransport>(std::move(input), output);
}

StatusOr<std::unique_ptr<TlsContext>> TlsContext::Load(
    const std::string& cert_file, const std::string& key_file) {
  SSL_CTX* ctx = SSL_CTX_new(TLS_server_method());
  if (ctx == nullptr) return InternalError("cannot create a TLS context");
  std::unique_ptr<TlsContext> out(new TlsContext(ctx));
  SSL_CTX_set_min_proto_version(ctx, TLS1_2_VERSION);
  SSL_CTX_set_options(ctx, SSL_OP_NO_RENEGOTIATION | SSL_OP_NO_COMPRESSION);
  SSL_CTX_set_mode(
      ctx, SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
  if (SSL_CTX_use_certificate_chain_file(ctx, cert_file.c_str()) != 1) {
    ERR_clear_error();
    return InvalidArgumentError(
        "cannot load the TLS certificate '" + cert_file + "'", "--tls-cert");
  }
  if (SSL_CTX_use_PrivateKey_file(ctx, key_file.c_str(), SSL_FILETYPE_PEM) !=
          1 ||
      SSL_CTX_check_private_key(ctx) != 1) {
    ERR_clear_error();
    return InvalidArgumentError("cannot load the TLS key '" + key_file +
                                    "' (or it does not match the certificate)",
                                "--tls-key");
  }
  return out;
}

TlsContext::~TlsContext() { SSL_CTX_free(static_cast<SSL_CTX*>(ctx_)); }

std::unique_ptr<Transport> TlsContext::Wrap(int fd) const {
  SSL* ssl = SSL_new(static_cast<SSL_CTX*>(ctx_));
  if (ssl == nullptr || SSL_set_fd(ssl, fd) != 1) {
    if (ssl != nullptr) SSL_free(ssl);
    ::close(fd);
    return nullptr;
  }
  return std::make_unique<TlsTransport>(ssl, fd);
}

}  // namespace rfs::server::http
