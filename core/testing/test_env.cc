#include "core/testing/test_env.h"

#include <cstdlib>
#include <random>

namespace rfs::testing {

std::filesystem::path DataDir() {
  if (const char* env = std::getenv("RFS_DATA_DIR");
      env != nullptr && *env != '\0')
    return env;
  return RFS_CONFIGURED_DATA_DIR;
}

std::filesystem::path BinaryDir() { return RFS_CONFIGURED_BINARY_DIR; }
std::filesystem::path SourceDir() { return RFS_CONFIGURED_SOURCE_DIR; }

std::filesystem::path FindDataset(const std::string& name) {
  std::filesystem::path p = DataDir() / name;
  std::error_code ec;
  if (std::filesystem::is_directory(p, ec)) return p;
  return {};
}

TempDir::TempDir() {
  std::random_device rd;
  const auto base = std::filesystem::temp_directory_path();
  for (int attempt = 0; attempt < 100; ++attempt) {
    auto candidate =
        base / ("rfs-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::error_code ec;
    if (std::filesystem::create_directory(candidate, ec)) {
      path_ = candidate;
      return;
    }
  }
  ADD_FAILURE() << "could not create a temporary directory under " << base;
}

double CpuSecondsSince(std::clock_t start) {
  return static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
}

TempDir::~TempDir() {
  std::error_code ec;
  if (!path_.empty()) std::filesystem::remove_all(path_, ec);
}

}  // namespace rfs::testing
