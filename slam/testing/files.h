#ifndef RFS_SLAM_TESTING_FILES_H_
#define RFS_SLAM_TESTING_FILES_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"

namespace rfs::slam::testing {

// The whole file as bytes, gunzipped on the fly when it is gzip (zlib reads
// plain files through the same calls), for tests and benchmarks: the slam
// library itself never opens files. NotFound when the file does not exist,
// IoError when it cannot be read, DataLoss for a corrupt gzip stream.
StatusOr<std::string> ReadFileMaybeGz(const std::filesystem::path& path);

// The file's bytes as is.
StatusOr<std::vector<uint8_t>> ReadBytes(const std::filesystem::path& path);

}  // namespace rfs::slam::testing

#endif  // RFS_SLAM_TESTING_FILES_H_
