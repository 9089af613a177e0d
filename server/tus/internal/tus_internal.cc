#include "server/tus/internal/tus_internal.h"

#include <cerrno>
#include <cstring>

namespace rfs::server::tus::internal {

Status PWriteAll(int fd, std::string_view bytes, uint64_t offset) {
  while (!bytes.empty()) {
    const ssize_t n =
        ::pwrite(fd, bytes.data(), bytes.size(), static_cast<off_t>(offset));
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno == ENOSPC ? ResourceExhaustedError("the disk is full")
                             : IoError(std::string("write failed: ") +
                                       std::strerror(errno));
    }
    bytes.remove_prefix(static_cast<size_t>(n));
    offset += static_cast<uint64_t>(n);
  }
  return Status::Ok();
}

std::string Lower(std::string s) {
  for (char& c : s) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return s;
}

}  // namespace rfs::server::tus::internal
