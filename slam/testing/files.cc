#include "slam/testing/files.h"

#include <zlib.h>

#include <fstream>
#include <iterator>

namespace rfs::slam::testing {

StatusOr<std::string> ReadFileMaybeGz(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("no such file", path.string());
  }
  gzFile file = gzopen(path.c_str(), "rb");
  if (file == nullptr) return IoError("cannot open", path.string());
  std::string out;
  char buf[1 << 16];
  for (;;) {
    const int n = gzread(file, buf, sizeof(buf));
    if (n < 0) {
      int code = 0;
      const std::string message = gzerror(file, &code);
      gzclose(file);
      return DataLossError("gzip: " + message, path.string());
    }
    if (n == 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  gzclose(file);
  return out;
}

StatusOr<std::vector<uint8_t>> ReadBytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFoundError("no such file", path.string());
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return IoError("cannot open", path.string());
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  if (in.bad()) return IoError("read failed", path.string());
  return bytes;
}

}  // namespace rfs::slam::testing
