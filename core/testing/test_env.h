#ifndef RFS_CORE_TESTING_TEST_ENV_H_
#define RFS_CORE_TESTING_TEST_ENV_H_

#include <gtest/gtest.h>

#include <ctime>
#include <filesystem>
#include <string>

namespace rfs::testing {

// The shared real datasets: $RFS_DATA_DIR (set by CMake's RFS_DATA_DIR, default
// ../shared/data).
std::filesystem::path DataDir();

// The build directory (build/, where build/rfsurvey lives) and the repository
// root.
std::filesystem::path BinaryDir();
std::filesystem::path SourceDir();

// The path of one dataset folder, or empty when it is not on this machine.
std::filesystem::path FindDataset(const std::string& name);

// CPU seconds this process has used since `start` (a std::clock() reading):
// what the tests print as their cost, since the other jobs of a shared machine
// inflate wall time.
double CpuSecondsSince(std::clock_t start);

// A fresh directory under the system temp dir, removed with its contents on
// destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace rfs::testing

// Fails the current test, saying which dataset is missing and where it was
// looked for: the shared datasets are part of the test environment, and a test
// that cannot read its data has not passed.
#define RFS_REQUIRE_DATASET(var, name)                                  \
  const std::filesystem::path var = ::rfs::testing::FindDataset(name);  \
  if (var.empty()) {                                                    \
    GTEST_FAIL() << "dataset '" << (name) << "' not found under "       \
                 << ::rfs::testing::DataDir() << " (set RFS_DATA_DIR)"; \
  }

#endif  // RFS_CORE_TESTING_TEST_ENV_H_
