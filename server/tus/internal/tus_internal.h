#ifndef RFS_SERVER_TUS_INTERNAL_TUS_INTERNAL_H_
#define RFS_SERVER_TUS_INTERNAL_TUS_INTERNAL_H_

// What the upload's lifecycle (tus_service.cc) and its routes
// (tus_routes.cc) share: the spool file's I/O, digests and the upload's
// in-memory state.
#include <openssl/evp.h>
#include <unistd.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "core/status.h"
#include "server/tus/tus_service.h"

namespace rfs::server::tus::internal {

constexpr const char* kTusVersion = "1.0.0";
// Received bytes are written in pieces of this size, and the kernel is asked
// to start writing each piece back at once (sync_file_range), so that the
// fdatasync before the acknowledgement finds little left to do: the disk
// works while the rest of the chunk arrives.
constexpr size_t kWriteBuffer = 256 << 10;

struct FdCloser {
  int fd = -1;
  ~FdCloser() {
    if (fd >= 0) ::close(fd);
  }
};

Status PWriteAll(int fd, std::string_view bytes, uint64_t offset);

// A chunk digest over OpenSSL's EVP interface.
class Digest {
 public:
  explicit Digest(const EVP_MD* md) : ctx_(EVP_MD_CTX_new()) {
    EVP_DigestInit_ex(ctx_, md, nullptr);
  }
  // A digest that goes on from `other`'s state.
  explicit Digest(const Digest& other, int /*copy*/) : ctx_(EVP_MD_CTX_new()) {
    EVP_MD_CTX_copy_ex(ctx_, other.ctx_);
  }
  ~Digest() { EVP_MD_CTX_free(ctx_); }
  Digest(const Digest&) = delete;
  Digest& operator=(const Digest&) = delete;
  void Update(const char* data, size_t n) { EVP_DigestUpdate(ctx_, data, n); }
  std::string Final() {
    unsigned char out[EVP_MAX_MD_SIZE];
    unsigned int len = 0;
    EVP_DigestFinal_ex(ctx_, out, &len);
    return std::string(reinterpret_cast<char*>(out), len);
  }

 private:
  EVP_MD_CTX* ctx_;
};

struct Checksum {
  std::string algorithm;
  const EVP_MD* md = nullptr;
  std::string digest;  // Raw bytes.
};

std::string Lower(std::string s);

}  // namespace rfs::server::tus::internal

namespace rfs::server::tus {

struct TusService::Upload {
  // Held by whoever changes the bytes or the state: a PATCH (a second
  // writer gets 423), termination, finishing, expiry.
  std::mutex write;
  mutable std::mutex mu;
  storage::UploadRecord record;  // offset_bytes is the acknowledged offset.
  bool deleted = false;
  // SHA-256 of the first `hashed_bytes` bytes, kept while chunks arrive in
  // order, so that the finished upload need not be read again to check it.
  // Lost at a restart (the file is hashed then). Guarded by `write`.
  std::unique_ptr<internal::Digest> whole;
  int64_t hashed_bytes = 0;

  storage::UploadRecord Snapshot() const {
    std::lock_guard lock(mu);
    return record;
  }
  template <typename F>
  void Update(F f) {
    std::lock_guard lock(mu);
    f(record);
  }
};

}  // namespace rfs::server::tus

#endif  // RFS_SERVER_TUS_INTERNAL_TUS_INTERNAL_H_
